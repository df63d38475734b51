"""Texture sampling from the texture pool (render spec, "Textures", "Mipmaps", "Anisotropic").

The pool (rastercli.texture_pool) holds every level of every map in one (B,) uint8 array; a
map is a row of the (n_materials, K, 5) int64 descriptor table (K map kinds), its columns the
MAP_* constants.
Level k of a map is max(1, width >> k) × max(1, height >> k) texels, row-major with row 0 at the
top, and follows level k - 1: texel t of the map, counted over its levels, has its red at
MAP_BASE + t · MAP_STRIDE, then green and blue. The maps of a material that have one size are
interleaved texel by texel (stride 3 per map), so that the texels a fragment reads of them share
a cache line; a map another material pairs differently is apart (stride 3), so that no image is
stored twice. A map of width 0 is the constant of the same material and kind.

The shader reads texels in two passes over a run of fragments, sample_nearest and
sample_filtered, with the address, weight and gather
helpers inlined, so that a fragment's texel costs no call (LLVM does not inline them across
numba's compile units); sample_map reads one texel through them.
"""

import math
from collections import namedtuple

import numpy as np

from numba import njit

from rastercli.kernels import FILTER_ANISOTROPIC, FILTER_BILINEAR, FILTER_NEAREST, FILTER_TRILINEAR, \
    helper
from rastercli.kernels.powers import _bits

# The texture pool as the shader reads it (rastercli.texture_pool.TexturePool's arrays).
Textures = namedtuple("Textures", [
    "texels",  # (B,) uint8: every level of every map, a material's maps of one size interleaved
    "maps",  # (n_materials, K, 5) int64: per material and kind, the MAP_* columns below
    "constants",  # (n_materials, K, 3) float64: the value of a map of width 0
    "materials",  # (n_materials,) MATERIAL_DTYPE: how the shader reads each material's maps
])

# Per material, what the shader does with its texels beyond reading them: one record array, so
# that a new value is a field here and the line that reads it (each array a kernel takes is
# code in every call that passes it on).
MATERIAL_DTYPE = np.dtype([
    ("emissive_scale", np.float64, (3,)),  # what the emissive texel is multiplied by
    ("normal_scale", np.float64),  # glTF's normal scale on s.x and s.y; 1 for other materials
    ("metallic_roughness", np.bool_),  # the gloss kind is glTF's metallic-roughness
], align=True)

# Columns of the descriptor table.
MAP_BASE = 0  # the byte of level 0's first texel's red in the pool
MAP_WIDTH = 1  # level 0's size in texels; 0 means "the constant"
MAP_HEIGHT = 2
MAP_LEVELS = 3  # 1 without mipmaps
MAP_STRIDE = 4  # bytes from a texel of the map to the next: 3 × the maps interleaved with it
MAP_COLUMNS = 5

# Below this magnitude a floored texel coordinate converts to int64 exactly and wraps in
# integers; beyond it (and for inf and NaN) the rare float path below takes over.
_INT64_SAFE = 2.0 ** 62
# Below this magnitude an integral float f plus _INTEGER_BIAS lies in [2^52, 2^53), where a
# float is an integer in its low 52 bits: f + 2^51, which has f's remainder modulo any power of
# two up to 2^51 (_texel_indices).
_BIAS_SAFE = 2.0 ** 51
_INTEGER_BIAS = 1.5 * 2.0 ** 52
# k / 255.0 for every byte k, the very quotient a division gives, without the division.
_UNIT_OF_BYTE = np.arange(256) / 255.0


@njit(inline="always")
def _wrap(index, size):
    """An integral float index modulo size, as an int in [0, size), for any float: repeat
    wrapping, never out of bounds. Powers of two take a mask, other sizes a modulo only when the
    index is outside the first tile. Huge indices wrap by the float remainder, which is exact for
    every finite integral float (an int64 conversion would overflow); inf and NaN give 0."""
    if abs(index) < _INT64_SAFE:  # also false for NaN
        i = np.int64(index)
        if size & (size - 1) == 0:
            return i & (size - 1)
        if 0 <= i < size:
            return i
        return i % size  # numba's integer % is Python's: in [0, size) for a positive size
    if not math.isfinite(index):
        return np.int64(0)
    wrapped = np.int64(index % size)
    return wrapped if 0 <= wrapped < size else np.int64(0)


