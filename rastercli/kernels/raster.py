"""Raster stage: coverage and depth per band of rows, each thread its own bands
(rastercli.threads).

Each band is owned by one thread, so no two threads write the same pixel, and within a band the
triangles come in index order: with the strict `less` depth test an equal depth keeps the earlier
triangle whatever the thread count. The result is the visible screen triangle per pixel (or -1);
shading happens once per visible pixel afterwards (kernels.shade).

The alpha test of MASK materials is part of coverage (render spec, "glTF 2.0, STL and PLY, as
read"): a sample where the triangle's alpha is below its material's cutoff is not covered, so it
writes no depth. The alpha is the nearest texel of the material's alpha map at the sample's
perspective-correct uv, whatever the scene's filter (docs/render-spec.md says why).
"""

from collections import namedtuple

import numpy as np
from numba import njit

from rastercli.fixedpoint import SUBPIXEL_HALF, SUBPIXEL_ONE
from rastercli.kernels import helper
from rastercli.kernels.claim import claim
from rastercli.kernels.texture import nearest_texel

# What the alpha test reads: the MASK materials' cutoffs and alpha maps, and the mesh's uvs and
# vertex alphas (alpha is base.a: the material's alpha times the vertex colour's).
AlphaTest = namedtuple("AlphaTest", [
    "active",  # bool: some material has the test (else none of the rest is read)
    "cutoff",  # (n_materials,) float64: alphaCutoff, or -1 for a material without the test
    "maps",  # (n_materials, 3) int64: offset into texels, width, height; width 0: the constant
    "constants",  # (n_materials,) float64: the alpha where width is 0
    "texels",  # (T,) uint8: every alpha map, row-major, row 0 at the top
    "triangles",  # (M, 3) int32: the mesh's
    "triangle_materials",  # (M,) int32
    "vertex",  # (N, 3) float64: the mesh's uv and its vertex colours' alpha (1 without them)
])


@njit(cache=True, nogil=True)
def rasterize(band_order, taken, band_start, band_triangles, screen, band_rows, sample_offsets,
              depth, triangle_ids, coverage, visible, band_spans, alpha_test):
    """Fill depth (H, W, K) float64 with z/w and triangle_ids (H, W, K) int32 with screen
    triangles at the K sample positions sample_offsets (K, 2) int64 (sub-pixel units from the
    pixel centre; one (0, 0) sample without multisampling) from screen (kernels.setup's
    ScreenTriangles), and set visible[s] (S,) uint8 (zeroed by the caller) for every screen triangle that won a
    depth test: a superset of those left visible, for which the shader's attributes are set up.

    band_order (b,) int64: the bands to rasterize; each call claims the next one left, counting
    in taken (1,) int64, which every thread's call of the stage shares (kernels.claim).
    coverage is (H, W) int32 to count every sample each triangle covers (tests of the fill rule),
    or (0, 0) to skip counting.

    band_spans (B, 2) int64: per band, the columns x0…x1 its triangles' boxes reach (x1 < x0 for
    none). On entry they are the last frame's, and outside them the buffers are still clear
    (+inf, -1): only that span is cleared again, and the new span recorded. Rendering a 1080p
    frame clears the pixels near the model instead of 2 million of them.

    alpha_test: AlphaTest, the coverage test of MASK materials.
    """
    corner_uv = np.empty((3, 3))
    k = claim(taken)
    while k < band_order.shape[0]:
        _rasterize_band(band_order[k], band_start, band_triangles, screen, band_rows,
                        sample_offsets, depth, triangle_ids, coverage, visible, band_spans,
                        alpha_test, corner_uv)
        k = claim(taken)


@helper(_nrt=False)
def corner_uvs(alpha_test, screen, s, corner_uv):
    """The uv and vertex alpha of screen triangle s's three corners into corner_uv (3, 3): its
    mesh triangle's vertices', or for a clipped piece their blend by its clip weights."""
    f = screen.mesh_triangle[s]
    row = screen.clip_row[s]
    vertex = alpha_test.vertex
    for k in range(3):
        for c in range(3):
            if row < 0:
                corner_uv[k, c] = vertex[alpha_test.triangles[f, k], c]
            else:
                value = 0.0
                for j in range(3):
                    value += screen.weights[row, k, j] * vertex[alpha_test.triangles[f, j], c]
                corner_uv[k, c] = value


@helper(_nrt=False)
def alpha_at(alpha_test, material, corner_uv, q0, q1, q2, f0, f1, f2):
    """The alpha of the material at the sample with edge values f0, f1, f2 (corner k's
    barycentric times the area), q_k being 1/w of corner k: its alpha map's nearest texel at
    the sample's perspective-correct uv, or its constant, times the vertex alpha there (taken
    relative to corner 0's, so that one alpha at all three corners is exactly it)."""
    w0 = f0 * q0
    w1 = f1 * q1
    w2 = f2 * q2
    total = w0 + w1 + w2
    u = (w0 * corner_uv[0, 0] + w1 * corner_uv[1, 0] + w2 * corner_uv[2, 0]) / total
    v = (w0 * corner_uv[0, 1] + w1 * corner_uv[1, 1] + w2 * corner_uv[2, 1]) / total
    a0 = corner_uv[0, 2]
    vertex_alpha = a0 + (w1 * (corner_uv[1, 2] - a0) + w2 * (corner_uv[2, 2] - a0)) / total
    width = alpha_test.maps[material, 1]
    if width == 0:
        return alpha_test.constants[material] * vertex_alpha
    t = alpha_test.maps[material, 0] + nearest_texel(width, alpha_test.maps[material, 2], u, v)
    return alpha_test.texels[t] / 255.0 * vertex_alpha


