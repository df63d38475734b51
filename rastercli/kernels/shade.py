"""Shading stage: PixelShading of every visible pixel, then MaxToOne and 8-bit rounding.

Render spec, "Attributes", "Textures" and "PixelShading". The shader runs once per pixel, on the
triangle the raster stage left visible there, and interpolates only what the mode needs.
"""

import math
from collections import namedtuple

import numba
import numpy as np
from numba import njit, prange
from numba.core import types
from numba.extending import overload

from rastercli.fixedpoint import SUBPIXEL_HALF, SUBPIXEL_ONE
from rastercli.kernels import FILTER_TRILINEAR, KIND_DIFFUSE, KIND_GLOSS, KIND_NORMAL, \
    KIND_SPECULAR, MODE_COMBINED, MODE_DIFFUSE, MODE_OBSERVED_AREA, MODE_SPECULAR
from rastercli.kernels.texture import NO_FOOTPRINT, sample_shared

# The stage boundary, by name (numba passes namedtuples of arrays and scalars as plain structs).

# The light and the camera: the scene's constants of PixelShading.
Lighting = namedtuple("Lighting", [
    "direction",  # (3,) float64: unit direction from the light
    "intensity",  # float: E
    "shininess",  # float: the Phong exponent before the gloss map's scale
    "ambient",  # (3,) float64
    "camera_position",  # (3,) float64, world space
])

# The spec's per-pixel attributes, as planes over the screen, one row per screen triangle (S):
# a perspective-correct attribute at pixel (x, y) is
#     value0 + (a·x + b·y + c) / (a_w·x + b_w·y + c_w)
# with (a, b, c, value0) = plane[s, component] and (a_w, b_w, c_w) = one_over_w[s]: the planes
# of attr/w and 1/w, taken relative to corner 0's value, so that an attribute equal at all three
# corners is exactly that value everywhere. Only rows of visible triangles are set up, and only
# the attributes the mode needs (the others are (0, ...)).
Attributes = namedtuple("Attributes", [
    "one_over_w",  # (S, 3) float64
    "normal",  # (S, 3, 4) float64, world space (re-normalized per pixel)
    "face_normal",  # (S, 3) float64: the fallback for a zero-length normal
    "uv",  # (S, 2, 4) float64
    "tangent",  # (S, 3, 4) float64, world space
    "handedness",  # (S, 1, 4) float64: a pixel uses the sign of its value
    "world",  # (S, 3, 4) float64: the world position, for the view vector
    "material",  # (S,) int32: the material index of the mesh triangle
    "origin",  # (S, 2) float64: the pixel (x, y) the planes are taken from
])

# The mesh's vertices in world space, as the vertex stage leaves them, and its triangles.
WorldMesh = namedtuple("WorldMesh", [
    "triangles",  # (M, 3) int32
    "triangle_materials",  # (M,) int32
    "world",  # (N, 3) float64
    "normal",  # (N, 3) float64
    "tangent",  # (N, 3) float64, or (0, 3) without the normal map
    "handedness",  # (N, 1) float64, or (0, 1)
    "uv",  # (N, 2) float64
])


@njit(cache=True)
def _normalize(x, y, z):
    """(unit vector, True), or the input and False when its length is about zero."""
    length = math.sqrt(x * x + y * y + z * z)
    if length <= 1e-20:
        return x, y, z, False
    inv = 1.0 / length
    return x * inv, y * inv, z * inv, True


@njit(cache=True)
def _perpendicular(nx, ny, nz):
    """A unit vector perpendicular to unit n, as mesh.compute_tangents picks it: the axis of
    n's smallest |component| (the first on ties), rejected against n."""
    ax, ay, az = abs(nx), abs(ny), abs(nz)
    if ax <= ay and ax <= az:
        px, py, pz = 1.0 - nx * nx, -nx * ny, -nx * nz
    elif ay <= az:
        px, py, pz = -ny * nx, 1.0 - ny * ny, -ny * nz
    else:
        px, py, pz = -nz * nx, -nz * ny, 1.0 - nz * nz
    px, py, pz, ok = _normalize(px, py, pz)
    return px, py, pz


@njit(cache=True)
def _to_byte(c):
    """round(clamp(c, 0, 1) · 255)."""
    return np.uint8(np.rint(min(max(c, 0.0), 1.0) * 255.0))


