"""Shading stage: PixelShading of every visible pixel, then MaxToOne and 8-bit rounding.

Render spec, "Attributes", "Textures" and "PixelShading". The shader runs once per pixel, on the
triangle the raster stage left visible there, and interpolates only what the mode needs.
"""

import math
from collections import namedtuple

import numpy as np
from numba import njit

from rastercli.fixedpoint import MSAA_POSITIONS_16TH, SUBPIXEL_HALF, SUBPIXEL_ONE
from rastercli.kernels import DIELECTRIC_KS, FILTER_ANISOTROPIC, FILTER_NEAREST, \
    FILTER_TRILINEAR, KIND_COUNT, KIND_DIFFUSE, KIND_EMISSIVE, KIND_GLOSS, KIND_NORMAL, \
    KIND_SPECULAR, MODE_COMBINED, MODE_DIFFUSE, MODE_OBSERVED_AREA, MODE_SPECULAR, \
    SPECULAR_AA_TOKSVIG, helper
from rastercli.kernels.claim import claim
from rastercli.kernels.powers import pow_run
from rastercli.kernels.texture import MAP_WIDTH, sample_filtered, sample_nearest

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
    "color",  # (S, 3, 4) float64: the vertex colour, which tints the albedo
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
    "color",  # (N, 3) float64: the vertex colours, or (0, 3) without them
    "double_sided",  # (M,) bool: not culled, and its back faces shaded with the normal flipped
])


@helper
def _normalize(x, y, z):
    """(unit vector, True), or the input and False when its length is about zero."""
    length = math.sqrt(x * x + y * y + z * z)
    if length <= 1e-20:
        return x, y, z, False
    inv = 1.0 / length
    return x * inv, y * inv, z * inv, True


@helper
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


@helper
def _to_byte(c):
    """round(clamp(c, 0, 1) · 255)."""
    return np.uint8(np.rint(min(max(c, 0.0), 1.0) * 255.0))


@njit(inline="always")
def _put_bytes(image, y, x, r, g, b):
    """Pixel (y, x) of an opaque 8-bit image without an accumulator: _store's bytes, inlined
    into depth mode's loop over every pixel. A call of _store_mix there passed the options and
    both buffers, dozens of words, for three bytes, and took half of the mode's shading."""
    image[y, x, 0] = _to_byte(r)
    image[y, x, 1] = _to_byte(g)
    image[y, x, 2] = _to_byte(b)


@helper(_nrt=False)
def _store(image, accumulator, y, x, r, g, b, options, transparent):
    """Write one covered sample: 8-bit into the image (alpha 255 when transparent), or, when
    options.accumulate, add it to the float accumulator (H, W, 3 or 4: the count of covered
    samples last) at pixel (y >> grid_shift, x >> grid_shift)."""
    if not options.accumulate:
        image[y, x, 0] = _to_byte(r)
        image[y, x, 1] = _to_byte(g)
        image[y, x, 2] = _to_byte(b)
        if transparent:
            image[y, x, 3] = 255
    else:
        row = y >> options.grid_shift
        column = x >> options.grid_shift
        accumulator[row, column, 0] += min(max(r, 0.0), 1.0)
        accumulator[row, column, 1] += min(max(g, 0.0), 1.0)
        accumulator[row, column, 2] += min(max(b, 0.0), 1.0)
        if transparent:
            accumulator[row, column, 3] += 1.0


@helper(_nrt=False)
def _store_background(image, accumulator, y, x0, x1, options):
    """The background into pixels x0…x1 - 1 of row y: the colour, or with a transparent
    background (0, 0, 0, 0), which adds nothing to an accumulator."""
    background = options.background
    if not options.accumulate:
        r, g, b = _to_byte(background[0]), _to_byte(background[1]), _to_byte(background[2])
        if options.transparent:
            r = g = b = 0
        for x in range(x0, x1):
            image[y, x, 0] = r
            image[y, x, 1] = g
            image[y, x, 2] = b
            if options.transparent:
                image[y, x, 3] = 0
    elif not options.transparent:
        for x in range(x0, x1):
            _store(image, accumulator, y, x, background[0], background[1], background[2],
                   options, False)


@helper(_nrt=False)
def _store_mix(image, accumulator, y, x, red, green, blue, covered, samples, options):
    """A pixel from the sum of its covered samples' colours (each in [0, 1]): the mean of all
    its samples, the uncovered ones the background (transparent: the mean of the covered ones,
    alpha their share)."""
    background = options.background
    transparent = options.transparent
    if covered == 0:
        if not options.accumulate:
            for c in range(3):
                image[y, x, c] = 0 if transparent else _to_byte(background[c])
            if transparent:
                image[y, x, 3] = 0
        elif not transparent:
            _store(image, accumulator, y, x, background[0], background[1], background[2],
                   options, False)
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
    _store(image, accumulator, y, x, r, g, b, options, transparent)
    if transparent and covered < samples:
        image[y, x, 3] = _to_byte(covered / samples)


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


@helper(_nrt=False, forceinline=True)
def _set_planes(plane, values, i0, i1, i2, weights, row, s, q):
    """The planes of every component of one attribute. Inlined by LLVM (forceinline), not by
    numba: numba's inliner would type and lower it again at each of its six calls, while a
    call per attribute and triangle passed every array's shape and strides, and was most of
    the stage's time."""
    for c in range(plane.shape[1]):
        _set_plane(plane, s, c, _corner(values, i0, i1, i2, weights, row, 0, c),
                   _corner(values, i0, i1, i2, weights, row, 1, c),
                   _corner(values, i0, i1, i2, weights, row, 2, c), q)


@helper(_nrt=False)
def _at(plane, s, c, dx, dy, inv_w):
    """Component c of a perspective-correct attribute at (dx, dy) from the planes' origin."""
    return plane[s, c, 3] + (plane[s, c, 0] * dx + plane[s, c, 1] * dy + plane[s, c, 2]) * inv_w


