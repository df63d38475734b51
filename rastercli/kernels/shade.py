"""Shading stage: PixelShading of every visible pixel, then MaxToOne and 8-bit rounding.

Render spec, "Attributes", "Textures" and "PixelShading". The shader runs once per pixel, on the
triangle the raster stage left visible there, and interpolates only what the mode needs.
"""

import math

import numpy as np
from numba import njit, prange

from rastercli.fixedpoint import SUBPIXEL_HALF, SUBPIXEL_ONE
from rastercli.kernels import MODE_COMBINED, MODE_DIFFUSE, MODE_OBSERVED_AREA, MODE_SPECULAR

# The layout of the `params` array of shade().
P_LIGHT = 0  # 3: unit direction from the light
P_INTENSITY = 3
P_SHININESS = 4
P_AMBIENT = 5  # 3
P_CAMERA = 8  # 3: camera position in world space
PARAM_COUNT = 11


@njit(cache=True)
def _wrap(index, size):
    """An integral float index modulo size, as an int in [0, size). The float remainder is exact
    for every finite integral float, so huge texture coordinates wrap like small ones, and the
    texel is never out of bounds (where an int64 conversion first would overflow)."""
    wrapped = index % size if math.isfinite(index) else 0.0
    result = np.int64(wrapped)
    return result if 0 <= result < size else 0


@njit(inline="always")
def _texel(texture, u, v, bilinear):
    """The texture at (u, v) with repeat wrapping, row 0 at the top, as floats in [0, 1].

    Nearest (the render spec's): texel (floor(u·W) mod W, floor(v·H) mod H). Bilinear: the four
    texels around (u·W - ½, v·H - ½), weighted by distance, each wrapped.
    """
    h = texture.shape[0]
    w = texture.shape[1]
    if not bilinear:
        col = _wrap(np.floor(u * w), w)
        row = _wrap(np.floor(v * h), h)
        return (texture[row, col, 0] / 255.0, texture[row, col, 1] / 255.0,
                texture[row, col, 2] / 255.0)
    x = u * w - 0.5
    y = v * h - 0.5
    x_floor = np.floor(x)
    y_floor = np.floor(y)
    fx = x - x_floor
    fy = y - y_floor
    c0 = _wrap(x_floor, w)
    c1 = (c0 + 1) % w
    r0 = _wrap(y_floor, h)
    r1 = (r0 + 1) % h
    w00 = (1.0 - fx) * (1.0 - fy)
    w01 = fx * (1.0 - fy)
    w10 = (1.0 - fx) * fy
    w11 = fx * fy
    red = (w00 * texture[r0, c0, 0] + w01 * texture[r0, c1, 0] + w10 * texture[r1, c0, 0]
           + w11 * texture[r1, c1, 0]) / 255.0
    green = (w00 * texture[r0, c0, 1] + w01 * texture[r0, c1, 1] + w10 * texture[r1, c0, 1]
             + w11 * texture[r1, c1, 1]) / 255.0
    blue = (w00 * texture[r0, c0, 2] + w01 * texture[r0, c1, 2] + w10 * texture[r1, c0, 2]
            + w11 * texture[r1, c1, 2]) / 255.0
    return red, green, blue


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
def _store(image, accumulator, y, x, r, g, b):
    """Write one sample: 8-bit into the image, or add it to the float accumulator (H, W, 3)
    when supersampling (the accumulator is (0, 0, 3) otherwise)."""
    if accumulator.shape[0] == 0:
        image[y, x, 0] = _to_byte(r)
        image[y, x, 1] = _to_byte(g)
        image[y, x, 2] = _to_byte(b)
    else:
        accumulator[y, x, 0] += min(max(r, 0.0), 1.0)
        accumulator[y, x, 1] += min(max(g, 0.0), 1.0)
        accumulator[y, x, 2] += min(max(b, 0.0), 1.0)