@njit(inline="always")
def _store(image, accumulator, y, x, r, g, b, transparent, shift):
    """Write one covered sample: 8-bit into the image (alpha 255 when transparent), or add it to
    the float accumulator (H, W, 3 or 4: the count of covered samples last) when supersampling
    (the accumulator is (0, 0, c) otherwise), at pixel (y >> shift, x >> shift): shift is
    sample_grid_shift's, 0 unless the screen is a grid of samples."""
    if accumulator.shape[0] == 0:
        image[y, x, 0] = _to_byte(r)
        image[y, x, 1] = _to_byte(g)
        image[y, x, 2] = _to_byte(b)
        if transparent:
            image[y, x, 3] = 255
    else:
        row = y >> shift
        column = x >> shift
        accumulator[row, column, 0] += min(max(r, 0.0), 1.0)
        accumulator[row, column, 1] += min(max(g, 0.0), 1.0)
        accumulator[row, column, 2] += min(max(b, 0.0), 1.0)
        if transparent:
            accumulator[row, column, 3] += 1.0


@njit(inline="always")
def sample_grid_shift(triangle_ids, accumulator):
    """log2 of the samples per pixel side when triangle_ids (H·m, W·m, 1) is a supersampling
    grid of m × m samples per pixel of the accumulator (H, W, c), m a power of two; else 0."""
    shift = 0
    if accumulator.shape[0] > 0:
        while accumulator.shape[0] << shift < triangle_ids.shape[0]:
            shift += 1
    return shift


@njit(cache=True)
def _store_background(image, accumulator, y, x0, x1, background, transparent, shift):
    """The background into pixels x0…x1 - 1 of row y: the colour, or with a transparent
    background (0, 0, 0, 0), which adds nothing to an accumulator. Not inlined: called per
    row, and inlined three times it doubled the shader's compile time."""
    if accumulator.shape[0] == 0:
        r, g, b = _to_byte(background[0]), _to_byte(background[1]), _to_byte(background[2])
        if transparent:
            r = g = b = 0
        for x in range(x0, x1):
            image[y, x, 0] = r
            image[y, x, 1] = g
            image[y, x, 2] = b
            if transparent:
                image[y, x, 3] = 0
    elif not transparent:
        for x in range(x0, x1):
            _store(image, accumulator, y, x, background[0], background[1], background[2], False,
                   shift)


@njit(inline="always")
def _corner(values, i0, i1, i2, weights, row, k, c):
    """Component c of a vertex attribute at screen corner k: the mesh vertex itself, or for a
    clipped triangle its blend a0 + w1(a1 - a0) + w2(a2 - a0) (an attribute the same at all three
    vertices stays exactly that)."""
    if row < 0:
        return np.float64(values[(i0, i1, i2)[k], c])
    a0 = np.float64(values[i0, c])
    return (a0 + weights[row, k, 1] * (values[i1, c] - a0)
            + weights[row, k, 2] * (values[i2, c] - a0))


@njit(inline="always")
def _set_plane(plane, s, c, a0, a1, a2, q):
    """The plane of (attr - a0)/w from the corners' values and the planes q (3, 3) of λ_k/w."""
    d1 = a1 - a0
    d2 = a2 - a0
    for j in range(3):
        plane[s, c, j] = d1 * q[1, j] + d2 * q[2, j]
    plane[s, c, 3] = a0


@njit(cache=True)
def _set_planes(plane, values, i0, i1, i2, weights, row, s, q):
    """The planes of every component of one attribute (not inlined: it runs per triangle, and
    four attributes of different dtypes would each be inlined into the kernel)."""
    for c in range(plane.shape[1]):
        _set_plane(plane, s, c, _corner(values, i0, i1, i2, weights, row, 0, c),
                   _corner(values, i0, i1, i2, weights, row, 1, c),
                   _corner(values, i0, i1, i2, weights, row, 2, c), q)


@njit(inline="always")
def _at(plane, s, c, dx, dy, inv_w):
    """Component c of a perspective-correct attribute at (dx, dy) from the planes' origin."""
    return plane[s, c, 3] + (plane[s, c, 0] * dx + plane[s, c, 1] * dy + plane[s, c, 2]) * inv_w


@njit(inline="always")
def _at3(plane, s, dx, dy, inv_w):
    """Components 0, 1 and 2 of _at (one inlined call instead of three: numba's inliner costs
    compile time per call)."""
    return (plane[s, 0, 3] + (plane[s, 0, 0] * dx + plane[s, 0, 1] * dy + plane[s, 0, 2]) * inv_w,
            plane[s, 1, 3] + (plane[s, 1, 0] * dx + plane[s, 1, 1] * dy + plane[s, 1, 2]) * inv_w,
            plane[s, 2, 3] + (plane[s, 2, 0] * dx + plane[s, 2, 1] * dy + plane[s, 2, 2]) * inv_w)


