"""Raster stage: coverage and depth per band of rows, each thread its own bands
(rastercli.threads).

Each band is owned by one thread, so no two threads write the same pixel, and within a band the
triangles come in index order: with the strict `less` depth test an equal depth keeps the earlier
triangle whatever the thread count. The result is the visible screen triangle per pixel (or -1);
shading happens once per visible pixel afterwards (kernels.shade).
"""

import numpy as np
from numba import njit

from rastercli.fixedpoint import SUBPIXEL_HALF, SUBPIXEL_ONE
from rastercli.kernels import helper


@njit(cache=True, nogil=True)
def rasterize(band_order, band_start, band_triangles, screen, band_rows, sample_offsets, depth,
              triangle_ids, coverage, visible, band_spans):
    """Fill depth (H, W, K) float64 with z/w and triangle_ids (H, W, K) int32 with screen
    triangles at the K sample positions sample_offsets (K, 2) int64 (sub-pixel units from the
    pixel centre; one (0, 0) sample without multisampling) from screen (kernels.setup's
    ScreenTriangles), and set visible[s] (S,) uint8 (zeroed by the caller) for every screen triangle that won a
    depth test: a superset of those left visible, for which the shader's attributes are set up.

    band_order (b,) int64: the bands this call rasterizes (a thread's share).
    coverage is (H, W) int32 to count every sample each triangle covers (tests of the fill rule),
    or (0, 0) to skip counting.

    band_spans (B, 2) int64: per band, the columns x0…x1 its triangles' boxes reach (x1 < x0 for
    none). On entry they are the last frame's, and outside them the buffers are still clear
    (+inf, -1): only that span is cleared again, and the new span recorded. Rendering a 1080p
    frame clears the pixels near the model instead of 2 million of them.
    """
    for k in range(band_order.shape[0]):
        _rasterize_band(band_order[k], band_start, band_triangles, screen, band_rows,
                        sample_offsets, depth, triangle_ids, coverage, visible, band_spans)


@helper(nogil=True)
def _rasterize_band(band, band_start, band_triangles, screen, band_rows, sample_offsets, depth,
                    triangle_ids, coverage, visible, band_spans):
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
                    if ((e0 - bias0) | (e1 - bias1) | (e2 - bias2)) >= 0:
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
                    if ((f0 - bias0) | (f1 - bias1) | (f2 - bias2)) >= 0:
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