@njit(inline="always")
def nearest_texel(width, height, u, v):
    """The index of texel (floor(u·W) mod W, floor(v·H) mod H), counted from the map's first."""
    col = _wrap(np.floor(u * width), width)
    row = _wrap(np.floor(v * height), height)
    return row * width + col


@njit(inline="always")
def _bilinear_taps(offset, width, height, u, v):
    """The indices of the four texels of the level at `offset` (counted from the map's first
    texel) around (u·W - ½, v·H - ½), each wrapped, and their weights by distance: (t00, t01,
    t10, t11, w00, w01, w10, w11)."""
    x = u * width - 0.5
    y = v * height - 0.5
    x_floor = np.floor(x)
    y_floor = np.floor(y)
    fx = x - x_floor
    fy = y - y_floor
    c0 = _wrap(x_floor, width)
    c1 = c0 + 1
    if c1 == width:
        c1 = 0
    r0 = _wrap(y_floor, height)
    r1 = r0 + 1
    if r1 == height:
        r1 = 0
    return (offset + r0 * width + c0, offset + r0 * width + c1, offset + r1 * width + c0,
            offset + r1 * width + c1, (1.0 - fx) * (1.0 - fy), fx * (1.0 - fy), (1.0 - fx) * fy,
            fx * fy)


@njit(inline="always")
def _trilinear_lod(width, height, du_dx, dv_dx, du_dy, dv_dy, lod_bias):
    """Trilinear's level of detail λ = log2 ρ + lod_bias, log2 ρ taken as ½·log2 ρ² (one
    logarithm, no square root), with ρ the larger footprint in level-0 texels of a pixel step in
    x and in y; 0 for λ ≤ 0 and NaN derivatives."""
    sx = du_dx * width
    tx = dv_dx * height
    sy = du_dy * width
    ty = dv_dy * height
    rho2 = max(sx * sx + tx * tx, sy * sy + ty * ty)
    return _biased(0.5 * math.log2(rho2), lod_bias) if rho2 > 0.0 else 0.0


@njit(inline="always")
def _biased(lod, lod_bias):
    """lod + lod_bias where that is > 0, else 0 (magnified: level 0)."""
    lod = lod + lod_bias
    return lod if lod > 0.0 else 0.0


@njit(inline="always")
def _level_at(width, height, levels, lod):
    """The finer of the two levels trilinear blends at a level of detail lod >= 0, (offset,
    width, height) with the offset counted from the map's first texel, and the weight of the
    next one: level 0 alone (weight 0) for lod 0, the last level alone from lod >= levels - 1
    on."""
    last = levels - 1
    base = last if lod >= last else np.int64(math.floor(lod))
    frac = 0.0 if base == last else lod - base
    offset = 0
    for _ in range(base):
        offset += width * height
        width = max(1, width >> 1)
        height = max(1, height >> 1)
    return offset, width, height, frac


@njit(inline="always")
def _anisotropic_footprint(width, height, max_anisotropy, du_dx, dv_dx, du_dy, dv_dy,
                           lod_bias):
    """The probes of anisotropic filtering (render spec, "Quality settings beyond the
    handout"): their count N, the uv derivative d along the longer axis (x on a tie), and the
    level of detail of every probe, λ = log2(ρmax / N) + lod_bias (0 for λ ≤ 0).
    N = min(ceil(ρmax/ρmin), max_anisotropy), max_anisotropy when ρmin = 0; a footprint that is
    not finite (NaN or infinite derivatives, or a square that overflows) is trilinear's one
    lookup at (u, v)."""
    sx = du_dx * width
    tx = dv_dx * height
    sy = du_dy * width
    ty = dv_dy * height
    rho_x = math.sqrt(sx * sx + tx * tx)
    rho_y = math.sqrt(sy * sy + ty * ty)
    if not (math.isfinite(rho_x) and math.isfinite(rho_y)):  # no footprint to probe along
        return np.int64(1), 0.0, 0.0, _trilinear_lod(width, height, du_dx, dv_dx, du_dy, dv_dy,
                                                     lod_bias)
    along_x = rho_x >= rho_y
    rho_max = rho_x if along_x else rho_y
    rho_min = rho_y if along_x else rho_x
    probes = max_anisotropy
    if rho_min > 0.0:
        elongation = rho_max / rho_min
        if elongation < max_anisotropy:
            probes = max(1, np.int64(math.ceil(elongation)))
    ratio = rho_max / probes
    lod = _biased(math.log2(ratio), lod_bias) if ratio > 0.0 else 0.0
    du = du_dx if along_x else du_dy
    dv = dv_dx if along_x else dv_dy
    return probes, du, dv, lod