@njit(cache=True, nogil=True)
def setup_attributes(visible, screen, mesh, attributes):
    """Write the attribute planes (Attributes, all rows S) of every screen triangle marked in
    visible (S,) uint8, for the attributes whose arrays have rows (the normal always).

    screen: ScreenTriangles of the setup stage; mesh: WorldMesh, the vertices in world space.
    Barycentrics come from the snapped triangle's exact edge functions (render spec,
    "Attributes"): λ_k/w is affine in the screen, so its plane is exact up to rounding; it is
    taken at the triangle's first pixel (its box's top-left corner) so that the pixel offsets
    the shader multiplies stay small. Serial: a parallel loop here cost about 3 s of cold
    compile for a fraction of a millisecond per frame.
    """
    # Named arrays out of the tuples before the parallel loop (as in shade).
    edges, areas, info, zw, weights = screen
    triangles, triangle_materials, world, normals, tangents, handedness, uvs = mesh
    one_over_w, normal, face_normal, uv, tangent, handed, world_plane, materials, origin = \
        attributes
    with_uv = uv.shape[0] > 0
    with_tangent = tangent.shape[0] > 0
    with_world = world_plane.shape[0] > 0
    q = np.empty((3, 3))
    for s in range(visible.shape[0]):
        if not visible[s]:
            continue
        x0 = info[s, 2]
        y0 = info[s, 4]
        px = np.int64(x0) * SUBPIXEL_ONE + SUBPIXEL_HALF
        py = np.int64(y0) * SUBPIXEL_ONE + SUBPIXEL_HALF
        inv_area = 1.0 / areas[s]
        for k in range(3):
            scale = inv_area * zw[s, 1, k]
            q[k, 0] = edges[s, k, 0] * SUBPIXEL_ONE * scale
            q[k, 1] = edges[s, k, 1] * SUBPIXEL_ONE * scale
            q[k, 2] = (edges[s, k, 0] * px + edges[s, k, 1] * py + edges[s, k, 2]) * scale
        for j in range(3):
            one_over_w[s, j] = q[0, j] + q[1, j] + q[2, j]
        origin[s, 0] = x0
        origin[s, 1] = y0
        f = info[s, 0]
        row = info[s, 1]
        i0, i1, i2 = triangles[f, 0], triangles[f, 1], triangles[f, 2]
        materials[s] = triangle_materials[f]
        _set_planes(normal, normals, i0, i1, i2, weights, row, s, q)
        ex, ey, ez = (world[i1, 0] - world[i0, 0], world[i1, 1] - world[i0, 1],
                      world[i1, 2] - world[i0, 2])
        fx, fy, fz = (world[i2, 0] - world[i0, 0], world[i2, 1] - world[i0, 1],
                      world[i2, 2] - world[i0, 2])
        face_normal[s, 0], face_normal[s, 1], face_normal[s, 2], ok = _normalize(
            ey * fz - ez * fy, ez * fx - ex * fz, ex * fy - ey * fx)
        if with_uv:
            _set_planes(uv, uvs, i0, i1, i2, weights, row, s, q)
        if with_tangent:
            _set_planes(tangent, tangents, i0, i1, i2, weights, row, s, q)
            _set_planes(handed, handedness, i0, i1, i2, weights, row, s, q)
        if with_world:
            _set_planes(world_plane, world, i0, i1, i2, weights, row, s, q)


@njit(parallel=True, cache=True, nogil=True)
def shade(band_order, band_rows, band_spans, triangle_ids, attributes, texels, maps, constants,
          lighting, mode, normal_map, filter_mode, multisampled, background, transparent, image,
          accumulator):
    """Write image (H, W, 3) uint8, or add to accumulator (H, W, 3) float64, from the visible
    screen triangle per sample (triangle_ids (H, W, K) int32, -1 for none, K the multisamples;
    band_spans (B, 2) int64 the columns where a band can have any, as the raster stage left them).

    attributes: Attributes set up for the visible triangles; texels, maps, constants: the
    materials' maps as sample_map reads them; lighting: Lighting; background (3,) float64;
    transparent: bool, the image is (H, W, 4) RGBA (straight alpha) and the accumulator has the
    covered-sample count as its fourth channel.

    The shader variant, compile-time constants (SHADER_VARIANT; call through
    kernels.specialized): mode, a MODE_* tag (not depth); normal_map, shading.normal_map;
    filter_mode, a FILTER_* tag; multisampled, K > 1 (render spec, "Quality settings beyond the
    handout"). numba compiles one shader per variant a render asks for, without the other
    variants' code: one shader for all of them, branching per pixel, took twice as long per
    pixel.
    """
    numba.literally(mode)
    numba.literally(normal_map)
    numba.literally(filter_mode)
    numba.literally(multisampled)
    height, width = triangle_ids.shape[:2]
    shift = sample_grid_shift(triangle_ids, accumulator)
    for k in prange(band_order.shape[0]):
        row0 = band_order[k] * band_rows
        row1 = min(height, row0 + band_rows)
        span0 = min(band_spans[band_order[k], 0], width)
        span1 = max(band_spans[band_order[k], 1] + 1, span0)  # pixels span0…span1 - 1
        deferred = np.empty((DEFERRED_ROWS, DEFERRED_RUN))  # pixels waiting for pass two
        column0 = np.int64(0)  # not the literal 0, for which _store_background compiles again
        for y in range(row0, row1):
            _store_background(image, accumulator, y, column0, span0, background, transparent,
                              shift)
            _store_background(image, accumulator, y, span1, width, background, transparent,
                              shift)
            _shade_row(y, span0, span1, triangle_ids, attributes, texels, maps, constants,
                       lighting, mode, normal_map, filter_mode, multisampled, background,
                       transparent, image, accumulator, deferred)