@helper(_nrt=False)
def _at3(plane, s, dx, dy, inv_w):
    """Components 0, 1 and 2 of _at (one inlined call instead of three: numba's inliner costs
    compile time per call)."""
    return (plane[s, 0, 3] + (plane[s, 0, 0] * dx + plane[s, 0, 1] * dy + plane[s, 0, 2]) * inv_w,
            plane[s, 1, 3] + (plane[s, 1, 0] * dx + plane[s, 1, 1] * dy + plane[s, 1, 2]) * inv_w,
            plane[s, 2, 3] + (plane[s, 2, 0] * dx + plane[s, 2, 1] * dy + plane[s, 2, 2]) * inv_w)


@njit(inline="always")
def _negate_planes(plane, s):
    """The attribute of screen triangle s negated: every coefficient of its planes."""
    for c in range(plane.shape[1]):
        for k in range(4):
            plane[s, c, k] = -plane[s, c, k]


@njit(cache=True, nogil=True)
def setup_attributes(chunks, taken, visible, screen, mesh, options, attributes):
    """Write the attribute planes (Attributes, all rows S) of every screen triangle marked in
    visible (S,) uint8, for the attributes the options need (the normal always), a chunk of
    triangles (c, 2) int64 [start, stop) at a time: each call claims the next chunk left,
    counting in taken (1,) int64, which every thread's call shares (kernels.claim). Each row is
    its triangle's own.

    screen: ScreenTriangles of the setup stage; mesh: WorldMesh, the vertices in world space;
    options: ShadeOptions. Barycentrics come from the snapped triangle's exact edge functions
    (render spec, "Attributes"): λ_k/w is affine in the screen, so its plane is exact up to
    rounding; it is taken at the triangle's first pixel (its box's top-left corner) so that the
    pixel offsets the shader multiplies stay small.
    """
    edges, areas, zw, weights = screen.edges, screen.areas, screen.zw, screen.weights
    world = mesh.world
    one_over_w = attributes.one_over_w
    face_normal = attributes.face_normal
    q = np.empty((3, 3))
    chunk = claim(taken)
    while chunk < chunks.shape[0]:
        for s in range(chunks[chunk, 0], chunks[chunk, 1]):
            if not visible[s]:
                continue
            x0 = screen.x0[s]
            y0 = screen.y0[s]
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
            attributes.origin[s, 0] = x0
            attributes.origin[s, 1] = y0
            f = screen.mesh_triangle[s]
            row = screen.clip_row[s]
            i0, i1, i2 = mesh.triangles[f, 0], mesh.triangles[f, 1], mesh.triangles[f, 2]
            attributes.material[s] = mesh.triangle_materials[f]
            _set_planes(attributes.normal, mesh.normal, i0, i1, i2, weights, row, s, q)
            ex, ey, ez = (world[i1, 0] - world[i0, 0], world[i1, 1] - world[i0, 1],
                          world[i1, 2] - world[i0, 2])
            fx, fy, fz = (world[i2, 0] - world[i0, 0], world[i2, 1] - world[i0, 1],
                          world[i2, 2] - world[i0, 2])
            face_normal[s, 0], face_normal[s, 1], face_normal[s, 2], ok = _normalize(
                ey * fz - ez * fy, ez * fx - ex * fz, ex * fy - ey * fx)
            if options.needs_uv:
                _set_planes(attributes.uv, mesh.uv, i0, i1, i2, weights, row, s, q)
            if options.normal_map:
                _set_planes(attributes.tangent, mesh.tangent, i0, i1, i2, weights, row, s, q)
                _set_planes(attributes.handedness, mesh.handedness, i0, i1, i2, weights, row, s,
                            q)
            if options.needs_world:
                _set_planes(attributes.world, world, i0, i1, i2, weights, row, s, q)
            if options.vertex_colors:
                _set_planes(attributes.color, mesh.color, i0, i1, i2, weights, row, s, q)
            if screen.back[s] and mesh.double_sided[f]:
                # The normal flipped: n, the tangent and the handedness negated, so that the
                # binormal h·cross(n, t) turns too and the normal map's n turns as a whole.
                _negate_planes(attributes.normal, s)
                for c in range(3):
                    face_normal[s, c] = -face_normal[s, c]
                if options.normal_map:
                    _negate_planes(attributes.tangent, s)
                    _negate_planes(attributes.handedness, s)
        chunk = claim(taken)


# What the shader is asked to do, chosen once per render: flags and tags read per run of
# fragments, never per pixel, so that one compiled shader serves every mode and setting.
ShadeOptions = namedtuple("ShadeOptions", [
    "mode",  # a MODE_* tag (not depth)
    "normal_map",  # bool: the normal map is on and some material has one
    "filter_mode",  # a FILTER_* tag
    "max_anisotropy",  # int, 1…16: the most probes of anisotropic filtering
    "lod_bias",  # float: added to the level of detail of trilinear and anisotropic
    "specular_aa",  # a SPECULAR_AA_* tag
    "reads",  # (K,) bool: whether the shader reads each map kind (KIND_*, K = KIND_COUNT)
    "needs_uv",  # bool: the mode reads a map
    "needs_world",  # bool: the mode has a specular term, which needs the view vector
    "accumulate",  # bool: add each sample to the float accumulator (supersampling)
    "grid_shift",  # int: log2 of the samples per pixel side on a grid of samples, else 0
    "centroid",  # bool: with multisamples, shade at the mean of the covered samples' positions
    "vertex_colors",  # bool: the interpolated vertex colour tints the albedo and glTF's ks
    "transparent",  # bool: RGBA output; the accumulator counts covered samples last
    "background",  # (3,) float64
])

# The bands of rows the threads of one pass shade, as the raster stage left them: each call
# claims the next band of `order` until none is left (kernels.claim).
Bands = namedtuple("Bands", [
    "order",  # (b,) int64: the bands to shade, in the order they are claimed
    "taken",  # (1,) int64: how many of them calls have claimed, shared by the pass's threads
    "rows",  # int: rows per band
    "spans",  # (B, 2) int64: the first and last column where a band can have a triangle
])