@njit(inline="always")
def _gather(texels, base, stride, t00, t01, t10, t11, w00, w01, w10, w11):
    """Σ weight · texel over four texels of the map at base with stride (MAP_BASE, MAP_STRIDE),
    as floats in [0, 1]."""
    b00 = base + t00 * stride
    b01 = base + t01 * stride
    b10 = base + t10 * stride
    b11 = base + t11 * stride
    red = (w00 * texels[b00] + w01 * texels[b01] + w10 * texels[b10]
           + w11 * texels[b11]) / 255.0
    green = (w00 * texels[b00 + 1] + w01 * texels[b01 + 1] + w10 * texels[b10 + 1]
             + w11 * texels[b11 + 1]) / 255.0
    blue = (w00 * texels[b00 + 2] + w01 * texels[b01 + 2] + w10 * texels[b10 + 2]
            + w11 * texels[b11 + 2]) / 255.0
    return red, green, blue


@helper(nogil=True, _nrt=False)
def sample_filtered(textures, reads, materials, u, v, derivatives, filter_mode, max_anisotropy,
                    lod_bias, out, count, taps, weights):
    """Each map kind in reads (K,) bool at (u[i], v[i]), i < count, of material materials[i],
    with a bilinear, trilinear or anisotropic filter_mode, into out (K, 3, n) float64: texel/255
    for images, else the constant. derivatives (4, n) are the uv derivatives (du/dx, dv/dx,
    du/dy, dv/dy, uv units per pixel), read with lod_bias (added to the level of detail) by
    trilinear and anisotropic only, max_anisotropy (1…16) by anisotropic only; trilinear on a map
    without mipmaps is bilinear. taps (4, n) int64 and weights (4, n) float64 are scratch.

    Bilinear reads a stretch of one material and a map at a time, as sample_nearest does
    (_bilinear_stretches), where every map it reads has sides that are powers of two and every
    floored coordinate is below 2^51 texels; else the run goes as trilinear's does. Trilinear and anisotropic go fragment by fragment: the maps of a material with one
    size and level count share their footprint, level and bilinear taps, found once per probe,
    then read in each map. Either way each map's value is the same sum in the same order as when
    it is read alone: the same bits."""
    if filter_mode == FILTER_BILINEAR and _bilinear_stretches(textures, reads, materials, u, v,
                                                              out, count, taps, weights):
        return
    texels, maps, constants = textures.texels, textures.maps, textures.constants
    kinds = reads.shape[0]
    for i in range(count):
        material = materials[i]
        done = 0  # bit k: out[k] is final
        for leader in range(kinds):
            if not reads[leader] or done & (1 << leader):
                continue
            width = maps[material, leader, MAP_WIDTH]
            if width == 0:
                out[leader, 0, i] = constants[material, leader, 0]
                out[leader, 1, i] = constants[material, leader, 1]
                out[leader, 2, i] = constants[material, leader, 2]
                done |= 1 << leader
                continue
            height = maps[material, leader, MAP_HEIGHT]
            levels = maps[material, leader, MAP_LEVELS]
            group = 0  # the kinds read whose maps are of the leader's size
            for kind in range(leader, kinds):
                if (reads[kind] and not done & (1 << kind)
                        and maps[material, kind, MAP_WIDTH] == width
                        and maps[material, kind, MAP_HEIGHT] == height
                        and maps[material, kind, MAP_LEVELS] == levels):
                    group |= 1 << kind
                    out[kind, 0, i] = 0.0
                    out[kind, 1, i] = 0.0
                    out[kind, 2, i] = 0.0
            done |= group
            du_dx, dv_dx = derivatives[0, i], derivatives[1, i]
            du_dy, dv_dy = derivatives[2, i], derivatives[3, i]
            lod = 0.0
            probes = 1
            du = dv = 0.0
            if filter_mode == FILTER_TRILINEAR and levels > 1:
                lod = _trilinear_lod(width, height, du_dx, dv_dx, du_dy, dv_dy, lod_bias)
            elif filter_mode == FILTER_ANISOTROPIC:
                probes, du, dv, lod = _anisotropic_footprint(width, height, max_anisotropy,
                                                             du_dx, dv_dx, du_dy, dv_dy,
                                                             lod_bias)
            level_offset, level_width, level_height, frac = _level_at(width, height, levels, lod)
            next_offset = level_offset + level_width * level_height
            next_width = max(1, level_width >> 1)
            next_height = max(1, level_height >> 1)
            for probe in range(1, probes + 1):
                pu, pv = u[i], v[i]
                if probes > 1:
                    along = probe / (probes + 1) - 0.5
                    pu = u[i] + du * along
                    pv = v[i] + dv * along
                t00, t01, t10, t11, w00, w01, w10, w11 = _bilinear_taps(
                    level_offset, level_width, level_height, pu, pv)
                c00 = c01 = c10 = c11 = np.int64(0)
                v00 = v01 = v10 = v11 = 0.0
                if frac > 0.0:
                    c00, c01, c10, c11, v00, v01, v10, v11 = _bilinear_taps(
                        next_offset, next_width, next_height, pu, pv)
                for kind in range(leader, kinds):
                    if not group & (1 << kind):
                        continue
                    base = maps[material, kind, MAP_BASE]
                    stride = maps[material, kind, MAP_STRIDE]
                    r, g, b = _gather(texels, base, stride, t00, t01, t10, t11,
                                      w00, w01, w10, w11)
                    if frac > 0.0:
                        r1, g1, b1 = _gather(texels, base, stride, c00, c01, c10, c11,
                                             v00, v01, v10, v11)
                        r = (1.0 - frac) * r + frac * r1
                        g = (1.0 - frac) * g + frac * g1
                        b = (1.0 - frac) * b + frac * b1
                    out[kind, 0, i] += r
                    out[kind, 1, i] += g
                    out[kind, 2, i] += b
            if probes > 1:
                for kind in range(leader, kinds):
                    if group & (1 << kind):
                        out[kind, 0, i] /= probes
                        out[kind, 1, i] /= probes
                        out[kind, 2, i] /= probes