# The names of shade's compile-time arguments, for kernels.specialized.
SHADER_VARIANT = ("mode", "normal_map", "filter_mode", "multisampled")

# The one-sample shader's `deferred` array (DEFERRED_ROWS, DEFERRED_RUN): a column per covered
# pixel of a run of the row, what its second pass needs. Its rows: the pixel's column, the
# colour before the specular term, the specular colour k, OA, pow's base and exponent, and
# whether the pixel has a specular term (1.0 or 0.0); with multisampling a column per shading,
# and the count of samples it covers. A run of 256 keeps the array (24 KB) in the first-level
# cache.
(D_X, D_RED, D_GREEN, D_BLUE, D_KR, D_KG, D_KB, D_OA, D_COSINE, D_EXPONENT, D_SPECULAR,
 D_COUNT) = range(12)
DEFERRED_ROWS = 12
DEFERRED_RUN = 256


@njit(cache=True, nogil=True, _nrt=False)
def _shade_row(y, span0, span1, triangle_ids, attributes, texels, maps, constants, lighting,
               mode, normal_map, filter_mode, multisampled, background, transparent, image,
               accumulator, deferred):
    """Pixels span0…span1 - 1 of row y (shade's arguments; deferred, the band's scratch
    array, DEFERRED_ROWS). A function of its own, called per row: the per-pixel code compiled
    inside the parallel loop took twice as long to compile.

    The variant stays literal here, and _row_pixels turns it into constants. Compiled without
    reference counting (_nrt=False: it allocates nothing): numba counted references to the
    arrays handed to the inlined per-pixel functions on every pixel, two atomic operations per
    array, which took more time than the shading."""
    numba.literally(mode)
    numba.literally(normal_map)
    numba.literally(filter_mode)
    numba.literally(multisampled)
    _row_pixels(y, span0, span1, triangle_ids, attributes, texels, maps, constants, lighting,
                background, transparent, image, accumulator, deferred, mode, normal_map,
                filter_mode, multisampled)


def _row_pixels(y, span0, span1, triangle_ids, attributes, texels, maps, constants, lighting,
                background, transparent, image, accumulator, deferred, mode, normal_map,
                filter_mode, multisampled):
    """The pixel loop of the variant, with its values as constants (the overload below);
    compiled code only."""
    raise NotImplementedError("only called from compiled code")


@overload(_row_pixels, jit_options={"_nrt": False})
def _row_pixels_overload(y, span0, span1, triangle_ids, attributes, texels, maps, constants,
                         lighting, background, transparent, image, accumulator, deferred, mode,
                         normal_map, filter_mode, multisampled):
    """At compile time: the pixel loop with the literal variant's values as constants (free
    variables of the function returned). numba prunes a branch on constants before it compiles
    it; on a literal argument it does not, and it keeps the references counted."""
    variant = (mode, normal_map, filter_mode, multisampled)
    if not all(isinstance(value, types.Literal) for value in variant):
        def ask_for_literals(y, span0, span1, triangle_ids, attributes, texels, maps,
                             constants, lighting, background, transparent, image, accumulator,
                             deferred, mode, normal_map, filter_mode, multisampled):
            numba.literally(mode)
            numba.literally(normal_map)
            numba.literally(filter_mode)
            numba.literally(multisampled)
        return ask_for_literals
    mode_value, normal_map_value, filter_value, multisampled_value = (
        value.literal_value for value in variant)
    # One of the two loops, chosen here: the inliner works through every call in a function,
    # pruned branch or not, and one loop with both took twice as long to compile. The loop is
    # the function returned, not a call in it: inlining the loop's whole body into a wrapper
    # (numba copies the callee's IR twice) took 2.2 s of the cold compile.
    loop = _multisampled_pixels if multisampled_value else _one_sample_pixels
    return loop(mode_value, normal_map_value, filter_value)


