"""Triangle setup: clip, cull, snap to the sub-pixel grid, edge equations, and binning into bands.

The mesh triangles are cut into contiguous chunks of indices (plan_setup), each chunk writes its
own slots (setup_chunks, the threads taking chunks in turn), and the band lists are laid out chunk
after chunk (bin_triangles), so every band still sees its screen triangles in index order (a
clipped triangle's fan in its own order), which is what keeps depth ties in index order.

A screen triangle remembers the mesh triangle it came from (`mesh_triangle[s]`). A clipped one
also has a row in `weights` (`clip_row[s]`): the barycentric weights of its three corners with
respect to that mesh triangle, in clip space, so the shader interpolates the mesh's own vertex
attributes.
"""

from collections import namedtuple

import numpy as np
from numba import njit

from rastercli.fixedpoint import SUBPIXEL_BITS, SUBPIXEL_HALF, SUBPIXEL_ONE
from rastercli.kernels import BOTTOM, CLIP_PLANES, CULL_BACK, CULL_FRONT, CULL_NONE, LEFT, NEAR, \
    RIGHT, TOP, UNPLACEABLE, helper
from rastercli.kernels.claim import claim

# Sutherland-Hodgman against at most five planes: a triangle grows to at most 8 vertices, and its
# fan to at most 6 triangles.
MAX_POLYGON = 9
MAX_FAN = 6
PLANE_ORDER = (NEAR, RIGHT, LEFT, TOP, BOTTOM)

# The screen triangles, as setup_chunks writes them: S slots, R of them for clipped triangles.
ScreenTriangles = namedtuple("ScreenTriangles", [
    "edges",  # (S, 3, 4) int64: per edge A, B, C (E = A·x + B·y + C in sub-pixel units) and the
    #           top-left bias (a sample is inside when E - bias >= 0 for all three edges)
    "areas",  # (S,) int64: twice the area, > 0
    "back",  # (S,) bool: a back face (counter-clockwise on screen), drawn because it is not culled
    "mesh_triangle",  # (S,) int32: the mesh triangle it came from
    "clip_row",  # (S,) int32: its row of weights, -1 when not clipped
    "x0",  # (S,) int32: the pixels whose centres its box covers, x0…x1 by y0…y1
    "x1",
    "y0",
    "y1",
    "zw",  # (S, 2, 3) float64: z/w and 1/w of the corners
    "weights",  # (R, 3, 3) float64: corner k's weights of the mesh triangle's vertices
])


@helper
def _plane_distance(plane, x, y, z, w, guard_x, guard_y):
    """Signed distance to a clip plane in homogeneous space; inside is >= 0."""
    if plane == NEAR:
        return z
    if plane == RIGHT:
        return guard_x * w - x
    if plane == LEFT:
        return guard_x * w + x
    if plane == TOP:
        return guard_y * w - y
    return guard_y * w + y


@helper
def _clip_polygon(polygon, weights, count, plane, guard_x, guard_y, out_polygon, out_weights):
    """Clip a convex polygon against one plane; returns the new vertex count.

    The intersection is computed from the same endpoint whichever triangle the edge belongs to,
    so two triangles sharing an edge produce bit-identical clip vertices on it (no cracks).
    """
    out = 0
    for i in range(count):
        j = (i + 1) % count
        di = _plane_distance(plane, polygon[i, 0], polygon[i, 1], polygon[i, 2], polygon[i, 3],
                             guard_x, guard_y)
        dj = _plane_distance(plane, polygon[j, 0], polygon[j, 1], polygon[j, 2], polygon[j, 3],
                             guard_x, guard_y)
        if di >= 0.0:
            for c in range(4):
                out_polygon[out, c] = polygon[i, c]
            for c in range(3):
                out_weights[out, c] = weights[i, c]
            out += 1
        if (di >= 0.0) != (dj >= 0.0):
            # From the endpoint nearer the plane (t small, so a far endpoint's magnitude cannot
            # swamp the point), the inside one on a tie: the same for both triangles on an edge.
            if abs(di) < abs(dj) or (abs(di) == abs(dj) and di >= 0.0):
                a, b, da, db = i, j, di, dj
            else:
                a, b, da, db = j, i, dj, di
            t = da / (da - db)
            for c in range(4):
                out_polygon[out, c] = polygon[a, c] + t * (polygon[b, c] - polygon[a, c])
            for c in range(3):
                out_weights[out, c] = weights[a, c] + t * (weights[b, c] - weights[a, c])
            out += 1
    return out