# The fragments of one run of a row: a covered (pixel, screen triangle) pair each, up to RUN,
# as structure-of-arrays, so that every pass over them is one simple loop. Written pass by
# pass: gather (x, triangle, count), interpolate (material … world), sample (texel), normal
# map (normal), light (color … exponent), finish.
Fragments = namedtuple("Fragments", [
    "x",  # (RUN,) int64: the column
    "triangle",  # (RUN,) int64: the screen triangle
    "count",  # (RUN,) float64: how many of the pixel's samples it covers
    "material",  # (RUN,) int64
    "mapped",  # (RUN,) bool: the material has a normal map (when the normal map is on)
    "normal_scale",  # (RUN,) float64: the material's scale of s.x and s.y (normal map on)
    # (RUN,) float64: the shaded point's offset from the triangle's planes' origin; with
    # options.centroid, from _centroid_offsets to _interpolate, its offset from the pixel centre.
    "dx",
    "dy",
    "inv_w",  # (RUN,) float64: w at the pixel, 1 / (1/w)
    "normal",  # (3, RUN) float64, unit, world space
    "uv",  # (2, RUN) float64
    "uv_derivatives",  # (4, RUN) float64: du/dx, dv/dx, du/dy, dv/dy per pixel (mipmaps)
    "tangent",  # (3, RUN) float64, unit
    "unit",  # (RUN,) bool: the interpolated normal (then tangent) had a length (_normalize_run)
    "handedness",  # (RUN,) float64: ±1
    "normal_length",  # (RUN,) float64: Toksvig's ℓ of the normal map's texel, 1 without one
    "world",  # (3, RUN) float64: the world position
    "tint",  # (3, RUN) float64: the vertex colour (with options.vertex_colors)
    "texel",  # (K, 3, RUN) float64: each map kind's value (KIND_*; emissive times its scale)
    "texel_row",  # (RUN,) int64: scratch of nearest sampling, a texel's index in its map
    "texel_taps",  # (4, RUN) int64: scratch of bilinear sampling, the four texels' indices
    "tap_weights",  # (4, RUN) float64: scratch of bilinear sampling, their weights
    "metallic_roughness",  # (RUN,) bool: the gloss texel is glTF's metallic-roughness
    "color",  # (3, RUN) float64: the colour before the specular term
    "observed_area",  # (RUN,) float64
    "cosine",  # (RUN,) float64: max(0, reflect(L, n)·(-v)), Phong's base
    "exponent",  # (RUN,) float64: gloss · shininess or glTF's of roughness (Toksvig's e')
    "specular_scale",  # (RUN,) float64: the specular term's factor, 1 but for Toksvig's energy
    "specular",  # (RUN,) bool: whether the fragment has a specular term at all
    "phong",  # (RUN,) float64: cosine^exponent
    "power_base",  # (RUN,) float64: scratch, pow_run's bases
])
# The most length a unit normal loses to 8-bit rounding, √3/255 (render spec, "Specular
# anti-aliasing"): a single texel of a normal map counts as unit.
_BYTE_ROUNDING_LENGTH = math.sqrt(3.0) / 255.0
# The least roughness of glTF's Phong exponent (2/α² - 2)/4, α = max(roughness, 0.05)² (render
# spec, "glTF 2.0, STL and PLY, as read"): 79999.5 at most.
_MIN_ROUGHNESS = 0.05
# Per multisample count k: the k positions (x, y) from the pixel centre, in pixels (centroid
# shading). A constant of the compiled code, so that no call passes it.
def _sample_offsets() -> np.ndarray:
    k = max(MSAA_POSITIONS_16TH)
    table = np.zeros((k + 1, k, 2))
    for count, positions in MSAA_POSITIONS_16TH.items():
        table[count, :count] = np.array(positions) / 16.0
    return table


SAMPLE_OFFSETS = _sample_offsets()
# Fragments per run: the scratch arrays of a band (about 40 KB) stay in the first-level cache.
RUN = 256


@helper
def new_fragments():
    """Room for one run's Fragments."""
    return Fragments(
        x=np.empty(RUN, np.int64), triangle=np.empty(RUN, np.int64), count=np.empty(RUN),
        material=np.empty(RUN, np.int64), mapped=np.empty(RUN, np.bool_),
        normal_scale=np.ones(RUN),
        dx=np.empty(RUN), dy=np.empty(RUN),
        inv_w=np.empty(RUN), normal=np.empty((3, RUN)), uv=np.zeros((2, RUN)),
        uv_derivatives=np.zeros((4, RUN)), tangent=np.empty((3, RUN)),
        unit=np.empty(RUN, np.bool_), handedness=np.empty(RUN), normal_length=np.ones(RUN),
        world=np.empty((3, RUN)),
        tint=np.empty((3, RUN)), texel=np.zeros((KIND_COUNT, 3, RUN)),
        texel_row=np.empty(RUN, np.int64), texel_taps=np.empty((4, RUN), np.int64),
        tap_weights=np.empty((4, RUN)),
        metallic_roughness=np.zeros(RUN, np.bool_), color=np.empty((3, RUN)),
        observed_area=np.empty(RUN), cosine=np.empty(RUN), exponent=np.empty(RUN),
        specular_scale=np.ones(RUN), specular=np.empty(RUN, np.bool_), phong=np.empty(RUN),
        power_base=np.empty(RUN))


@njit(inline="always")
def _band_extent(bands, band, height, width):
    """Rows row0…row1 - 1 and the pixels span0…span1 - 1 of a band in which it has covered
    samples: (row0, row1, span0, span1)."""
    row0 = band * bands.rows
    span0 = min(bands.spans[band, 0], width)
    return (row0, min(height, row0 + bands.rows), span0,
            max(bands.spans[band, 1] + 1, span0))