def _one_sample_pixels(mode_value, normal_map_value, filter_value):
    """The pixel loop of _row_pixels for one sample a pixel, with the variant as constants
    (free variables of the function returned): a pixel is the colour of its triangle, or the
    background.

    Two passes over each run of up to DEFERRED_RUN pixels: the first takes every covered pixel
    up to Phong's pow and keeps what the rest needs in `deferred`; the second takes pow and
    finishes them. The same operations on the same values as one pass, so the same bits; but
    pow is a library call, and in a one-pass loop each call spilled the pixel's live
    registers and held up its neighbours: 25 ns a call there, 12 in a loop of calls (1080p
    textured scene; the frame 5-10 % faster). Every covered pixel goes through both passes,
    so that the code after pow is compiled once: with it also in the first pass, for the
    pixels without pow, the shader took 1.5-3 s longer to compile."""
    def pixels(y, span0, span1, triangle_ids, attributes, texels, maps, constants, lighting,
               background, transparent, image, accumulator, deferred, mode, normal_map,
               filter_mode, multisampled):
        shift = sample_grid_shift(triangle_ids, accumulator)
        for run0 in range(span0, span1, DEFERRED_RUN):
            run1 = min(run0 + DEFERRED_RUN, span1)
            covered = 0
            for x in range(run0, run1):
                s = triangle_ids[y, x, 0]
                if s < 0:
                    _store_mix(image, accumulator, y, x, 0.0, 0.0, 0.0, 0, 1, background,
                               transparent, shift)
                    continue
                _defer(deferred, covered, x, _pixel_terms(
                    s, x, y, attributes, texels, maps, constants, lighting, filter_value,
                    mode_value, normal_map_value, shift))
                covered += 1
            for i in range(covered):
                r, g, b = _finish_deferred(deferred, i, lighting, mode_value)
                _store(image, accumulator, y, np.int64(deferred[D_X, i]),
                       min(max(r, 0.0), 1.0), min(max(g, 0.0), 1.0), min(max(b, 0.0), 1.0),
                       transparent, shift)
    return pixels