@helper(_nrt=False)
def _alpha_passes(alpha_test, material, corner_uv, q0, q1, q2, f0, f1, f2):
    """Whether the sample passes its material's alpha test (alpha_at). A call, not inlined:
    it runs for masked triangles only, and inlined twice (one and several samples per pixel)
    it would add seconds to the raster stage's compile on every cold start."""
    return (alpha_at(alpha_test, material, corner_uv, q0, q1, q2, f0, f1, f2)
            >= alpha_test.cutoff[material])


@helper(nogil=True)
def _rasterize_band(band, band_start, band_triangles, screen, band_rows, sample_offsets, depth,
                    triangle_ids, coverage, visible, band_spans, alpha_test, corner_uv):
    """rasterize for one band of rows."""
    edges, areas, zw = screen.edges, screen.areas, screen.zw
    height, width, samples = depth.shape
    count_coverage = coverage.shape[0] == height
    row0 = band * band_rows
    row1 = min(height, row0 + band_rows)
    span0 = width
    span1 = -1
    for e in range(band_start[band], band_start[band + 1]):
        s = band_triangles[e]
        span0 = min(span0, screen.x0[s])
        span1 = max(span1, screen.x1[s])
    # Clear what the last frame may have drawn and what this one may draw.
    for y in range(row0, row1):
        for x in range(min(span0, band_spans[band, 0]), max(span1, band_spans[band, 1]) + 1):
            for j in range(samples):
                depth[y, x, j] = np.inf
                triangle_ids[y, x, j] = -1
    band_spans[band, 0] = span0
    band_spans[band, 1] = span1
    for e in range(band_start[band], band_start[band + 1]):
        s = band_triangles[e]
        a0, b0, c0, bias0 = edges[s, 0, 0], edges[s, 0, 1], edges[s, 0, 2], edges[s, 0, 3]
        a1, b1, c1, bias1 = edges[s, 1, 0], edges[s, 1, 1], edges[s, 1, 2], edges[s, 1, 3]
        a2, b2, c2, bias2 = edges[s, 2, 0], edges[s, 2, 1], edges[s, 2, 2], edges[s, 2, 3]
        inv_area = 1.0 / areas[s]
        z0, z1, z2 = zw[s, 0, 0], zw[s, 0, 1], zw[s, 0, 2]
        material = 0
        tested = False
        if alpha_test.active:
            material = alpha_test.triangle_materials[screen.mesh_triangle[s]]
            tested = alpha_test.cutoff[material] >= 0.0
            if tested:
                corner_uvs(alpha_test, screen, s, corner_uv)
        q0, q1, q2 = zw[s, 1, 0], zw[s, 1, 1], zw[s, 1, 2]
        x0, x1 = screen.x0[s], screen.x1[s]
        y_first = max(screen.y0[s], row0)
        y_last = min(screen.y1[s], row1 - 1)
        px0 = np.int64(x0) * SUBPIXEL_ONE + SUBPIXEL_HALF
        step0 = a0 * SUBPIXEL_ONE
        step1 = a1 * SUBPIXEL_ONE
        step2 = a2 * SUBPIXEL_ONE
        for y in range(y_first, y_last + 1):
            py = np.int64(y) * SUBPIXEL_ONE + SUBPIXEL_HALF
            e0 = a0 * px0 + b0 * py + c0
            e1 = a1 * px0 + b1 * py + c1
            e2 = a2 * px0 + b2 * py + c2
            for x in range(x0, x1 + 1):
                if samples == 1:  # the pixel centre alone: no per-sample offsets
                    if ((e0 - bias0) | (e1 - bias1) | (e2 - bias2)) >= 0 and (
                            not tested or _alpha_passes(alpha_test, material, corner_uv, q0, q1,
                                                        q2, e0, e1, e2)):
                        if count_coverage:
                            coverage[y, x] += 1
                        z = (e0 * z0 + e1 * z1 + e2 * z2) * inv_area
                        if z <= 1.0 and z < depth[y, x, 0]:
                            depth[y, x, 0] = z
                            triangle_ids[y, x, 0] = s
                            visible[s] = 1
                    e0 += step0
                    e1 += step1
                    e2 += step2
                    continue
                for j in range(samples):
                    ox = sample_offsets[j, 0]
                    oy = sample_offsets[j, 1]
                    f0 = e0 + a0 * ox + b0 * oy
                    f1 = e1 + a1 * ox + b1 * oy
                    f2 = e2 + a2 * ox + b2 * oy
                    if ((f0 - bias0) | (f1 - bias1) | (f2 - bias2)) >= 0 and (
                            not tested or _alpha_passes(alpha_test, material, corner_uv, q0, q1,
                                                        q2, f0, f1, f2)):
                        if count_coverage:
                            coverage[y, x] += 1
                        # z/w is affine in screen space: the screen barycentrics weight it.
                        z = (f0 * z0 + f1 * z1 + f2 * z2) * inv_area
                        if z <= 1.0 and z < depth[y, x, j]:
                            depth[y, x, j] = z
                            triangle_ids[y, x, j] = s
                            visible[s] = 1
                e0 += step0
                e1 += step1
                e2 += step2