@njit(cache=True, nogil=True)
def shade(bands, triangle_ids, attributes, textures, lighting, options, image, accumulator):
    """Write image (H, W, 3 or 4) uint8, or add to accumulator (H, W, 3 or 4) float64 when
    options.accumulate, from the visible screen triangle per sample (triangle_ids (H, W, K)
    int32, -1 for none, K the multisamples).

    bands: Bands, the bands this call shades (a thread's share); attributes: Attributes set up
    for the visible triangles; textures: Textures; lighting: Lighting; options: ShadeOptions.
    """
    height, width = triangle_ids.shape[:2]
    fragments = new_fragments()
    column0 = np.int64(0)  # a variable: a literal 0 would compile the callee again
    k = claim(bands.taken)
    while k < bands.order.shape[0]:
        row0, row1, span0, span1 = _band_extent(bands, bands.order[k], height, width)
        for y in range(row0, row1):
            _store_background(image, accumulator, y, column0, span0, options)
            _store_background(image, accumulator, y, span1, width, options)
            _shade_row(y, span0, span1, triangle_ids, attributes, textures, lighting, options,
                       image, accumulator, fragments)
        k = claim(bands.taken)


@helper(nogil=True, _nrt=False)
def _shade_row(y, span0, span1, triangle_ids, attributes, textures, lighting, options, image,
               accumulator, fragments):
    """Pixels span0…span1 - 1 of row y, a run at a time, each pass over the whole run. Compiled
    without reference counting (it allocates nothing): no atomic operations per call."""
    samples = triangle_ids.shape[2]
    run = max(1, RUN // samples)  # pixels per run: up to RUN fragments
    for run0 in range(span0, span1, run):
        count = _gather_fragments(y, run0, min(run0 + run, span1), triangle_ids, options,
                                  image, accumulator, fragments)
        if count == 0:
            continue
        if options.centroid:
            _centroid_offsets(y, triangle_ids, fragments, count)
        _interpolate(y, attributes, textures, options, fragments, count)
        _sample_maps(attributes, textures, options, fragments, count)
        if options.normal_map:
            _apply_normal_map(fragments, count)
        _light(attributes, lighting, options, fragments, count)
        _finish(y, samples, lighting, options, image, accumulator, fragments, count)


@helper(nogil=True, _nrt=False)
def _gather_fragments(y, x0, x1, triangle_ids, options, image, accumulator, fragments):
    """The fragments of pixels x0…x1 - 1 of row y, in pixel order; a pixel no triangle covers
    gets the background at once. Multisampling (render spec, "Quality settings beyond the
    handout"): each triangle covering any of the pixel's samples is one fragment, shaded at the
    pixel centre (with options.centroid, see _centroid_offsets), counting for the samples it
    covers."""
    samples = triangle_ids.shape[2]
    count = 0
    none = 0.0  # variables, not literals, for the one compiled _store_mix
    uncovered = 0
    for x in range(x0, x1):
        first = count
        for j in range(samples):
            s = triangle_ids[y, x, j]
            if s < 0 or _seen_before(triangle_ids, y, x, j, s):
                continue
            covers = 1
            for i in range(j + 1, samples):
                covers += triangle_ids[y, x, i] == s
            fragments.x[count] = x
            fragments.triangle[count] = s
            fragments.count[count] = covers
            count += 1
        if count == first:
            _store_mix(image, accumulator, y, x, none, none, none, uncovered, samples, options)
    return count


@helper(nogil=True, _nrt=False)
def _centroid_offsets(y, triangle_ids, fragments, count):
    """Centroid shading (render spec, "Centroid shading"): each fragment's offset from its pixel
    centre to the mean of the positions of the samples its triangle covers there, (0, 0) when it
    covers them all, into fragments.dx and dy, where _interpolate adds the rest. A pass of its
    own, so that without the setting the gather loop is as it was."""
    samples = triangle_ids.shape[2]
    offsets = SAMPLE_OFFSETS[samples]
    for f in range(count):
        x = fragments.x[f]
        s = fragments.triangle[f]
        ox = 0.0
        oy = 0.0
        if fragments.count[f] < samples:
            for i in range(samples):
                if triangle_ids[y, x, i] == s:
                    ox += offsets[i, 0]
                    oy += offsets[i, 1]
            ox /= fragments.count[f]
            oy /= fragments.count[f]
        fragments.dx[f] = ox
        fragments.dy[f] = oy


@helper(_nrt=False)
def _seen_before(triangle_ids, y, x, j, s):
    """Whether an earlier sample of the pixel has triangle s (it was shaded then)."""
    for i in range(j):
        if triangle_ids[y, x, i] == s:
            return True
    return False


@helper(nogil=True, _nrt=False, error_model="numpy")
def _interpolate(y, attributes, textures, options, fragments, count):
    """Perspective-correct attributes (render spec, "Attributes"): attr = Σ(λ·attr/w) / Σ(λ/w),
    from the triangle's planes at the point the fragment is shaded (the pixel centre, or its
    centroid offset), for what the options need: the unit normal always (the face
    normal where it has no length), uv and its screen derivatives, the tangent frame, the
    world position; with the normal map, whether each fragment's material has one. One loop
    per attribute, each without branches (a fallback is computed and selected)."""
    one_over_w = attributes.one_over_w
    origin = attributes.origin
    # The point shaded: the pixel centre, or with centroid shading the offset from it that
    # _centroid_offsets left in dx, dy. Two loops, so that the one without it has no test.
    if options.centroid:
        for i in range(count):
            s = fragments.triangle[i]
            dx = fragments.x[i] - origin[s, 0] + fragments.dx[i]
            dy = y - origin[s, 1] + fragments.dy[i]
            fragments.dx[i] = dx
            fragments.dy[i] = dy
            fragments.inv_w[i] = 1.0 / (one_over_w[s, 0] * dx + one_over_w[s, 1] * dy
                                        + one_over_w[s, 2])
            fragments.material[i] = attributes.material[s]
    else:
        for i in range(count):
            s = fragments.triangle[i]
            dx = fragments.x[i] - origin[s, 0]
            dy = y - origin[s, 1]
            fragments.dx[i] = dx
            fragments.dy[i] = dy
            fragments.inv_w[i] = 1.0 / (one_over_w[s, 0] * dx + one_over_w[s, 1] * dy
                                        + one_over_w[s, 2])
            fragments.material[i] = attributes.material[s]
    normal = attributes.normal
    face_normal = attributes.face_normal
    _interpolate3(normal, fragments, fragments.normal, count)
    _normalize_run(fragments.normal, fragments.unit, count)
    for i in range(count):  # a zero-length normal falls back to the face normal
        if not fragments.unit[i]:
            s = fragments.triangle[i]
            fragments.normal[0, i] = face_normal[s, 0]
            fragments.normal[1, i] = face_normal[s, 1]
            fragments.normal[2, i] = face_normal[s, 2]
    if options.needs_uv:
        uv = attributes.uv
        for i in range(count):
            s = fragments.triangle[i]
            dx = fragments.dx[i]
            dy = fragments.dy[i]
            inv_w = fragments.inv_w[i]
            fragments.uv[0, i] = _at(uv, s, 0, dx, dy, inv_w)
            fragments.uv[1, i] = _at(uv, s, 1, dx, dy, inv_w)
        if options.filter_mode == FILTER_TRILINEAR or options.filter_mode == FILTER_ANISOTROPIC:
            # Analytic screen derivatives of u = u0 + P/W (P, W the planes of (u - u0)/w and
            # 1/w): ∂u/∂x = (P_x - (u - u0)·W_x) / W, in uv units per pixel. On a grid of
            # samples the planes step per sample: times the samples per pixel side (exact, a
            # power of two), so the level of detail is the pixel's.
            side = np.float64(1 << options.grid_shift)
            for i in range(count):
                s = fragments.triangle[i]
                inv_w = fragments.inv_w[i]
                du = fragments.uv[0, i] - uv[s, 0, 3]
                dv = fragments.uv[1, i] - uv[s, 1, 3]
                fragments.uv_derivatives[0, i] = (
                    (uv[s, 0, 0] - du * one_over_w[s, 0]) * inv_w * side)
                fragments.uv_derivatives[1, i] = (
                    (uv[s, 1, 0] - dv * one_over_w[s, 0]) * inv_w * side)
                fragments.uv_derivatives[2, i] = (
                    (uv[s, 0, 1] - du * one_over_w[s, 1]) * inv_w * side)
                fragments.uv_derivatives[3, i] = (
                    (uv[s, 1, 1] - dv * one_over_w[s, 1]) * inv_w * side)
    if options.normal_map:
        maps = textures.maps
        for i in range(count):  # a normal map of width 0 is a constant: the unmapped normal
            fragments.mapped[i] = maps[fragments.material[i], KIND_NORMAL, MAP_WIDTH] > 0
            fragments.normal_scale[i] = textures.materials[fragments.material[i]].normal_scale
        handedness = attributes.handedness
        _interpolate3(attributes.tangent, fragments, fragments.tangent, count)
        _normalize_run(fragments.tangent, fragments.unit, count)
        for i in range(count):
            if not fragments.unit[i]:  # a zero-length tangent: one perpendicular to n
                fragments.tangent[0, i], fragments.tangent[1, i], fragments.tangent[2, i] = \
                    _perpendicular(fragments.normal[0, i], fragments.normal[1, i],
                                   fragments.normal[2, i])
            h = _at(handedness, fragments.triangle[i], 0, fragments.dx[i], fragments.dy[i],
                    fragments.inv_w[i])
            fragments.handedness[i] = -1.0 if h < 0.0 else 1.0
    if options.needs_world:
        _interpolate3(attributes.world, fragments, fragments.world, count)
    if options.vertex_colors:
        _interpolate3(attributes.color, fragments, fragments.tint, count)


@helper(nogil=True, _nrt=False, error_model="numpy")
def _normalize_run(vectors, unit, count):
    """_normalize of vectors (3, RUN) in place, and unit[i] whether vector i had a length: a
    loop of its own, without branches and over contiguous rows, which LLVM vectorizes (the
    loops that gather the planes by triangle stay scalar, and would wait for each square root
    and division in turn)."""
    for i in range(count):
        x, y, z = vectors[0, i], vectors[1, i], vectors[2, i]
        length = math.sqrt(x * x + y * y + z * z)
        ok = not length <= 1e-20  # as _normalize: NaN counts as a length
        inv = 1.0 / length
        vectors[0, i] = x * inv if ok else x
        vectors[1, i] = y * inv if ok else y
        vectors[2, i] = z * inv if ok else z
        unit[i] = ok


@helper(nogil=True, _nrt=False)
def _interpolate3(plane, fragments, out, count):
    """A 3-component attribute's planes (S, 3, 4) at each fragment into out (3, RUN), as is
    (no normalization): the world position, the vertex colour."""
    for i in range(count):
        x, y, z = _at3(plane, fragments.triangle[i], fragments.dx[i], fragments.dy[i],
                       fragments.inv_w[i])
        out[0, i] = x
        out[1, i] = y
        out[2, i] = z


@helper(nogil=True, _nrt=False)
def _sample_maps(attributes, textures, options, fragments, count):
    """Each map kind the options read (options.reads), for every fragment; the
    emissive map times its material's scale; with the gloss map, whether it is the material's
    metallic-roughness. (The per-material values are gathered in loops of their own: a gather
    keeps LLVM from vectorizing the loop it is in.)"""
    if options.filter_mode == FILTER_NEAREST:
        sample_nearest(textures, options.reads, fragments.material, fragments.uv[0],
                       fragments.uv[1], fragments.texel, count, fragments.texel_row)
    else:
        sample_filtered(textures, options.reads, fragments.material, fragments.uv[0],
                        fragments.uv[1], fragments.uv_derivatives, options.filter_mode,
                        options.max_anisotropy, options.lod_bias, fragments.texel, count,
                        fragments.texel_taps, fragments.tap_weights)
    if options.reads[KIND_EMISSIVE]:
        texel = fragments.texel
        for i in range(count):
            scale = textures.materials[fragments.material[i]].emissive_scale
            texel[KIND_EMISSIVE, 0, i] *= scale[0]
            texel[KIND_EMISSIVE, 1, i] *= scale[1]
            texel[KIND_EMISSIVE, 2, i] *= scale[2]
    if options.reads[KIND_GLOSS]:
        for i in range(count):
            fragments.metallic_roughness[i] = (
                textures.materials[fragments.material[i]].metallic_roughness)


@helper(nogil=True, _nrt=False, error_model="numpy")
def _apply_normal_map(fragments, count):
    """n = normalize(s.x·tangent + s.y·binormal + s.z·n), s = 2·rgb - 1 with s.x and s.y times
    the material's normal scale, and binormal = h · cross(n, tangent) (render spec,
    "PixelShading"), for the fragments whose material has a normal map (fragments.mapped).
    Computed for every fragment and selected, so that the loop has no branch."""
    normal = fragments.normal
    tangent = fragments.tangent
    texel = fragments.texel
    for i in range(count):
        nx, ny, nz = normal[0, i], normal[1, i], normal[2, i]
        tx, ty, tz = tangent[0, i], tangent[1, i], tangent[2, i]
        sign = fragments.handedness[i]
        bx = sign * (ny * tz - nz * ty)
        by = sign * (nz * tx - nx * tz)
        bz = sign * (nx * ty - ny * tx)
        sr = 2.0 * texel[KIND_NORMAL, 0, i] - 1.0
        sg = 2.0 * texel[KIND_NORMAL, 1, i] - 1.0
        sb = 2.0 * texel[KIND_NORMAL, 2, i] - 1.0
        scale = fragments.normal_scale[i]
        xr = sr * scale
        xg = sg * scale
        mx, my, mz, ok = _normalize(xr * tx + xg * bx + sb * nx, xr * ty + xg * by + sb * ny,
                                    xr * tz + xg * bz + sb * nz)
        use = fragments.mapped[i] & ok
        normal[0, i] = mx if use else nx
        normal[1, i] = my if use else ny
        normal[2, i] = mz if use else nz
        # Toksvig's ℓ: the length of the filtered texel (unscaled: the map's own normals are
        # unit), a unit one's 8-bit rounding forgiven.
        length = min(1.0, math.sqrt(sr * sr + sg * sg + sb * sb) + _BYTE_ROUNDING_LENGTH)
        fragments.normal_length[i] = length if use else 1.0


@helper(nogil=True, _nrt=False, error_model="numpy")
def _light(attributes, lighting, options, fragments, count):
    """PixelShading up to Phong's pow: OA, the colour before the specular term, and pow's base
    and exponent where the fragment has a specular term. A loop per term, each without
    branches, so that LLVM vectorizes them."""
    mode = options.mode
    lx, ly, lz = lighting.direction[0], lighting.direction[1], lighting.direction[2]
    normal = fragments.normal
    observed_area = fragments.observed_area
    color = fragments.color
    texel = fragments.texel
    for i in range(count):
        observed_area[i] = max(0.0, -(normal[0, i] * lx + normal[1, i] * ly
                                      + normal[2, i] * lz))
    if mode == MODE_OBSERVED_AREA:
        for i in range(count):
            color[0, i] = observed_area[i]
            color[1, i] = observed_area[i]
            color[2, i] = observed_area[i]
    elif mode == MODE_DIFFUSE or mode == MODE_COMBINED:
        # E · albedo/π · OA, evaluated in the spec's order (so is specular below).
        intensity = lighting.intensity
        if not options.vertex_colors:
            for i in range(count):
                oa = observed_area[i]
                color[0, i] = 0.0 + intensity * texel[KIND_DIFFUSE, 0, i] / math.pi * oa
                color[1, i] = 0.0 + intensity * texel[KIND_DIFFUSE, 1, i] / math.pi * oa
                color[2, i] = 0.0 + intensity * texel[KIND_DIFFUSE, 2, i] / math.pi * oa
        else:  # the albedo tinted: albedo · vertex colour
            tint = fragments.tint
            for i in range(count):
                oa = observed_area[i]
                color[0, i] = 0.0 + intensity * (texel[KIND_DIFFUSE, 0, i] * tint[0, i]) \
                    / math.pi * oa
                color[1, i] = 0.0 + intensity * (texel[KIND_DIFFUSE, 1, i] * tint[1, i]) \
                    / math.pi * oa
                color[2, i] = 0.0 + intensity * (texel[KIND_DIFFUSE, 2, i] * tint[2, i]) \
                    / math.pi * oa
    else:
        for i in range(count):
            color[0, i] = 0.0
            color[1, i] = 0.0
            color[2, i] = 0.0
    if mode == MODE_SPECULAR or mode == MODE_COMBINED:
        cx, cy, cz = (lighting.camera_position[0], lighting.camera_position[1],
                      lighting.camera_position[2])
        shininess = lighting.shininess
        world = fragments.world
        cosine = fragments.cosine
        for i in range(count):
            # v = normalize(pixel_world - camera); reflect(L, n) = L - 2(n·L)n.
            vx, vy, vz, ok = _normalize(world[0, i] - cx, world[1, i] - cy, world[2, i] - cz)
            nx, ny, nz = normal[0, i], normal[1, i], normal[2, i]
            n_dot_l = nx * lx + ny * ly + nz * lz
            rx = lx - 2.0 * n_dot_l * nx
            ry = ly - 2.0 * n_dot_l * ny
            rz = lz - 2.0 * n_dot_l * nz
            cosine[i] = max(0.0, -(rx * vx + ry * vy + rz * vz))
        if options.vertex_colors:
            # glTF: ks = mix(0.04, base·colour, metallic) (render spec, "glTF 2.0, STL and PLY,
            # as read") of the specular map's mix(0.04, base, metallic): its part beyond
            # 0.04·(1 - metallic) takes the colour. Other materials' ks stays as it is.
            tint = fragments.tint
            for i in range(count):
                metallic = texel[KIND_GLOSS, 2, i]
                dielectric = DIELECTRIC_KS * (1.0 - metallic)
                tinted = fragments.metallic_roughness[i] & (metallic > 0.0)
                for c in range(3):
                    k = texel[KIND_SPECULAR, c, i]
                    texel[KIND_SPECULAR, c, i] = (dielectric + (k - dielectric) * tint[c, i]
                                                  if tinted else k)
        # k · phong · OA is exactly 0 where OA is 0 or k black (phong is at most 1): such a
        # fragment has no specular term, so no pow.
        for i in range(count):
            fragments.specular[i] = (observed_area[i] > 0.0) & (
                (texel[KIND_SPECULAR, 0, i] != 0.0) | (texel[KIND_SPECULAR, 1, i] != 0.0)
                | (texel[KIND_SPECULAR, 2, i] != 0.0))
        for i in range(count):
            term = fragments.specular[i]
            cosine[i] = cosine[i] if term else 0.0
            # gloss · shininess, or glTF's exponent of the filtered roughness (its green).
            roughness = max(texel[KIND_GLOSS, 1, i], _MIN_ROUGHNESS)
            alpha = roughness * roughness
            exponent = ((2.0 / (alpha * alpha) - 2.0) / 4.0 if fragments.metallic_roughness[i]
                        else texel[KIND_GLOSS, 0, i] * shininess)
            fragments.exponent[i] = exponent if term else 0.0
        if options.specular_aa == SPECULAR_AA_TOKSVIG and options.normal_map:
            # Toksvig's factor for the Blinn-Phong exponent 4e, back to Phong's e, and his
            # energy term (render spec, "Specular anti-aliasing").
            for i in range(count):
                e = fragments.exponent[i]
                length = fragments.normal_length[i]
                factor = length / (length + 4.0 * e * (1.0 - length))
                fragments.exponent[i] = factor * e
                fragments.specular_scale[i] = (1.0 + factor * e) / (1.0 + e)
    else:
        for i in range(count):
            fragments.specular[i] = False
            fragments.cosine[i] = 0.0
            fragments.exponent[i] = 0.0


@helper(nogil=True, _nrt=False, error_model="numpy")
def _finish(y, samples, lighting, options, image, accumulator, fragments, count):
    """Phong's pow, the specular term, ambient, emission and MaxToOne per fragment, then each
    pixel from the sum of its fragments' colours (in gather order) and its background samples.
    pow is pow_run's, a loop of its own; the colour arithmetic after it is a loop without
    branches; the stores, which scatter, come last."""
    phong = fragments.phong
    cosine = fragments.cosine
    exponent = fragments.exponent
    base = fragments.power_base
    for i in range(count):  # pow_run's domain; the rest is selected below
        c = cosine[i]
        base[i] = c if c > 0.0 else 1.0
    pow_run(base, exponent, phong, count)
    for i in range(count):
        # cosine^exponent for cosine >= 0: pow only where it matters, 0^e = 0 for e > 0,
        # 0^0 = 1, and 1^e = 1 for any e (as C's pow).
        c = cosine[i]
        zero = 1.0 if exponent[i] == 0.0 else 0.0
        power = (1.0 if c == 1.0 else phong[i]) if c > 0.0 else zero
        phong[i] = power * fragments.specular_scale[i] if fragments.specular[i] else 0.0
    color = fragments.color
    k = fragments.texel
    ambient_r, ambient_g, ambient_b = (lighting.ambient[0], lighting.ambient[1],
                                       lighting.ambient[2])
    combined = options.mode == MODE_COMBINED
    # Emission, in combined mode only, is read only where some material has it (Renderer).
    emits = combined & options.reads[KIND_EMISSIVE]
    for i in range(count):
        r, g, b = color[0, i], color[1, i], color[2, i]
        term = fragments.specular[i]
        oa = fragments.observed_area[i]
        r = r + k[KIND_SPECULAR, 0, i] * phong[i] * oa if term else r
        g = g + k[KIND_SPECULAR, 1, i] * phong[i] * oa if term else g
        b = b + k[KIND_SPECULAR, 2, i] * phong[i] * oa if term else b
        r = r + ambient_r if combined else r
        g = g + ambient_g if combined else g
        b = b + ambient_b if combined else b
        r = r + k[KIND_EMISSIVE, 0, i] if emits else r
        g = g + k[KIND_EMISSIVE, 1, i] if emits else g
        b = b + k[KIND_EMISSIVE, 2, i] if emits else b
        # MaxToOne: if the largest channel exceeds 1, divide all three by it.
        top = max(r, max(g, b))
        over = top > 1.0
        color[0, i] = min(max(r / top if over else r, 0.0), 1.0)
        color[1, i] = min(max(g / top if over else g, 0.0), 1.0)
        color[2, i] = min(max(b / top if over else b, 0.0), 1.0)
    if samples == 1:  # a pixel's one fragment is the pixel (as _store_mix would give it)
        transparent = options.transparent
        for i in range(count):
            _store(image, accumulator, y, fragments.x[i], color[0, i], color[1, i], color[2, i],
                   options, transparent)
        return
    red = green = blue = 0.0
    covered = 0
    for i in range(count):
        weight = fragments.count[i]
        red += weight * color[0, i]
        green += weight * color[1, i]
        blue += weight * color[2, i]
        covered += np.int64(weight)
        x = fragments.x[i]
        if i + 1 == count or fragments.x[i + 1] != x:  # the pixel's last fragment
            _store_mix(image, accumulator, y, x, red, green, blue, covered, samples, options)
            red = green = blue = 0.0
            covered = 0


@njit(cache=True, nogil=True)
def depth_range(bands, triangle_ids, depth, found):
    """The least and the greatest z/w of the covered samples (triangle_ids and depth (H, W, K))
    in the bands this call claims, folded into found (2,) float64, which starts as (inf, -inf):
    so it is still that where no sample is covered. Depth mode's range, before either pass
    below; the columns outside a band's span have no covered sample (shade)."""
    height, width, samples = triangle_ids.shape
    z_min, z_max = found[0], found[1]
    k = claim(bands.taken)
    while k < bands.order.shape[0]:
        row0, row1, span0, span1 = _band_extent(bands, bands.order[k], height, width)
        for y in range(row0, row1):
            for x in range(span0, span1):
                for j in range(samples):
                    if triangle_ids[y, x, j] >= 0:
                        z = depth[y, x, j]
                        z_min = min(z_min, z)
                        z_max = max(z_max, z)
        k = claim(bands.taken)
    found[0] = z_min
    found[1] = z_max


@njit(cache=True, nogil=True)
def shade_depth(bands, triangle_ids, depth, z_min, z_max, options, image):
    """Depth mode in one pass: covered samples gray by (z - z_min)/(z_max - z_min), near dark,
    each of the K samples (triangle_ids and depth (H, W, K)) counting once (options.accumulate
    is False: supersampled depth goes through accumulate_depth and resolve_depth)."""
    height, width, samples = triangle_ids.shape
    span = z_max - z_min
    inv_span = 1.0 / span if span > 0.0 else 0.0
    no_accumulator = np.zeros((0, 0, image.shape[2]))
    background = options.background
    plain = not options.transparent  # options.accumulate is False
    inv = 1.0 / samples
    k = claim(bands.taken)
    while k < bands.order.shape[0]:
        row0 = bands.order[k] * bands.rows
        row1 = min(height, row0 + bands.rows)
        for y in range(row0, row1):
            for x in range(width):
                gray = 0.0
                covered = 0
                for j in range(samples):
                    if triangle_ids[y, x, j] >= 0:
                        gray += min(max((depth[y, x, j] - z_min) * inv_span, 0.0), 1.0)
                        covered += 1
                if plain and covered == 0:  # _store_mix's colours, stored without a call
                    _put_bytes(image, y, x, background[0], background[1], background[2])
                elif plain:
                    rest = samples - covered
                    _put_bytes(image, y, x, (gray + rest * background[0]) * inv,
                               (gray + rest * background[1]) * inv,
                               (gray + rest * background[2]) * inv)
                else:
                    _store_mix(image, no_accumulator, y, x, gray, gray, gray, covered,
                               samples, options)
        k = claim(bands.taken)


@njit(cache=True, nogil=True)
def resolve(accumulator, samples, transparent, rows, image):
    """Box filter: the mean of the accumulated samples, rounded to 8 bits, in the image rows
    rows[0]…rows[1] - 1 (a thread's share). Transparent: alpha is the covered share of the
    samples and RGB the mean of the covered ones (0 for none)."""
    width = image.shape[1]
    for y in range(rows[0], rows[1]):
        for x in range(width):
            if transparent:
                covered = accumulator[y, x, 3]
                inv = 1.0 / covered if covered > 0.0 else 0.0
                image[y, x, 3] = _to_byte(covered / samples)
            else:
                inv = 1.0 / samples
            for c in range(3):
                image[y, x, c] = _to_byte(accumulator[y, x, c] * inv)


@njit(cache=True, nogil=True)
def accumulate_depth(bands, triangle_ids, depth, grid_shift, accumulator):
    """Depth mode, one supersampling pass: add each covered sample's z/w to accumulator[..., 0]
    and count it in accumulator[..., 1] (H, W, 3 or 4) float64 (one multisample: (H, W, 1)),
    at pixel (y >> grid_shift, x >> grid_shift). The gray of a sample is affine in z, so
    resolve_depth can map the sums with the frame's one z range once every pass is in."""
    height, width = triangle_ids.shape[:2]
    k = claim(bands.taken)
    while k < bands.order.shape[0]:
        row0 = bands.order[k] * bands.rows
        row1 = min(height, row0 + bands.rows)
        for y in range(row0, row1):
            for x in range(width):
                if triangle_ids[y, x, 0] >= 0:
                    accumulator[y >> grid_shift, x >> grid_shift, 0] += depth[y, x, 0]
                    accumulator[y >> grid_shift, x >> grid_shift, 1] += 1.0
        k = claim(bands.taken)


@njit(cache=True, nogil=True)
def resolve_depth(accumulator, samples, z_min, z_max, background, transparent, rows, image):
    """Depth mode after every pass: the mean of the samples' grays (z - z_min)/(z_max - z_min),
    over the frame's one range, and the background for the samples no triangle covered
    (transparent: alpha the covered share, gray the mean over the covered samples), in the
    image rows rows[0]…rows[1] - 1."""
    width = image.shape[1]
    span = z_max - z_min
    inv_span = 1.0 / span if span > 0.0 else 0.0
    inv = 1.0 / samples
    for y in range(rows[0], rows[1]):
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


def last_passes(bands, triangle_ids, attributes, textures, lighting, options, image,
                accumulator) -> list:
    """The passes shade calls last, each with arguments of the types shade passes them, for
    shade's own arguments: (kernel, arguments) pairs, for rastercli.compiling, which compiles
    them in this process while another compiles shade (shade then finds them in the cache)."""
    fragments = new_fragments.py_func()
    count = np.int64(0)
    return [(_light, (attributes, lighting, options, fragments, count)),
            (_finish, (np.int64(0), np.int64(triangle_ids.shape[2]), lighting, options, image,
                       accumulator, fragments, count))]
