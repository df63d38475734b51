"""Blended triangles (alphaMode BLEND, MTL `d` < 1 or `map_d`): composited after the opaque ones,
far to near, per sample (render spec, "glTF 2.0, STL and PLY, as read").

The opaque triangles are rasterized and shaded first, each sample's colour kept (the Renderer
shades one multisample at a time into SampleColors). Then the blended triangles are peeled in
layers, farthest first: a layer holds, per sample, the first blended fragment in compositing order
(z/w descending, ties in mesh triangle order) that comes after the layer before it, the first layer
starting just in front of the opaque depth. Each layer is shaded like any visible triangle
(kernels.shade, once per multisample) and composited over the samples, c = α·c_t + (1 − α)·c and
a = α + (1 − α)·a, until a layer is empty. A scene without blended triangles never calls these
kernels, so it never compiles them either.

Coverage and depth are the raster stage's, edge for edge (kernels.raster): the same edge
functions, top-left bias, sample offsets and z/w. The alpha is read as the alpha test reads it:
the nearest texel at the sample's perspective-correct uv, or the material's constant.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from rastercli.fixedpoint import SUBPIXEL_HALF, SUBPIXEL_ONE
from rastercli.kernels import helper
from rastercli.kernels.raster import alpha_at, corner_uvs

# One layer of blended fragments, per sample of the screen (H, W, K).
Layer = namedtuple("Layer", [
    "depth",  # (H, W, K) float64: z/w of the sample's fragment (the opaque depth before the first)
    "order",  # (H, W, K) int64: its mesh triangle, which breaks depth ties
    "triangle_ids",  # (H, W, K) int32: its screen triangle, -1 for none (what kernels.shade reads)
    "alpha",  # (H, W, K) float64: its alpha
])

# Every sample's colour so far, one multisample at a time.
SampleColors = namedtuple("SampleColors", [
    "color",  # (K, H, W, 3) float64: the colour, premultiplied by coverage when transparent
    "coverage",  # (K, H, W) float64: alpha, 1 where an opaque triangle covers the sample
])

# An order past every mesh triangle: nothing at the opaque depth itself comes after it.
_AFTER_ALL = np.iinfo(np.int64).max


def new_layer(height: int, width: int, samples: int) -> Layer:
    """Room for one layer (peel clears it)."""
    return Layer(depth=np.empty((height, width, samples)),
                 order=np.empty((height, width, samples), np.int64),
                 triangle_ids=np.empty((height, width, samples), np.int32),
                 alpha=np.empty((height, width, samples)))


def opaque_layer(depth: np.ndarray) -> Layer:
    """The layer the first peel starts behind: the opaque depth, after every triangle there."""
    return Layer(depth=depth, order=np.full(depth.shape, _AFTER_ALL, np.int64),
                 triangle_ids=np.full(depth.shape, -1, np.int32), alpha=np.zeros(depth.shape))


@njit(cache=True, nogil=True)
def peel(band_order, band_start, band_triangles, screen, band_rows, sample_offsets, behind,
         layer, alpha_source, visible, spans):
    """Fill layer (Layer) for the bands band_order: per sample the first fragment of the blended
    screen triangles (screen, binned as for kernels.raster) that comes after behind's, in
    compositing order. Sets visible[s] (S,) uint8 for each screen triangle the layer holds and
    spans[band] (B, 2) int64 to the columns the band's triangles reach (as raster's band_spans);
    returns the number of samples the layer covers.

    sample_offsets (K, 2) int64: sub-pixel offsets from the pixel centre; alpha_source:
    kernels.raster.AlphaTest, read for its alpha maps and constants (its cutoffs are not used).
    """
    corner_uv = np.empty((3, 3))
    covered = 0
    for k in range(band_order.shape[0]):
        covered += _peel_band(band_order[k], band_start, band_triangles, screen, band_rows,
                              sample_offsets, behind, layer, alpha_source, visible, spans,
                              corner_uv)
    return covered


@helper(nogil=True)
def _peel_band(band, band_start, band_triangles, screen, band_rows, sample_offsets, behind,
               layer, alpha_source, visible, spans, corner_uv):
    """peel for one band of rows."""
    edges, areas, zw = screen.edges, screen.areas, screen.zw
    height, width, samples = layer.depth.shape
    row0 = band * band_rows
    row1 = min(height, row0 + band_rows)
    for y in range(row0, row1):
        for x in range(width):
            for j in range(samples):
                layer.depth[y, x, j] = -np.inf
                layer.order[y, x, j] = _AFTER_ALL
                layer.triangle_ids[y, x, j] = -1
                layer.alpha[y, x, j] = 0.0
    span0 = width
    span1 = -1
    for e in range(band_start[band], band_start[band + 1]):
        s = band_triangles[e]
        span0 = min(span0, screen.x0[s])
        span1 = max(span1, screen.x1[s])
        a0, b0, c0, bias0 = edges[s, 0, 0], edges[s, 0, 1], edges[s, 0, 2], edges[s, 0, 3]
        a1, b1, c1, bias1 = edges[s, 1, 0], edges[s, 1, 1], edges[s, 1, 2], edges[s, 1, 3]
        a2, b2, c2, bias2 = edges[s, 2, 0], edges[s, 2, 1], edges[s, 2, 2], edges[s, 2, 3]
        inv_area = 1.0 / areas[s]
        z0, z1, z2 = zw[s, 0, 0], zw[s, 0, 1], zw[s, 0, 2]
        q0, q1, q2 = zw[s, 1, 0], zw[s, 1, 1], zw[s, 1, 2]
        f = screen.mesh_triangle[s]
        material = alpha_source.triangle_materials[f]
        corner_uvs(alpha_source, screen, s, corner_uv)
        x0, x1 = screen.x0[s], screen.x1[s]
        y_first = max(screen.y0[s], row0)
        y_last = min(screen.y1[s], row1 - 1)
        px0 = np.int64(x0) * SUBPIXEL_ONE + SUBPIXEL_HALF
        for y in range(y_first, y_last + 1):
            py = np.int64(y) * SUBPIXEL_ONE + SUBPIXEL_HALF
            e0 = a0 * px0 + b0 * py + c0
            e1 = a1 * px0 + b1 * py + c1
            e2 = a2 * px0 + b2 * py + c2
            for x in range(x0, x1 + 1):
                for j in range(samples):
                    ox = sample_offsets[j, 0]
                    oy = sample_offsets[j, 1]
                    g0 = e0 + a0 * ox + b0 * oy
                    g1 = e1 + a1 * ox + b1 * oy
                    g2 = e2 + a2 * ox + b2 * oy
                    if ((g0 - bias0) | (g1 - bias1) | (g2 - bias2)) < 0:
                        continue
                    z = (g0 * z0 + g1 * z1 + g2 * z2) * inv_area
                    if z > 1.0:
                        continue
                    # After the layer behind (nearer, or as near and later in the mesh), and
                    # first of those (farthest, or as far and earlier).
                    behind_z = behind.depth[y, x, j]
                    if not (z < behind_z or (z == behind_z and f > behind.order[y, x, j])):
                        continue
                    best_z = layer.depth[y, x, j]
                    if not (z > best_z or (z == best_z and f < layer.order[y, x, j])):
                        continue
                    layer.depth[y, x, j] = z
                    layer.order[y, x, j] = f
                    layer.triangle_ids[y, x, j] = s
                    layer.alpha[y, x, j] = alpha_at(alpha_source, material, corner_uv, q0, q1,
                                                    q2, g0, g1, g2)
                    visible[s] = 1
                e0 += a0 * SUBPIXEL_ONE
                e1 += a1 * SUBPIXEL_ONE
                e2 += a2 * SUBPIXEL_ONE
    spans[band, 0] = span0
    spans[band, 1] = span1
    covered = 0
    for y in range(row0, row1):
        for x in range(width):
            for j in range(samples):
                if layer.triangle_ids[y, x, j] >= 0:
                    covered += 1
    return covered


@njit(cache=True, nogil=True)
def start_colors(sample, triangle_ids, shaded, transparent, rows, colors):
    """Multisample `sample`'s opaque colour: shaded (H, W, 3) float64, the shader's colour of
    that sample alone (the background where nothing covers it), into colors (SampleColors),
    with alpha 1 where an opaque triangle covers the sample and 0 elsewhere; transparent: the
    colour premultiplied by it. Rows rows[0]…rows[1] - 1."""
    width = shaded.shape[1]
    for y in range(rows[0], rows[1]):
        for x in range(width):
            covered = 1.0 if triangle_ids[y, x, sample] >= 0 else 0.0
            colors.coverage[sample, y, x] = covered
            for c in range(3):
                value = shaded[y, x, c]
                colors.color[sample, y, x, c] = value * covered if transparent else value


@njit(cache=True, nogil=True)
def composite(sample, layer, shaded, rows, colors):
    """Multisample `sample` of a layer over the colours so far: c = α·c_t + (1 − α)·c and
    a = α + (1 − α)·a where the layer has a fragment, c_t its shaded colour (shaded (H, W, 3),
    the shader's colour of that sample alone). Rows rows[0]…rows[1] - 1."""
    width = shaded.shape[1]
    for y in range(rows[0], rows[1]):
        for x in range(width):
            if layer.triangle_ids[y, x, sample] < 0:
                continue
            alpha = layer.alpha[y, x, sample]
            rest = 1.0 - alpha
            for c in range(3):
                colors.color[sample, y, x, c] = (alpha * shaded[y, x, c]
                                                 + rest * colors.color[sample, y, x, c])
            colors.coverage[sample, y, x] = alpha + rest * colors.coverage[sample, y, x]


@njit(cache=True, nogil=True)
def accumulate_colors(colors, grid_side, transparent, rows, accumulator):
    """Add each pixel's samples to the supersampling accumulator (H, W, 3 or 4) float64, pixel
    rows rows[0]…rows[1] - 1: per sample of the pixel's grid (grid_side² screen pixels, 1 off
    the grid) the mean of its K multisamples' colours, and transparent, the mean alpha into the
    last channel (so that resolve's colour is the premultiplied sum over the alpha sum)."""
    samples = colors.color.shape[0]
    width = accumulator.shape[1]
    inv = 1.0 / samples
    for y in range(rows[0], rows[1]):
        for x in range(width):
            for gy in range(grid_side):
                for gx in range(grid_side):
                    sy = y * grid_side + gy
                    sx = x * grid_side + gx
                    for c in range(3):
                        total = 0.0
                        for j in range(samples):
                            total += colors.color[j, sy, sx, c]
                        accumulator[y, x, c] += total * inv
                    if transparent:
                        total = 0.0
                        for j in range(samples):
                            total += colors.coverage[j, sy, sx]
                        accumulator[y, x, 3] += total * inv