def _multisampled_pixels(mode_value, normal_map_value, filter_value):
    """The pixel loop of _row_pixels for K > 1 samples a pixel, with the variant as constants;
    in two passes, as _one_sample_pixels, over runs of DEFERRED_RUN // K pixels (up to K
    shadings each). The second pass adds up each pixel's shadings in the order of the first."""
    def pixels(y, span0, span1, triangle_ids, attributes, texels, maps, constants, lighting,
               background, transparent, image, accumulator, deferred, mode, normal_map,
               filter_mode, multisampled):
        samples = triangle_ids.shape[2]
        shift = sample_grid_shift(triangle_ids, accumulator)
        run = max(1, DEFERRED_RUN // samples)
        for run0 in range(span0, span1, run):
            run1 = min(run0 + run, span1)
            shaded = 0
            for x in range(run0, run1):
                # Multisampling (render spec, "Quality settings beyond the handout"): each
                # triangle covering any of the pixel's samples is shaded once, at the pixel
                # centre, and its colour counts for the samples it covers.
                first = shaded
                for j in range(samples):
                    s = triangle_ids[y, x, j]
                    if s < 0 or _seen_before(triangle_ids, y, x, j, s):
                        continue
                    count = 1
                    for i in range(j + 1, samples):
                        count += triangle_ids[y, x, i] == s
                    _defer(deferred, shaded, x, _pixel_terms(
                        s, x, y, attributes, texels, maps, constants, lighting, filter_value,
                        mode_value, normal_map_value, shift))
                    deferred[D_COUNT, shaded] = count
                    shaded += 1
                if shaded == first:  # no triangle: the background
                    _store_mix(image, accumulator, y, x, 0.0, 0.0, 0.0, 0, samples, background,
                               transparent, shift)
            red = green = blue = 0.0
            covered = 0
            for i in range(shaded):
                r, g, b = _finish_deferred(deferred, i, lighting, mode_value)
                count = deferred[D_COUNT, i]
                red += count * min(max(r, 0.0), 1.0)
                green += count * min(max(g, 0.0), 1.0)
                blue += count * min(max(b, 0.0), 1.0)
                covered += np.int64(count)
                x = np.int64(deferred[D_X, i])
                if i + 1 == shaded or deferred[D_X, i + 1] != x:  # the pixel's last shading
                    _store_mix(image, accumulator, y, x, red, green, blue, covered, samples,
                               background, transparent, shift)
                    red = green = blue = 0.0
                    covered = 0
    return pixels


@njit(inline="always")
def _defer(deferred, i, x, terms):
    """Column i of deferred: pixel column x and _pixel_terms' result, for the second pass."""
    r, g, b, kr, kg, kb, oa, cosine, exponent, specular = terms
    deferred[D_X, i] = x
    deferred[D_RED, i] = r
    deferred[D_GREEN, i] = g
    deferred[D_BLUE, i] = b
    deferred[D_KR, i] = kr
    deferred[D_KG, i] = kg
    deferred[D_KB, i] = kb
    deferred[D_OA, i] = oa
    deferred[D_COSINE, i] = cosine
    deferred[D_EXPONENT, i] = exponent
    deferred[D_SPECULAR, i] = specular


@njit(inline="always")
def _finish_deferred(deferred, i, lighting, mode):
    """The colour after MaxToOne of the shading in column i of deferred: pow, then the rest."""
    phong = _phong(deferred[D_COSINE, i], deferred[D_EXPONENT, i])
    return _pixel_finish(deferred[D_RED, i], deferred[D_GREEN, i], deferred[D_BLUE, i],
                         deferred[D_KR, i], deferred[D_KG, i], deferred[D_KB, i],
                         deferred[D_OA, i], phong, deferred[D_SPECULAR, i] != 0.0, lighting,
                         mode)


@njit(inline="always")
def _seen_before(triangle_ids, y, x, j, s):
    """Whether an earlier sample of the pixel has triangle s (it was shaded then)."""
    for i in range(j):
        if triangle_ids[y, x, i] == s:
            return True
    return False


@njit(inline="always")
def _store_mix(image, accumulator, y, x, red, green, blue, covered, samples, background,
               transparent, shift):
    """A pixel from the sum of its covered samples' colours (each in [0, 1]): the mean of all
    its samples, the uncovered ones the background (transparent: the mean of the covered ones,
    alpha their share)."""
    if covered == 0:  # the background, inline (a call per pixel cost depth mode 5x)
        if accumulator.shape[0] == 0:
            for c in range(3):
                image[y, x, c] = 0 if transparent else _to_byte(background[c])
            if transparent:
                image[y, x, 3] = 0
        elif not transparent:
            _store(image, accumulator, y, x, background[0], background[1], background[2], False,
                   shift)
        return
    if transparent:
        inv = 1.0 / covered
        r, g, b = red * inv, green * inv, blue * inv
    else:  # all covered: rest is 0 and the sums are divided as they are
        rest = samples - covered
        inv = 1.0 / samples
        r = (red + rest * background[0]) * inv
        g = (green + rest * background[1]) * inv
        b = (blue + rest * background[2]) * inv
    _store(image, accumulator, y, x, r, g, b, transparent, shift)
    if transparent and covered < samples:
        image[y, x, 3] = _to_byte(covered / samples)


@njit(inline="always")
def _phong(cosine, exponent):
    """cosine^exponent for cosine >= 0, with pow only where it matters: 0^e = 0 for e > 0,
    and 0^0 = 1."""
    if cosine > 0.0:
        return cosine ** exponent
    return 1.0 if exponent == 0.0 else 0.0


@njit(inline="always")
def _pixel_finish(r, g, b, kr, kg, kb, observed_area, phong, specular, lighting, mode):
    """The colour after MaxToOne, from _pixel_terms' colour before the specular term, its k,
    OA and whether it has one (specular), and phong = max(0, reflect·(-v))^exponent."""
    if specular:
        r += kr * phong * observed_area
        g += kg * phong * observed_area
        b += kb * phong * observed_area
    if mode == MODE_COMBINED:
        r += lighting.ambient[0]
        g += lighting.ambient[1]
        b += lighting.ambient[2]
    # MaxToOne: if the largest channel exceeds 1, divide all three by it.
    top = max(r, max(g, b))
    if top > 1.0:
        r, g, b = r / top, g / top, b / top
    return r, g, b


@njit(inline="always")
def _pixel_terms(s, x, y, attributes, texels, maps, constants, lighting, filter_mode, mode,
                 normal_map, shift):
    """PixelShading of screen triangle s at the centre of pixel (x, y) up to Phong's pow:
    (r, g, b) before the specular term, (kr, kg, kb) and OA of that term, pow's base and
    exponent, and whether the pixel has the term at all; _pixel_finish does the rest (shift:
    sample_grid_shift's). The tuples are unpacked here, per pixel: without reference counting
    that costs nothing, and the compiler keeps what does not change in registers."""
    one_over_w, normal, face_normal, uv, tangent, handedness, world, materials, origin = \
        attributes
    lx, ly, lz = lighting.direction[0], lighting.direction[1], lighting.direction[2]
    intensity = lighting.intensity
    shininess = lighting.shininess
    camera = lighting.camera_position
    # Perspective-correct attributes from the triangle's planes (render spec,
    # "Attributes"): attr = Σ(λ·attr/w) / Σ(λ/w).
    dx = x - origin[s, 0]
    dy = y - origin[s, 1]
    inv_w = 1.0 / (one_over_w[s, 0] * dx + one_over_w[s, 1] * dy + one_over_w[s, 2])
    material = materials[s]
    nx, ny, nz = _at3(normal, s, dx, dy, inv_w)
    nx, ny, nz, ok = _normalize(nx, ny, nz)
    if not ok:  # a zero-length normal falls back to the face normal
        nx, ny, nz = face_normal[s, 0], face_normal[s, 1], face_normal[s, 2]
    u = v = 0.0
    du_dx = dv_dx = du_dy = dv_dy = 0.0
    if mode != MODE_OBSERVED_AREA or normal_map:  # conditions on constants alone are pruned
        u = _at(uv, s, 0, dx, dy, inv_w)
        v = _at(uv, s, 1, dx, dy, inv_w)
        if filter_mode == FILTER_TRILINEAR:
            # Analytic screen derivatives of u = u0 + P/W (P, W the planes of (u - u0)/w and
            # 1/w): ∂u/∂x = (P_x - (u - u0)·W_x) / W, in uv units per pixel. On a grid of
            # samples the planes step per sample: times the samples per pixel side (exact,
            # a power of two; 1 otherwise), the level of detail is the pixel's.
            side = np.float64(1 << shift)
            du_dx = (uv[s, 0, 0] - (u - uv[s, 0, 3]) * one_over_w[s, 0]) * inv_w * side
            du_dy = (uv[s, 0, 1] - (u - uv[s, 0, 3]) * one_over_w[s, 1]) * inv_w * side
            dv_dx = (uv[s, 1, 0] - (v - uv[s, 1, 3]) * one_over_w[s, 0]) * inv_w * side
            dv_dy = (uv[s, 1, 1] - (v - uv[s, 1, 3]) * one_over_w[s, 1]) * inv_w * side
    # Every map the pixel reads, first, so that the fetches do not wait for one another; the
    # maps of one size are read at one footprint, found by the first of them. (Texel cache
    # misses do not limit the stage: reading every map's first row instead, always cached,
    # left the textured scene's time unchanged at 640×480 and at 1080p.)
    at = NO_FOOTPRINT
    # A material without a normal map (width 0: a constant) has the unmapped normal.
    mapped = normal_map and maps[material, KIND_NORMAL, 1] > 0
    sr = sg = sb = dr = dg = db = kr = kg = kb = gloss = 0.0
    if mapped:
        sr, sg, sb, at = sample_shared(texels, maps, constants, material, KIND_NORMAL, u, v,
                                       filter_mode, du_dx, dv_dx, du_dy, dv_dy, at)
    if mode == MODE_DIFFUSE or mode == MODE_COMBINED:
        dr, dg, db, at = sample_shared(texels, maps, constants, material, KIND_DIFFUSE, u, v,
                                       filter_mode, du_dx, dv_dx, du_dy, dv_dy, at)
    if mode == MODE_SPECULAR or mode == MODE_COMBINED:
        kr, kg, kb, at = sample_shared(texels, maps, constants, material, KIND_SPECULAR, u, v,
                                       filter_mode, du_dx, dv_dx, du_dy, dv_dy, at)
        gloss, _, _, at = sample_shared(texels, maps, constants, material, KIND_GLOSS, u, v,
                                        filter_mode, du_dx, dv_dx, du_dy, dv_dy, at)
    if mapped:
        tx, ty, tz = _at3(tangent, s, dx, dy, inv_w)
        tx, ty, tz, ok = _normalize(tx, ty, tz)
        if not ok:
            tx, ty, tz = _perpendicular(nx, ny, nz)
        h = _at(handedness, s, 0, dx, dy, inv_w)
        sign = -1.0 if h < 0.0 else 1.0
        bx = sign * (ny * tz - nz * ty)
        by = sign * (nz * tx - nx * tz)
        bz = sign * (nx * ty - ny * tx)
        sr, sg, sb = 2.0 * sr - 1.0, 2.0 * sg - 1.0, 2.0 * sb - 1.0
        mx, my, mz, ok = _normalize(sr * tx + sg * bx + sb * nx,
                                    sr * ty + sg * by + sb * ny,
                                    sr * tz + sg * bz + sb * nz)
        if ok:
            nx, ny, nz = mx, my, mz

    observed_area = max(0.0, -(nx * lx + ny * ly + nz * lz))
    r = g = b = 0.0
    if mode == MODE_OBSERVED_AREA:
        r = g = b = observed_area
    if mode == MODE_DIFFUSE or mode == MODE_COMBINED:
        # E · albedo/π · OA, evaluated in the spec's order (so is specular below).
        r += intensity * dr / math.pi * observed_area
        g += intensity * dg / math.pi * observed_area
        b += intensity * db / math.pi * observed_area
    # k · phong · OA is exactly 0 where OA is 0 or k black (phong is at most 1): such a pixel
    # needs no view vector and no pow.
    specular = False
    cosine = exponent = 0.0
    if ((mode == MODE_SPECULAR or mode == MODE_COMBINED) and observed_area > 0.0
            and (kr != 0.0 or kg != 0.0 or kb != 0.0)):
        specular = True
        # v = normalize(pixel_world - camera); reflect(L, n) = L - 2(n·L)n.
        px, py, pz = _at3(world, s, dx, dy, inv_w)
        vx, vy, vz, ok = _normalize(px - camera[0], py - camera[1], pz - camera[2])
        n_dot_l = nx * lx + ny * ly + nz * lz
        rx = lx - 2.0 * n_dot_l * nx
        ry = ly - 2.0 * n_dot_l * ny
        rz = lz - 2.0 * n_dot_l * nz
        cosine = max(0.0, -(rx * vx + ry * vy + rz * vz))
        exponent = gloss * shininess
    return r, g, b, kr, kg, kb, observed_area, cosine, exponent, specular


@njit(parallel=True, cache=True, nogil=True)
def shade_depth(band_order, band_rows, triangle_ids, depth, z_min, z_max, background,
                transparent, image):
    """Depth mode in one pass: covered samples gray by (z - z_min)/(z_max - z_min), near dark,
    each of the K samples (triangle_ids and depth (H, W, K)) counting once. (Supersampled depth
    goes through accumulate_depth and resolve_depth.)"""
    height, width, samples = triangle_ids.shape
    span = z_max - z_min
    inv_span = 1.0 / span if span > 0.0 else 0.0
    no_accumulator = np.zeros((0, 0, image.shape[2]))
    for k in prange(band_order.shape[0]):
        row0 = band_order[k] * band_rows
        row1 = min(height, row0 + band_rows)
        for y in range(row0, row1):
            for x in range(width):
                gray = 0.0
                covered = 0
                for j in range(samples):
                    if triangle_ids[y, x, j] >= 0:
                        gray += min(max((depth[y, x, j] - z_min) * inv_span, 0.0), 1.0)
                        covered += 1
                _store_mix(image, no_accumulator, y, x, gray, gray, gray, covered, samples,
                           background, transparent, 0)


@njit(parallel=True, cache=True, nogil=True)
def resolve(accumulator, samples, transparent, image):
    """Box filter: the mean of the accumulated samples, rounded to 8 bits. Transparent: alpha
    is the covered share of the samples and RGB the mean of the covered ones (0 for none)."""
    height, width = image.shape[:2]
    for y in prange(height):
        for x in range(width):
            if transparent:
                covered = accumulator[y, x, 3]
                inv = 1.0 / covered if covered > 0.0 else 0.0
                image[y, x, 3] = _to_byte(covered / samples)
            else:
                inv = 1.0 / samples
            for c in range(3):
                image[y, x, c] = _to_byte(accumulator[y, x, c] * inv)


@njit(parallel=True, cache=True, nogil=True)
def accumulate_depth(band_order, band_rows, triangle_ids, depth, accumulator):
    """Depth mode, one supersampling pass: add each covered sample's z/w to accumulator[..., 0]
    and count it in accumulator[..., 1] (H, W, 3 or 4) float64 (one multisample: (H, W, 1)).
    The gray of a sample is affine in z, so resolve_depth can map the sums with the frame's one
    z range once every pass is in."""
    height, width = triangle_ids.shape[:2]
    shift = sample_grid_shift(triangle_ids, accumulator)
    for k in prange(band_order.shape[0]):
        row0 = band_order[k] * band_rows
        row1 = min(height, row0 + band_rows)
        for y in range(row0, row1):
            for x in range(width):
                if triangle_ids[y, x, 0] >= 0:
                    accumulator[y >> shift, x >> shift, 0] += depth[y, x, 0]
                    accumulator[y >> shift, x >> shift, 1] += 1.0


@njit(parallel=True, cache=True, nogil=True)
def resolve_depth(accumulator, samples, z_min, z_max, background, transparent, image):
    """Depth mode after every pass: the mean of the samples' grays (z - z_min)/(z_max - z_min),
    over the frame's one range, and the background for the samples no triangle covered
    (transparent: alpha the covered share, gray the mean over the covered samples)."""
    height, width = image.shape[:2]
    span = z_max - z_min
    inv_span = 1.0 / span if span > 0.0 else 0.0
    inv = 1.0 / samples
    for y in prange(height):
        for x in range(width):
            covered = accumulator[y, x, 1]
            gray_sum = (accumulator[y, x, 0] - covered * z_min) * inv_span
            if transparent:
                gray = _to_byte(gray_sum / covered) if covered > 0.0 else np.uint8(0)
                for c in range(3):
                    image[y, x, c] = gray
                image[y, x, 3] = _to_byte(covered * inv)
            else:
                for c in range(3):
                    image[y, x, c] = _to_byte((gray_sum + (samples - covered) * background[c])
                                              * inv)