@helper(nogil=True, _nrt=False)
def sample_nearest(textures, reads, materials, u, v, out, count, rows):
    """Each map kind in reads (K,) bool at (u[i], v[i]), i < count, of material materials[i],
    with the nearest filter, into out (K, 3, n) float64: texel/255 for images, else the
    constant. rows (n,) int64 is scratch.

    A stretch of fragments of one material at a time (a run of the benchmark scenes is one), a
    map at a time (_read_nearest): first every fragment's texel address, shared by the
    material's maps of one size, then each map's texels in a loop that does nothing else, so
    that the loads that miss the cache wait side by side instead of one after another."""
    if count == 0:
        return
    end = _stretch_end(materials, 0, count)
    if end == count:  # one material
        _read_nearest(textures, reads, materials[0], u, v, out, 0, count, rows)
        return
    start = 0
    while start < count:
        end = _stretch_end(materials, start, count)
        _read_nearest(textures, reads, materials[start], u, v, out, start, end, rows)
        start = end


@njit(inline="always")
def _stretch_end(materials, start, count):
    """The end of the stretch of fragments from start on that are of materials[start]."""
    end = start + 1
    while end < count and materials[end] == materials[start]:
        end += 1
    return end


@helper(nogil=True, _nrt=False)
def _read_nearest(textures, reads, material, u, v, out, start, end, rows):
    """sample_nearest of fragments start…end - 1, all of one material (a function of its own:
    numba's inliner would type it again at each of sample_nearest's two calls)."""
    texels, maps = textures.texels, textures.maps
    width_found = height_found = -1
    for kind in range(reads.shape[0]):
        width, height = _image_size(textures, reads, material, kind, out, start, end)
        if width == 0:
            continue
        if width != width_found or height != height_found:
            _texel_indices(width, height, u, v, rows, start, end)
            width_found, height_found = width, height
        base = maps[material, kind, MAP_BASE]
        stride = maps[material, kind, MAP_STRIDE]
        for i in range(start, end):
            b = base + rows[i] * stride
            out[kind, 0, i] = _UNIT_OF_BYTE[texels[b]]
            out[kind, 1, i] = _UNIT_OF_BYTE[texels[b + 1]]
            out[kind, 2, i] = _UNIT_OF_BYTE[texels[b + 2]]