@njit(inline="always")
def _pixels(width, height, scale):
    """The image's width and height in pixels, as floats, from the screen's (a sample grid of
    scale × scale samples per pixel when scale > 1)."""
    return np.float64(width // scale), np.float64(height // scale)


@helper
def _snap(x, y, z, w, pixels_x, pixels_y, offset_x, offset_y, scale):
    """A clip-space corner on the screen's sub-pixel grid, moved by minus the sample offset (so
    that the pixel centre samples the offset point): (x, y) in sub-pixel units, z/w and 1/w.

    pixels_x, pixels_y: the image's size in pixels, as floats (_pixels). scale > 1: a sample
    grid of scale × scale samples per pixel is the screen (one screen pixel per sample). The
    corner snaps on the pixels' grid as with one sample, and its sub-pixel coordinates are then
    multiplied by scale: the same snapped triangle, measured in samples, with every sample of
    the grid at a centre (256·i + 128)."""
    inv_w = 1.0 / w
    x_screen = (x * inv_w + 1.0) * 0.5 * pixels_x - offset_x
    y_screen = (1.0 - y * inv_w) * 0.5 * pixels_y - offset_y
    return (np.int64(np.rint(x_screen * SUBPIXEL_ONE)) * scale,
            np.int64(np.rint(y_screen * SUBPIXEL_ONE)) * scale, z * inv_w, inv_w)


@njit(inline="always")
def placeable(x, y, z, w):
    """Whether a projection places a clip-space corner: w > 0 and every coordinate finite (w
    <= 0 only where rounding defeated clipping). The vertex stage marks the vertices that are
    not (kernels.UNPLACEABLE); setup asks it of the corners of what it clips."""
    return w > 0.0 and np.isfinite(x) and np.isfinite(y) and np.isfinite(z) and np.isfinite(w)


@njit(inline="always")
def _setup_screen_triangle(corners, i0, i1, i2, check, width, height, pixels_x, pixels_y,
                           offset_x, offset_y, scale, sample_reach, cull_mode, s, screen):
    """Snap the clip-space triangle of rows i0, i1, i2 of corners (K, 4) to the screen and
    write its setup at slot s of screen (ScreenTriangles), but for its mesh triangle and clip
    row; cull_mode is the CULL_* tag for this triangle; pixels_x and pixels_y as _snap takes
    them.

    Returns False when it covers no pixel centre: zero area, culled, or outside the screen, and
    with check, for corners no projection can place (not finite, or w <= 0 where rounding
    defeated clipping; without check, the vertex stage found every corner placeable).
    """
    if check:
        for k in (i0, i1, i2):
            if not placeable(corners[k, 0], corners[k, 1], corners[k, 2], corners[k, 3]):
                return False
    zw = screen.zw
    x0_s, y0_s, zw[s, 0, 0], zw[s, 1, 0] = _snap(corners[i0, 0], corners[i0, 1], corners[i0, 2],
                                                 corners[i0, 3], pixels_x, pixels_y, offset_x,
                                                 offset_y, scale)
    x1_s, y1_s, zw[s, 0, 1], zw[s, 1, 1] = _snap(corners[i1, 0], corners[i1, 1], corners[i1, 2],
                                                 corners[i1, 3], pixels_x, pixels_y, offset_x,
                                                 offset_y, scale)
    x2_s, y2_s, zw[s, 0, 2], zw[s, 1, 2] = _snap(corners[i2, 0], corners[i2, 1], corners[i2, 2],
                                                 corners[i2, 3], pixels_x, pixels_y, offset_x,
                                                 offset_y, scale)
    sx = (x0_s, x1_s, x2_s)
    sy = (y0_s, y1_s, y2_s)
    # Twice the signed area; positive for clockwise on screen (y down): a front face.
    area2 = (sx[1] - sx[0]) * (sy[2] - sy[0]) - (sy[1] - sy[0]) * (sx[2] - sx[0])
    if area2 == 0:
        return False
    if cull_mode == CULL_BACK and area2 < 0:
        return False
    if cull_mode == CULL_FRONT and area2 > 0:
        return False
    # Orient every triangle so that the inside has positive edge functions.
    sign = 1 if area2 > 0 else -1
    # The box grown by how far a multisample lies from its pixel centre (0 for one sample).
    x_min = min(sx[0], min(sx[1], sx[2])) - sample_reach
    x_max = max(sx[0], max(sx[1], sx[2])) + sample_reach
    y_min = min(sy[0], min(sy[1], sy[2])) - sample_reach
    y_max = max(sy[0], max(sy[1], sy[2])) + sample_reach
    # The pixels whose centres (256·i + 128) lie in the box; an arithmetic shift floors.
    x0 = max(0, -((SUBPIXEL_HALF - x_min) >> SUBPIXEL_BITS))
    x1 = min(width - 1, (x_max - SUBPIXEL_HALF) >> SUBPIXEL_BITS)
    y0 = max(0, -((SUBPIXEL_HALF - y_min) >> SUBPIXEL_BITS))
    y1 = min(height - 1, (y_max - SUBPIXEL_HALF) >> SUBPIXEL_BITS)
    if x0 > x1 or y0 > y1:
        return False
    edges = screen.edges
    for k in range(3):
        # Edge k runs from corner k+1 to corner k+2 and is zero on them; its value over the
        # area is corner k's screen barycentric.
        i = (k + 1) % 3
        j = (k + 2) % 3
        dx = sign * (sx[j] - sx[i])
        dy = sign * (sy[j] - sy[i])
        edges[s, k, 0] = -dy
        edges[s, k, 1] = dx
        edges[s, k, 2] = dy * sx[i] - dx * sy[i]
        # Top-left rule: a top edge is horizontal with the inside below it (it runs in +x), a
        # left edge runs upwards (-y). Samples on any other edge are left to the neighbour.
        top_left = (dy == 0 and dx > 0) or dy < 0
        edges[s, k, 3] = 0 if top_left else 1
    screen.areas[s] = sign * area2
    screen.back[s] = area2 < 0
    screen.x0[s] = x0
    screen.x1[s] = x1
    screen.y0[s] = y0
    screen.y1[s] = y1
    return True


@helper
def _chunk_slots(triangles, outcodes, bounds):
    """The most screen triangles (and clipped ones) each chunk of triangles can produce, as
    prefix sums: chunk c owns slots[c]…slots[c + 1]."""
    chunks = bounds.shape[0] - 1
    slots = np.zeros(chunks + 1, np.int64)
    clip_slots = np.zeros(chunks + 1, np.int64)
    for c in range(chunks):
        capacity = 0
        clip_capacity = 0
        for f in range(bounds[c], bounds[c + 1]):
            a, b, d = triangles[f, 0], triangles[f, 1], triangles[f, 2]
            if outcodes[a] & outcodes[b] & outcodes[d]:
                continue
            if (outcodes[a] | outcodes[b] | outcodes[d]) & CLIP_PLANES:
                capacity += MAX_FAN
                clip_capacity += MAX_FAN
            else:
                capacity += 1
        slots[c + 1] = slots[c] + capacity
        clip_slots[c + 1] = clip_slots[c] + clip_capacity
    return slots, clip_slots


@njit(cache=True, nogil=True)
def bin_triangles(screen, slots, used, height, band_rows):
    """band_start (B + 1,) int64 and band_triangles (sum,) int32: the screen triangles touching
    each band of rows, in index order. Count per chunk and band, lay the lists out band by band
    (chunks in order within a band), then fill: chunk order is index order."""
    chunks = used.shape[0]
    bands = (height + band_rows - 1) // band_rows
    per_chunk = np.zeros((chunks, bands), np.int64)
    for c in range(chunks):
        for s in range(slots[c], slots[c] + used[c]):
            for band in range(screen.y0[s] // band_rows, screen.y1[s] // band_rows + 1):
                per_chunk[c, band] += 1
    band_start = np.zeros(bands + 1, np.int64)
    fill_start = np.empty((chunks, bands), np.int64)
    running = 0
    for band in range(bands):
        band_start[band] = running
        for c in range(chunks):
            fill_start[c, band] = running
            running += per_chunk[c, band]
    band_start[bands] = running
    band_triangles = np.empty(running, np.int32)
    for c in range(chunks):
        fill = fill_start[c].copy()
        for s in range(slots[c], slots[c] + used[c]):
            for band in range(screen.y0[s] // band_rows, screen.y1[s] // band_rows + 1):
                band_triangles[fill[band]] = s
                fill[band] += 1
    return band_start, band_triangles


@helper(nogil=True, _nrt=False)
def _setup_chunk(triangles, clip, outcodes, width, height, offset_x, offset_y, scale,
                 sample_reach, guard_x, guard_y, cull_mode, double_sided, first, last, first_slot,
                 first_clip_slot, screen, polygon, polygon_weights, scratch, scratch_weights):
    """setup_chunks for mesh triangles first…last - 1, into the slots from first_slot on
    (and the clip weights from first_clip_slot on); returns the first slot left unused. The
    caller's scratch (polygons (MAX_POLYGON, 4) and their weights (MAX_POLYGON, 3)) lets it
    run without reference counting: numba counted references to each of screen's arrays for
    every triangle. A triangle that no plane clips and whose corners are placeable (most) is
    read from clip as it is: no copy, and no check of its corners."""
    count = first_slot
    clip_count = first_clip_slot
    # Once here, not per corner: LLVM left the six integer divisions in the loop.
    pixels_x, pixels_y = _pixels(width, height, scale)
    for f in range(first, last):
        a, b, d = triangles[f, 0], triangles[f, 1], triangles[f, 2]
        if outcodes[a] & outcodes[b] & outcodes[d]:
            continue  # wholly outside one plane
        codes = outcodes[a] | outcodes[b] | outcodes[d]
        planes = codes & CLIP_PLANES
        # The corners of a clipped polygon are new, the others the vertex stage judged.
        check = planes != 0 or (codes & UNPLACEABLE) != 0
        n = np.int64(3)  # not the literal 3: _clip_polygon would compile for it too (0.3 s)
        if planes:
            for k in range(3):
                for q in range(4):
                    polygon[k, q] = clip[triangles[f, k], q]
                for q in range(3):
                    polygon_weights[k, q] = 1.0 if q == k else 0.0
        for plane in PLANE_ORDER:
            if planes & plane and n >= 3:
                n = _clip_polygon(polygon, polygon_weights, n, plane, guard_x, guard_y,
                                  scratch, scratch_weights)
                for i in range(n):
                    for q in range(4):
                        polygon[i, q] = scratch[i, q]
                    for q in range(3):
                        polygon_weights[i, q] = scratch_weights[i, q]
        # The fan of the (clipped) polygon; an unclipped triangle is its own one-piece fan.
        culled = CULL_NONE if double_sided[f] else cull_mode
        for i in range(1, n - 1):
            if planes:
                corners, i0, i1, i2 = polygon, np.int64(0), np.int64(i), np.int64(i + 1)
            else:
                corners, i0, i1, i2 = clip, np.int64(a), np.int64(b), np.int64(d)
            if _setup_screen_triangle(corners, i0, i1, i2, check, width, height, pixels_x,
                                      pixels_y, offset_x, offset_y, scale, sample_reach, culled,
                                      count, screen):
                screen.mesh_triangle[count] = f
                screen.clip_row[count] = -1
                if planes:
                    for q in range(3):
                        screen.weights[clip_count, 0, q] = polygon_weights[0, q]
                        screen.weights[clip_count, 1, q] = polygon_weights[i, q]
                        screen.weights[clip_count, 2, q] = polygon_weights[i + 1, q]
                    screen.clip_row[count] = clip_count
                    clip_count += 1
                count += 1
    return count


@njit(cache=True, nogil=True)
def plan_setup(triangles, outcodes, chunks):
    """Room for setup_chunks: the mesh triangles cut into `chunks` contiguous index ranges, each
    with its own slots for the screen triangles it can produce (so the arrays have unused slots
    between chunks; only the band lists index them). Returns the ranges' bounds (chunks + 1,)
    int64 and the slots and clip slots as _chunk_slots gives them: screen_triangles makes the
    ScreenTriangles of slots[-1] slots and clip_slots[-1] clip slots."""
    m = triangles.shape[0]
    chunks = max(1, min(chunks, m))
    bounds = np.empty(chunks + 1, np.int64)
    for c in range(chunks + 1):
        bounds[c] = (c * m) // chunks
    slots, clip_slots = _chunk_slots(triangles, outcodes, bounds)
    return bounds, slots, clip_slots


# Each field's shape after the slot (or clip slot, for weights) and dtype.
_SCREEN_FIELDS = {"edges": ((3, 4), np.int64), "areas": ((), np.int64), "back": ((), np.bool_),
                  "mesh_triangle": ((), np.int32), "clip_row": ((), np.int32),
                  "x0": ((), np.int32), "x1": ((), np.int32), "y0": ((), np.int32),
                  "y1": ((), np.int32), "zw": ((2, 3), np.float64),
                  "weights": ((3, 3), np.float64)}


def screen_triangles(count, clip_count, empty):
    """ScreenTriangles of `count` slots and `clip_count` clip slots, unset: each field is
    empty(name, shape, dtype), an array of that shape and dtype."""
    def field(name):
        rest, dtype = _SCREEN_FIELDS[name]
        return empty(name, ((clip_count if name == "weights" else count),) + rest, dtype)

    return ScreenTriangles(**{name: field(name) for name in ScreenTriangles._fields})


@njit(cache=True, nogil=True)
def setup_chunks(taken, bounds, slots, clip_slots, triangles, clip, outcodes, width, height,
                 offset_x, offset_y, scale, sample_reach, guard_x, guard_y, cull_mode,
                 double_sided, screen, used):
    """Clip, cull and snap the mesh triangles of plan_setup's chunks into their slots of screen,
    and set used[c] to the slots each chunk filled. Each call claims the next chunk left,
    counting in taken (1,) int64, which every thread's call shares (kernels.claim).

    triangles (M, 3) int32, clip (N, 4) float64, outcodes (N,) int32; (offset_x, offset_y) is the
    sample position relative to the pixel centre, in pixels (0, 0 for one sample); scale 1, or
    for supersampling on a regular grid of scale × scale samples per pixel, that grid as the
    screen (width and height are then the grid's; _snap); sample_reach (sub-pixel units) how far
    the farthest multisample lies from the pixel centre on an axis, so that a triangle's pixel
    box and bands include every pixel with a sample it may cover; cull_mode a CULL_* tag, which
    skips the mesh triangles marked in double_sided (M,) bool. Writes the slots of screen
    (ScreenTriangles) the chunks own.
    """
    polygon = np.empty((MAX_POLYGON, 4), np.float64)
    polygon_weights = np.empty((MAX_POLYGON, 3), np.float64)
    scratch = np.empty((MAX_POLYGON, 4), np.float64)
    scratch_weights = np.empty((MAX_POLYGON, 3), np.float64)
    c = claim(taken)
    while c < used.shape[0]:
        used[c] = _setup_chunk(triangles, clip, outcodes, width, height, offset_x, offset_y,
                               scale, sample_reach, guard_x, guard_y, cull_mode, double_sided,
                               bounds[c], bounds[c + 1], slots[c], clip_slots[c], screen,
                               polygon, polygon_weights, scratch, scratch_weights) - slots[c]
        c = claim(taken)