@njit(parallel=True, cache=True, nogil=True)
def shade(band_order, band_rows, triangle_ids, edges, areas, info, zw, weights, triangles,
          world, world_normals, world_tangents, handedness, uvs,
          diffuse_map, normal_map, specular_map, gloss_map, mode, use_normal_map, bilinear,
          params, background, image, accumulator):
    """Write image (H, W, 3) uint8, or add to accumulator (H, W, 3) float64, from the visible
    triangle per pixel.

    Vertex arrays are per mesh vertex: world (N, 3), world_normals (N, 3), world_tangents (N, 3)
    float64; handedness (N,) and uvs (N, 2) float32. Maps are (h, w, 3) uint8, any (1, 1, 3)
    where the mode does not read them. mode is a MODE_* tag (not depth), params is laid out as the
    P_* constants say, background (3,) float64 in [0, 1].
    """
    height, width = triangle_ids.shape
    lx, ly, lz = params[P_LIGHT], params[P_LIGHT + 1], params[P_LIGHT + 2]
    intensity = params[P_INTENSITY]
    shininess = params[P_SHININESS]
    mapped = use_normal_map
    needs_uv = mode != MODE_OBSERVED_AREA or mapped
    needs_view = mode == MODE_SPECULAR or mode == MODE_COMBINED
    for k in prange(band_order.shape[0]):
        row0 = band_order[k] * band_rows
        row1 = min(height, row0 + band_rows)
        for y in range(row0, row1):
            for x in range(width):
                s = triangle_ids[y, x]
                if s < 0:
                    _store(image, accumulator, y, x, background[0], background[1], background[2])
                    continue
                # Screen barycentrics from the exact edge functions at the pixel centre, then
                # perspective-correct weights: attr = sum(l·attr/w) / sum(l/w).
                px = np.int64(x) * SUBPIXEL_ONE + SUBPIXEL_HALF
                py = np.int64(y) * SUBPIXEL_ONE + SUBPIXEL_HALF
                inv_area = 1.0 / areas[s]
                q0 = (edges[s, 0, 0] * px + edges[s, 0, 1] * py + edges[s, 0, 2]) * inv_area * zw[s, 1, 0]
                q1 = (edges[s, 1, 0] * px + edges[s, 1, 1] * py + edges[s, 1, 2]) * inv_area * zw[s, 1, 1]
                q2 = (edges[s, 2, 0] * px + edges[s, 2, 1] * py + edges[s, 2, 2]) * inv_area * zw[s, 1, 2]
                inv_sum = 1.0 / (q0 + q1 + q2)
                m0, m1, m2 = q0 * inv_sum, q1 * inv_sum, q2 * inv_sum
                row = info[s, 1]
                if row >= 0:  # a clipped triangle: its corners are blends of the mesh triangle's
                    w0 = m0 * weights[row, 0, 0] + m1 * weights[row, 1, 0] + m2 * weights[row, 2, 0]
                    w1 = m0 * weights[row, 0, 1] + m1 * weights[row, 1, 1] + m2 * weights[row, 2, 1]
                    w2 = m0 * weights[row, 0, 2] + m1 * weights[row, 1, 2] + m2 * weights[row, 2, 2]
                else:
                    w0, w1, w2 = m0, m1, m2
                f = info[s, 0]
                i0, i1, i2 = triangles[f, 0], triangles[f, 1], triangles[f, 2]

                nx = w0 * world_normals[i0, 0] + w1 * world_normals[i1, 0] + w2 * world_normals[i2, 0]
                ny = w0 * world_normals[i0, 1] + w1 * world_normals[i1, 1] + w2 * world_normals[i2, 1]
                nz = w0 * world_normals[i0, 2] + w1 * world_normals[i1, 2] + w2 * world_normals[i2, 2]
                nx, ny, nz, ok = _normalize(nx, ny, nz)
                if not ok:  # a zero-length normal falls back to the face normal
                    ex, ey, ez = (world[i1, 0] - world[i0, 0], world[i1, 1] - world[i0, 1],
                                  world[i1, 2] - world[i0, 2])
                    fx, fy, fz = (world[i2, 0] - world[i0, 0], world[i2, 1] - world[i0, 1],
                                  world[i2, 2] - world[i0, 2])
                    nx, ny, nz, ok = _normalize(ey * fz - ez * fy, ez * fx - ex * fz,
                                                ex * fy - ey * fx)

                u = v = 0.0
                if needs_uv:
                    # a0 + w1(a1 - a0) + w2(a2 - a0): a uv the same at all three corners stays
                    # exactly that (weights summing to 1 - 2^-53 would turn u = 1 into 0.999…).
                    u0, v0 = np.float64(uvs[i0, 0]), np.float64(uvs[i0, 1])
                    u = u0 + w1 * (uvs[i1, 0] - u0) + w2 * (uvs[i2, 0] - u0)
                    v = v0 + w1 * (uvs[i1, 1] - v0) + w2 * (uvs[i2, 1] - v0)
                if mapped:
                    tx = w0 * world_tangents[i0, 0] + w1 * world_tangents[i1, 0] + w2 * world_tangents[i2, 0]
                    ty = w0 * world_tangents[i0, 1] + w1 * world_tangents[i1, 1] + w2 * world_tangents[i2, 1]
                    tz = w0 * world_tangents[i0, 2] + w1 * world_tangents[i1, 2] + w2 * world_tangents[i2, 2]
                    tx, ty, tz, ok = _normalize(tx, ty, tz)
                    if not ok:
                        tx, ty, tz = _perpendicular(nx, ny, nz)
                    h = w0 * handedness[i0] + w1 * handedness[i1] + w2 * handedness[i2]
                    sign = -1.0 if h < 0.0 else 1.0
                    bx = sign * (ny * tz - nz * ty)
                    by = sign * (nz * tx - nx * tz)
                    bz = sign * (nx * ty - ny * tx)
                    sr, sg, sb = _texel(normal_map, u, v, bilinear)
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
                    dr, dg, db = _texel(diffuse_map, u, v, bilinear)
                    r += intensity * dr / math.pi * observed_area
                    g += intensity * dg / math.pi * observed_area
                    b += intensity * db / math.pi * observed_area
                if needs_view:
                    # v = normalize(pixel_world - camera); reflect(L, n) = L - 2(n·L)n.
                    vx = w0 * world[i0, 0] + w1 * world[i1, 0] + w2 * world[i2, 0] - params[P_CAMERA]
                    vy = w0 * world[i0, 1] + w1 * world[i1, 1] + w2 * world[i2, 1] - params[P_CAMERA + 1]
                    vz = w0 * world[i0, 2] + w1 * world[i1, 2] + w2 * world[i2, 2] - params[P_CAMERA + 2]
                    vx, vy, vz, ok = _normalize(vx, vy, vz)
                    n_dot_l = nx * lx + ny * ly + nz * lz
                    rx = lx - 2.0 * n_dot_l * nx
                    ry = ly - 2.0 * n_dot_l * ny
                    rz = lz - 2.0 * n_dot_l * nz
                    cosine = max(0.0, -(rx * vx + ry * vy + rz * vz))
                    gloss, _, _ = _texel(gloss_map, u, v, bilinear)
                    exponent = gloss * shininess
                    # pow only where it matters: 0^e = 0 for e > 0, and 0^0 = 1.
                    if cosine > 0.0:
                        phong = cosine ** exponent
                    else:
                        phong = 1.0 if exponent == 0.0 else 0.0
                    kr, kg, kb = _texel(specular_map, u, v, bilinear)
                    r += kr * phong * observed_area
                    g += kg * phong * observed_area
                    b += kb * phong * observed_area
                if mode == MODE_COMBINED:
                    r += params[P_AMBIENT]
                    g += params[P_AMBIENT + 1]
                    b += params[P_AMBIENT + 2]
                # MaxToOne: if the largest channel exceeds 1, divide all three by it.
                top = max(r, max(g, b))
                if top > 1.0:
                    r, g, b = r / top, g / top, b / top
                _store(image, accumulator, y, x, r, g, b)