@njit(inline="always")
def _bilinear_stretches(textures, reads, materials, u, v, out, count, taps, weights):
    """sample_filtered's bilinear filter a stretch of one material and a map at a time, as
    _read_nearest reads: the taps and weights of every fragment first, shared by the material's
    maps of one size (_bilinear_run), then each map's texels. False as soon as a map read has a
    side that is not a power of two, or a floored coordinate is 2^51 texels or more, infinite
    or NaN: then sample_filtered reads the run as trilinear's, which overwrites all of out."""
    texels, maps = textures.texels, textures.maps
    start = 0
    while start < count:
        end = _stretch_end(materials, start, count)
        material = materials[start]
        width_found = height_found = -1
        for kind in range(reads.shape[0]):
            width, height = _image_size(textures, reads, material, kind, out, start, end)
            if width == 0:
                continue
            if width != width_found or height != height_found:
                if not _bilinear_run(width, height, u, v, taps, weights, start, end):
                    return False
                width_found, height_found = width, height
            base = maps[material, kind, MAP_BASE]
            stride = maps[material, kind, MAP_STRIDE]
            for i in range(start, end):
                red, green, blue = _gather(texels, base, stride, taps[0, i], taps[1, i],
                                           taps[2, i], taps[3, i], weights[0, i], weights[1, i],
                                           weights[2, i], weights[3, i])
                out[kind, 0, i] = red
                out[kind, 1, i] = green
                out[kind, 2, i] = blue
        start = end
    return True


@njit(inline="always")
def _image_size(textures, reads, material, kind, out, start, end):
    """(width, height) of the material's image of a kind read; (0, 0) for a kind not read, and
    for a map of width 0, whose constant is then written into out[kind] for fragments
    start…end - 1."""
    if not reads[kind]:
        return np.int64(0), np.int64(0)
    width = textures.maps[material, kind, MAP_WIDTH]
    if width == 0:
        _read_constant(textures, material, kind, out, start, end)
        return np.int64(0), np.int64(0)
    return width, textures.maps[material, kind, MAP_HEIGHT]


@njit(inline="always")
def _read_constant(textures, material, kind, out, start, end):
    """The constant of a map of width 0 into out[kind] for fragments start…end - 1."""
    red = textures.constants[material, kind, 0]
    green = textures.constants[material, kind, 1]
    blue = textures.constants[material, kind, 2]
    for i in range(start, end):
        out[kind, 0, i] = red
        out[kind, 1, i] = green
        out[kind, 2, i] = blue


@njit(inline="always")
def _texel_indices(width, height, u, v, rows, start, end):
    """rows[i] = nearest_texel(width, height, u[i], v[i]) for i in start…end - 1. For a map
    whose sides are powers of two, first in a loop LLVM vectorizes: the floored coordinates
    wrapped by a mask on the bits of f + _INTEGER_BIAS (the CPUs this targets have no packed
    conversion from float64 to int64), which is nearest_texel's result wherever |f| < 2^51;
    where some coordinate is not (huge, infinite or NaN), the run again through nearest_texel."""
    if width & (width - 1) == 0 and height & (height - 1) == 0:
        col_mask = np.uint64(width - 1)
        row_mask = np.uint64(height - 1)
        shift = _log2_of_power(col_mask)
        outside = False
        for i in range(start, end):
            x = np.floor(u[i] * width)
            y = np.floor(v[i] * height)
            outside |= not (abs(x) < _BIAS_SAFE and abs(y) < _BIAS_SAFE)
            col = _bits(x + _INTEGER_BIAS) & col_mask
            row = _bits(y + _INTEGER_BIAS) & row_mask
            rows[i] = (row << shift) | col
        if not outside:
            return
    for i in range(start, end):
        rows[i] = nearest_texel(width, height, u[i], v[i])


@njit(inline="always")
def _bilinear_run(width, height, u, v, taps, weights, start, end):
    """_bilinear_taps of level 0 for i in start…end - 1, the four texels' indices into taps[:, i]
    and their weights into weights[:, i], in a loop LLVM vectorizes (as _texel_indices: a
    neighbour's column or row is the next one masked), and True; False, with nothing of use
    written, for a map whose sides are not both powers of two or where some floored coordinate
    is 2^51 or more, infinite or NaN."""
    if width & (width - 1) != 0 or height & (height - 1) != 0:
        return False
    col_mask = np.uint64(width - 1)
    row_mask = np.uint64(height - 1)
    shift = _log2_of_power(col_mask)
    one = np.uint64(1)
    outside = False
    for i in range(start, end):
        x = u[i] * width - 0.5
        y = v[i] * height - 0.5
        x_floor = np.floor(x)
        y_floor = np.floor(y)
        outside |= not (abs(x_floor) < _BIAS_SAFE and abs(y_floor) < _BIAS_SAFE)
        fx = x - x_floor
        fy = y - y_floor
        c0 = _bits(x_floor + _INTEGER_BIAS) & col_mask
        c1 = (c0 + one) & col_mask
        r0 = _bits(y_floor + _INTEGER_BIAS) & row_mask
        r1 = (r0 + one) & row_mask
        taps[0, i] = (r0 << shift) | c0
        taps[1, i] = (r0 << shift) | c1
        taps[2, i] = (r1 << shift) | c0
        taps[3, i] = (r1 << shift) | c1
        weights[0, i] = (1.0 - fx) * (1.0 - fy)
        weights[1, i] = fx * (1.0 - fy)
        weights[2, i] = (1.0 - fx) * fy
        weights[3, i] = fx * fy
    return not outside


@njit(inline="always")
def _log2_of_power(mask):
    """log2 of a power of two, as a uint64, from that power minus 1 (a uint64 mask)."""
    shift = np.uint64(0)
    while (np.uint64(1) << shift) <= mask:
        shift += np.uint64(1)
    return shift


@helper
def sample_map(textures, material, kind, u, v, filter_mode, du_dx, dv_dx, du_dy, dv_dy,
               max_anisotropy, lod_bias):
    """One map of one material at (u, v), (r, g, b) float64, as the shader's sampling passes
    read it for a fragment that reads that kind alone: for compiled code outside the shader
    (tests). kind is a KIND_* tag, filter_mode a FILTER_* tag; the other arguments are
    sample_filtered's."""
    reads = np.zeros(textures.maps.shape[1], np.bool_)
    reads[kind] = True
    materials = np.full(1, material, np.int64)
    us = np.full(1, np.float64(u))
    vs = np.full(1, np.float64(v))
    out = np.empty((reads.shape[0], 3, 1))
    if filter_mode == FILTER_NEAREST:
        sample_nearest(textures, reads, materials, us, vs, out, 1, np.empty(1, np.int64))
    else:
        derivatives = np.empty((4, 1))
        derivatives[0, 0] = du_dx
        derivatives[1, 0] = dv_dx
        derivatives[2, 0] = du_dy
        derivatives[3, 0] = dv_dy
        sample_filtered(textures, reads, materials, us, vs, derivatives, filter_mode,
                        max_anisotropy, lod_bias, out, 1, np.empty((4, 1), np.int64),
                        np.empty((4, 1)))
    return out[kind, 0, 0], out[kind, 1, 0], out[kind, 2, 0]