@njit(parallel=True, cache=True, nogil=True)
def shade_depth(band_order, band_rows, triangle_ids, depth, z_min, z_max, background, image):
    """Depth mode at one sample: covered pixels gray by (z - z_min)/(z_max - z_min), near dark.
    (Supersampled depth goes through accumulate_depth and resolve_depth.)"""
    height, width = triangle_ids.shape
    span = z_max - z_min
    inv_span = 1.0 / span if span > 0.0 else 0.0
    for k in prange(band_order.shape[0]):
        row0 = band_order[k] * band_rows
        row1 = min(height, row0 + band_rows)
        for y in range(row0, row1):
            for x in range(width):
                if triangle_ids[y, x] < 0:
                    for c in range(3):
                        image[y, x, c] = _to_byte(background[c])
                else:
                    gray = _to_byte((depth[y, x] - z_min) * inv_span)
                    for c in range(3):
                        image[y, x, c] = gray


@njit(parallel=True, cache=True, nogil=True)
def resolve(accumulator, samples, image):
    """Box filter: the mean of the accumulated samples, rounded to 8 bits."""
    height, width = image.shape[:2]
    inv = 1.0 / samples
    for y in prange(height):
        for x in range(width):
            for c in range(3):
                image[y, x, c] = _to_byte(accumulator[y, x, c] * inv)


@njit(parallel=True, cache=True, nogil=True)
def accumulate_depth(band_order, band_rows, triangle_ids, depth, accumulator):
    """Depth mode, one supersampling pass: add each covered sample's z/w to accumulator[..., 0]
    and count it in accumulator[..., 1] (H, W, 3) float64. The gray of a sample is affine in z,
    so resolve_depth can map the sums with the frame's one z range once every pass is in."""
    height, width = triangle_ids.shape
    for k in prange(band_order.shape[0]):
        row0 = band_order[k] * band_rows
        row1 = min(height, row0 + band_rows)
        for y in range(row0, row1):
            for x in range(width):
                if triangle_ids[y, x] >= 0:
                    accumulator[y, x, 0] += depth[y, x]
                    accumulator[y, x, 1] += 1.0


@njit(parallel=True, cache=True, nogil=True)
def resolve_depth(accumulator, samples, z_min, z_max, background, image):
    """Depth mode after every pass: the mean of the samples' grays (z - z_min)/(z_max - z_min),
    over the frame's one range, and the background for the samples no triangle covered."""
    height, width = image.shape[:2]
    span = z_max - z_min
    inv_span = 1.0 / span if span > 0.0 else 0.0
    inv = 1.0 / samples
    for y in prange(height):
        for x in range(width):
            covered = accumulator[y, x, 1]
            gray_sum = (accumulator[y, x, 0] - covered * z_min) * inv_span
            for c in range(3):
                image[y, x, c] = _to_byte((gray_sum + (samples - covered) * background[c]) * inv)
