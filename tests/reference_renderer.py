"""Independent reference renderer for the render spec: a test oracle, pure numpy float64.

Written from the render spec (docs/render-spec.md, the authority) and the course handout only,
without looking at rastercli's kernels or pipeline, so that the two can disagree. Speed is
secondary: triangles are looped over in Python and each triangle's pixel bounding box is evaluated
with numpy; shading is deferred (the depth pass stores, per sample, the winning primitive; each
primitive is then shaded once per pixel where it won a sample, which gives the same image as
shading every depth-test pass).

Public API
----------
- ``load_obj_reference(path) -> dict``: the mesh after reading, conversion, dedup, normals, tangents.
- ``render_reference(obj_path, **options) -> (H, W, 3) uint8``.
- ``render_reference_buffers(obj_path, **options, mesh=None) -> dict``: the same frame (``image``) plus
  float buffers (``color`` before MaxToOne and 8-bit, ``depth`` z/w with +inf outside, ``primitive`` id
  or -1, ``triangle`` source index or -1), for tests that need more than the bytes; ``mesh`` takes a
  ``load_obj_reference`` result to skip re-reading the OBJ.
- ``coverage_reference_screen(xs, ys, width, height)``: the fixed-point coverage of one screen-space
  triangle (floats in pixels, y down), no culling; for exact top-left-rule tests.
- ``phong_exponent(roughness)``: glTF's roughness as the Phong exponent.

Readings of the spec
--------------------
Where the render spec leaves a choice open, this module makes these (each is a place where rastercli
may legitimately differ; a disagreement there is a spec question, not necessarily a bug):

OBJ reading
 1. Statement keywords other than ``v``, ``vt``, ``vn``, ``f`` are skipped, whatever they are (the
    spec's list ``o g s mtllib usemtl`` is read as examples). Text after ``#`` is a comment.
 2. ``v`` takes 3 or more numbers and uses the first three (a 4th ``w`` or trailing vertex colours are
    ignored); ``vt`` takes 1 to 3 numbers, ``v`` defaulting to 0; ``vn`` takes exactly 3. A token that is
    not a finite float (including ``nan``/``inf``) is malformed.
 3. Face corners must be exactly ``p``, ``p/t``, ``p//n`` or ``p/t/n`` with integer indices; ``p/t/``,
    ``p/``, index 0 and fewer than 3 corners are malformed. Forms may mix within a face (each corner is
    read on its own). An index, positive or negative, must refer to an element already defined at that
    line; negative ``-k`` means the k-th most recent. Errors are ``ValueError("<file>:<line>: ...")``.
 4. Indices are resolved to absolute ones before dedup, so ``1`` and ``-3`` naming the same ``v`` are
    the same key. Deduplicated vertices are numbered in order of first appearance, reading face
    corners in file order as written (before the winding swap).
 5. Polygons: one without a reflex corner (turning against its Newell normal) is the fan
    ``(a0, ai, ai+1)`` for i = 1..k-1, in that order. Otherwise ear clipping in the plane of the
    Newell normal (projected along it; any basis of the plane keeps every in/out decision): the
    ear tried first is (a0, a1, a2); an ear (a strictly convex corner whose triangle holds no other
    remaining corner, on its edges included, unless it sits on one of its corners) is cut and the
    next one tried shares its first corner; else the next corner is tried; a full round without an
    ear gives the fan instead. Each triangle is then swapped to ``(c0, c2, c1)``. "Triangle index
    order" (for depth ties) is this order.
 6. A corner without ``vt`` gets uv ``(0, 0)`` after conversion (there is no ``v`` to flip; for nearest
    sampling ``v = 0`` and ``v = 1`` fetch the same row anyway).
 7. ``vn`` from the file are normalized when read (the tangent rejection assumes unit ``n``); a zero
    ``vn`` stays zero (and falls back to the face normal per pixel).
 8. Missing ``vn`` is decided per corner: a corner without ``vn`` gets the smooth normal of its position,
    which sums ``cross(p1 - p0, p2 - p0)`` (twice the area, so area-weighted) over every triangle that uses
    that position (with or without ``vn``), after conversion; normalized, zero if the sum is zero.
 9. Tangents are computed after conversion (z negated, winding swapped, v flipped), on the deduplicated
    vertices, with the vertex normal of item 7/8. "|det| ≈ 0" is ``|det| < 1e-12`` (absolute, in uv²).
    "≈ 0" for the rejected tangent is a length ``< 1e-12``; the fallback "any unit vector perpendicular
    to n" is: the world axis e_k with the smallest ``|n_k|`` (lowest k on ties), rejected against n and
    normalized; ``(1, 0, 0)`` when n is zero. The same fallback serves a zero interpolated tangent.
    Handedness uses the summed B of the contributing triangles; a vertex with none gets +1.

Transforms
 10. ``scale`` is one number (the spec's ``Scale(s)``), so the normal matrix is the World 3×3 itself
     (which normal matrix applies to tangents under non-uniform scale is therefore not decided here).
     Normals and tangents are normalized after the transform; a zero vector stays zero.
 11. The view matrix is the analytic inverse of the ONB (rotation transposed, ``-position`` rotated);
     ``p_clip = [p 1] · (World · View · Projection)`` with the product formed first. A forward that is
     parallel to the y axis (either sign), or ``target == position``, is a ``ValueError``.
     ``0 < near < far`` and ``0 < fov < 180`` are required.

Clipping, culling, coverage
 12. Near clipping keeps ``z_clip >= 0``; Sutherland–Hodgman on the triangle, the new vertex is
     ``inside + t·(outside - inside)`` over all attributes (clip position, world position, normal,
     tangent, uv, handedness), ``t = d_in / (d_in - d_out)``. The polygon is fanned from its first vertex.
 13. x/y: a guard band. Vertices with ``|x_clip| <= gx·w`` and ``|y_clip| <= gy·w``, where
     ``gx = 2**21 / width`` and ``gy = 2**21 / height``, are kept as they are (screen coordinates within
     about ±2**20 px of the centre); only a triangle with a vertex outside that band is also clipped,
     in homogeneous space, against those four planes. So screen coordinates are at most ~2**20 px, i.e.
     2**28 sub-pixel units, and every int64 edge product stays below 2**62. Triangles inside the band
     (all ordinary ones) are rasterized from their original snapped vertices.
 14. Snapping: ``X = rint(x · 256)`` (round half to even, what float→fixed conversion does on GPUs),
     same for y; the pixel (i, j) sample is ``(256 i + 128, 256 j + 128)``, exact.
 15. Culling and the zero-area test use the snapped integer area of each (sub-)triangle, with
     ``area = (X1-X0)(Y2-Y0) - (Y1-Y0)(X2-X0)``: > 0 is clockwise on screen (front), < 0 back, == 0 is
     dropped (covers nothing). With ``cull="none"`` (or ``"front"``) a back-facing triangle is
     rasterized with vertices 1 and 2 swapped so the fill rule is applied to a clockwise triangle.
 16. Top-left rule for clockwise triangles in y-down screen space: edge a→b is top if ``dy == 0`` and
     ``dx > 0``, left if ``dy < 0``. A sample with edge function exactly 0 is covered only on such edges.
 17. Screen barycentrics are the integer edge functions divided by the integer area (so computed from
     the snapped vertices); depth is ``Σ λ_k z_k/w_k`` with the unsnapped per-vertex ``z/w``. Pixels with
     ``z/w > 1`` are rejected; nothing else (``z/w >= 0`` holds after near clipping).

Attributes and shading
 18. All attributes (including world position, for the view vector, and handedness) are interpolated
     perspective-correctly: ``Σ(λ a/w) / Σ(λ/w)``.
 19. "Zero-length" normal means length ``<= 1e-12``; the face normal is the normalized
     ``cross(p1 - p0, p2 - p0)`` of the original triangle in world space (geometric outward normal, not
     flipped toward the viewer for back faces), shared by its clipped pieces. The interpolated tangent is
     normalized but not re-orthogonalized; binormal = ``sign(h) · cross(n, tangent)`` with n the
     re-normalized interpolated normal. If the normal-mapped normal is zero, the unmapped n is used.
 20. Normal mapping applies in every shading mode (the handout's F6 is independent of F7), depth excepted:
     observed area with the normal map on reads the normal map, and only it (spec, "PixelShading").
 21. A missing texture: diffuse → albedo (1, 1, 1); specular → ks (1, 1, 1); gloss → 1 (a 1×1 white
     map, in each case); normal → no normal mapping (as if ``normal_map=False``).
 22. ``v = normalize(pixel_world - camera_position)``; if that is zero, v = 0 (so the specular base is 0).
     ``L`` is the normalized ``light_direction``. Exponent is ``gloss_red · shininess``; ``0**0 = 1``.
 23. Depth mode: ``z`` is the stored depth ``z/w``; gray ``(z - zmin)/(zmax - zmin)`` over the covered
     pixels; when ``zmax == zmin`` every covered pixel is 0 (black).
 24. 8-bit: MaxToOne, then ``rint(clamp(c, 0, 1) · 255)`` (numpy rint: ties to even). The background
     gets only ``rint(clamp(bg, 0, 1) · 255)`` (it is not shaded, so no MaxToOne).
 25. ``mode`` accepts ``observed-area`` and the spec's ``observed_area``.

Quality settings
 26. Bilinear and trilinear filter texel values 0..255 in float64 and divide by 255 at the end; a missing
     map stays the constant of item 21. Each map has its own λ (its own W, H in ρ); ρ = 0 (a
     uv constant across the screen) gives λ = -inf, i.e. bilinear on level 0. Mipmap levels go down
     to 1×1; a non-square map keeps halving its longer side while the shorter stays 1.
 27. The uv derivatives for λ are those of the perspective-correct interpolation over the snapped
     triangle (the planes coverage and interpolation use): with N = Σ λ uv/w and D = Σ λ/w, both
     affine on screen, d(uv)/dx = (dN/dx - uv·dD/dx)/D, exact, at the shaded point.
 27a. Anisotropic: N trilinear lookups (item 26's levels) per map, N from that map's own ρx and ρy
     (x counts as the longer on a tie), spread along the longer axis's uv derivative and averaged
     as texel values before the /255; the normal map's average is then mapped and normalized.
 28. Multisampling: sample positions (``MSAA_OFFSETS``) are the standard Direct3D patterns unless
     given; coverage, the top-left rule and the depth test are evaluated at each sample exactly as
     at a pixel centre, each sample keeping its own depth. A primitive that wins any sample of a
     pixel is shaded once there, at the pixel centre (barycentrics extrapolated from its planes,
     so they may be negative); a sample's colour is that shade after MaxToOne, clamped to [0, 1]
     and not yet quantized (the background's for a sample no triangle covers); the pixel is the
     mean of its samples, then 8-bit. Depth mode ranges over the z/w of every shaded point.

glTF materials (render spec, "glTF 2.0, STL and PLY, as read")
 29. Every texture of a material is filtered on its own (nearest unless told), as stored; the
     factors multiply the filtered values, in float64 (no 8-bit baking of any product), and
     the roughness is filtered before it becomes an exponent.
 30. Emission is added in combined mode only, after ambient, before MaxToOne.
 31. The vertex colour is part of the base colour wherever that is used: in the albedo and in
     the specular colour of a metallic material, in every mode that has those terms.
 32. The normal scale multiplies s.x and s.y before the tangent-space transform; Toksvig's
     length (specular_aa) is that of the unscaled s, whose texels are unit.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from PIL import Image

SUBPIXEL_BITS = 8
SUBPIXEL = 1 << SUBPIXEL_BITS
HALF_SUBPIXEL = SUBPIXEL // 2
GUARD_BAND_PX = float(1 << 20)
UV_DET_EPS = 1e-12
LENGTH_EPS = 1e-12

# Layout of one row of the vertex table that clipping interpolates linearly.
CLIP = slice(0, 4)
WORLD = slice(4, 7)
NORMAL = slice(7, 10)
TANGENT = slice(10, 13)
UV = slice(13, 15)
HAND = 15
COLOR = slice(16, 19)  # the vertex colour (1 without)
ROW = 19

MODES = {"observed-area": "oa", "observed_area": "oa", "diffuse": "diffuse",
         "specular": "specular", "combined": "combined", "depth": "depth"}


# ---------------------------------------------------------------------------------------------
# OBJ


def _obj_error(path, line_no, message):
    return ValueError(f"{path}:{line_no}: {message}")


def _floats(tokens, path, line_no, what):
    values = []
    for token in tokens:
        try:
            value = float(token)
        except ValueError:
            raise _obj_error(path, line_no, f"{what}: {token!r} is not a number") from None
        if not math.isfinite(value):
            raise _obj_error(path, line_no, f"{what}: {token!r} is not finite")
        values.append(value)
    return values


def _resolve(token, count, path, line_no, what):
    try:
        index = int(token)
    except ValueError:
        raise _obj_error(path, line_no, f"face {what} index {token!r} is not an integer") from None
    if index == 0:
        raise _obj_error(path, line_no, f"face {what} index 0 (indices are 1-based)")
    resolved = index - 1 if index > 0 else count + index
    if not 0 <= resolved < count:
        raise _obj_error(path, line_no, f"face {what} index {index} out of range ({count} defined)")
    return resolved


def _parse_corner(token, counts, path, line_no):
    parts = token.split("/")
    if len(parts) == 1:
        p, t, n = parts[0], None, None
    elif len(parts) == 2:
        p, t, n = parts[0], parts[1], None
        if t == "":
            raise _obj_error(path, line_no, f"malformed face corner {token!r}")
    elif len(parts) == 3:
        p, t, n = parts
        if n == "":
            raise _obj_error(path, line_no, f"malformed face corner {token!r}")
        if t == "":
            t = None
    else:
        raise _obj_error(path, line_no, f"malformed face corner {token!r}")
    if p == "":
        raise _obj_error(path, line_no, f"malformed face corner {token!r}")
    vi = _resolve(p, counts[0], path, line_no, "position")
    ti = -1 if t is None else _resolve(t, counts[1], path, line_no, "uv")
    ni = -1 if n is None else _resolve(n, counts[2], path, line_no, "normal")
    return vi, ti, ni


def _polygon_triangles(points) -> list:
    """Corner triples of one polygon (spec rule 5 above), in its own winding."""
    k = len(points)
    fan = [(0, i, i + 1) for i in range(1, k - 1)]
    if k == 3:
        return fan
    p = np.asarray(points, dtype=np.float64)
    normal = np.zeros(3)
    for i in range(k):  # Newell's formula
        a, b = p[i], p[(i + 1) % k]
        normal += ((a[1] - b[1]) * (a[2] + b[2]), (a[2] - b[2]) * (a[0] + b[0]),
                   (a[0] - b[0]) * (a[1] + b[1]))
    length = float(np.linalg.norm(normal))
    reflex = False
    for i in range(k):
        incoming, outgoing = p[i] - p[i - 1], p[(i + 1) % k] - p[i]
        size = np.linalg.norm(incoming) * np.linalg.norm(outgoing) * length
        reflex |= float(np.dot(np.cross(incoming, outgoing), normal)) < -1e-12 * size
    if not reflex:
        return fan
    # The plane's basis from the longest edge out of corner 0, made perpendicular to the normal;
    # the polygon then runs counter-clockwise in (u, w) since u × w is the normal.
    n_hat = normal / length
    edges = p - p[0]
    edge = edges[int(np.argmax(np.linalg.norm(edges, axis=1)))]
    u = edge - np.dot(edge, n_hat) * n_hat
    u /= np.linalg.norm(u)
    w = np.cross(n_hat, u)
    flat = np.stack([edges @ u, edges @ w], axis=1)
    scale = float(np.abs(flat).max()) or 1.0

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    left = list(range(k))
    out = []
    at, misses = 1, 0
    while len(left) > 3:
        at %= len(left)
        i, j, m = left[at - 1], left[at], left[(at + 1) % len(left)]
        o, a, b = flat[i], flat[j], flat[m]
        ear = cross(o, a, b) > 1e-12 * scale * scale
        if ear:
            for q in left:
                if q in (i, j, m):
                    continue
                x = flat[q]
                if any((x == corner).all() for corner in (o, a, b)):
                    continue
                if cross(o, a, x) >= 0 and cross(a, b, x) >= 0 and cross(b, o, x) >= 0:
                    ear = False
                    break
        if ear:
            out.append((i, j, m))
            left.pop(at)
            misses = 0
        else:
            at += 1
            misses += 1
            if misses >= len(left):
                return fan
    out.append(tuple(left))
    return out


def _normalize_rows(a):
    length = np.linalg.norm(a, axis=-1, keepdims=True)
    safe = np.where(length > 0.0, length, 1.0)
    return np.where(length > 0.0, a / safe, 0.0)


def _any_perpendicular(n):
    """Unit vectors perpendicular to each row of n (N, 3): reject the least-aligned world axis."""
    n = np.asarray(n, dtype=np.float64).reshape(-1, 3)
    axis = np.argmin(np.abs(n), axis=1)  # argmin takes the lowest index on ties
    e = np.zeros_like(n)
    e[np.arange(len(n)), axis] = 1.0
    rejected = e - n * np.sum(n * e, axis=1, keepdims=True)
    out = _normalize_rows(rejected)
    zero = np.linalg.norm(out, axis=1) == 0.0
    out[zero] = (1.0, 0.0, 0.0)
    return out


def load_obj_reference(path) -> dict:
    """Read an OBJ per the render spec, "OBJ, as read".

    Returns a dict of float64 / int64 arrays, N deduplicated vertices, M triangles:
      positions (N,3), uvs (N,2), normals (N,3) unit (or zero), tangents (N,3) unit,
      handedness (N,) ±1, triangles (M,3) int64 after the winding swap,
      keys (N,3) int64 the 0-based (v, vt, vn) of each vertex, -1 where absent.
    """
    path = Path(path)
    raw_v, raw_vt, raw_vn = [], [], []
    key_to_vertex: dict = {}
    keys: list = []
    triangles: list = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line_no, line in enumerate(fh, start=1):
            line = line.split("#", 1)[0].strip()
            if not line:
                continue
            tokens = line.split()
            kw, args = tokens[0], tokens[1:]
            if kw == "v":
                if len(args) < 3:
                    raise _obj_error(path, line_no, "v needs at least 3 numbers")
                raw_v.append(_floats(args, path, line_no, "v")[:3])
            elif kw == "vt":
                if not 1 <= len(args) <= 3:
                    raise _obj_error(path, line_no, "vt needs 1 to 3 numbers")
                values = _floats(args, path, line_no, "vt")
                raw_vt.append((values + [0.0])[:2])
            elif kw == "vn":
                if len(args) != 3:
                    raise _obj_error(path, line_no, "vn needs 3 numbers")
                raw_vn.append(_floats(args, path, line_no, "vn"))
            elif kw == "f":
                if len(args) < 3:
                    raise _obj_error(path, line_no, "a face needs at least 3 corners")
                counts = (len(raw_v), len(raw_vt), len(raw_vn))
                corners = []
                for token in args:
                    key = _parse_corner(token, counts, path, line_no)
                    if key not in key_to_vertex:
                        key_to_vertex[key] = len(keys)
                        keys.append(key)
                    corners.append(key_to_vertex[key])
                points = [raw_v[key[0]] for key in (keys[c] for c in corners)]
                for a, b, c in _polygon_triangles(points):
                    triangles.append((corners[a], corners[c], corners[b]))  # then (0, 2, 1)

    keys_arr = np.array(keys, dtype=np.int64).reshape(-1, 3)
    tris = np.array(triangles, dtype=np.int64).reshape(-1, 3)
    vpos = np.array(raw_v, dtype=np.float64).reshape(-1, 3)
    vpos[:, 2] *= -1.0
    vuv = np.array(raw_vt, dtype=np.float64).reshape(-1, 2)
    vuv[:, 1] = 1.0 - vuv[:, 1]
    vnrm = np.array(raw_vn, dtype=np.float64).reshape(-1, 3)
    vnrm[:, 2] *= -1.0
    vnrm = _normalize_rows(vnrm)

    n_vert = len(keys_arr)
    positions = vpos[keys_arr[:, 0]] if n_vert else np.zeros((0, 3))
    uvs = np.zeros((n_vert, 2))
    has_uv = keys_arr[:, 1] >= 0
    uvs[has_uv] = vuv[keys_arr[has_uv, 1]]

    # Smooth area-weighted normals per position, for corners without vn.
    normals = np.zeros((n_vert, 3))
    has_n = keys_arr[:, 2] >= 0
    normals[has_n] = vnrm[keys_arr[has_n, 2]]
    if np.any(~has_n):
        pos_of = keys_arr[:, 0]
        p0, p1, p2 = (positions[tris[:, k]] for k in range(3))
        face = np.cross(p1 - p0, p2 - p0)
        smooth = np.zeros_like(vpos)
        for k in range(3):
            np.add.at(smooth, pos_of[tris[:, k]], face)
        smooth = _normalize_rows(smooth)
        normals[~has_n] = smooth[pos_of[~has_n]]

    # Tangents and handedness.
    t_sum = np.zeros((n_vert, 3))
    b_sum = np.zeros((n_vert, 3))
    if len(tris):
        p0, p1, p2 = (positions[tris[:, k]] for k in range(3))
        uv0, uv1, uv2 = (uvs[tris[:, k]] for k in range(3))
        e0, e1 = p1 - p0, p2 - p0
        dx = np.stack([uv1[:, 0] - uv0[:, 0], uv2[:, 0] - uv0[:, 0]], axis=1)
        dy = np.stack([uv1[:, 1] - uv0[:, 1], uv2[:, 1] - uv0[:, 1]], axis=1)
        det = dx[:, 0] * dy[:, 1] - dx[:, 1] * dy[:, 0]
        ok = np.abs(det) >= UV_DET_EPS
        safe_det = np.where(ok, det, 1.0)[:, None]
        tan = (e0 * dy[:, 1:2] - e1 * dy[:, 0:1]) / safe_det
        bit = (e1 * dx[:, 0:1] - e0 * dx[:, 1:2]) / safe_det
        tan[~ok] = 0.0
        bit[~ok] = 0.0
        for k in range(3):
            np.add.at(t_sum, tris[:, k], tan)
            np.add.at(b_sum, tris[:, k], bit)
    rejected = t_sum - normals * np.sum(normals * t_sum, axis=1, keepdims=True)
    length = np.linalg.norm(rejected, axis=1)
    small = length < LENGTH_EPS
    tangents = np.empty_like(rejected)
    tangents[~small] = rejected[~small] / length[~small, None]
    if np.any(small):
        tangents[small] = _any_perpendicular(normals[small])
    h_dot = np.sum(np.cross(normals, tangents) * b_sum, axis=1)
    handedness = np.where(h_dot < 0.0, -1.0, 1.0)

    return {"positions": positions, "uvs": uvs, "normals": normals, "tangents": tangents,
            "handedness": handedness, "triangles": tris, "keys": keys_arr}


# ---------------------------------------------------------------------------------------------
# Matrices (row vectors: p' = p · M)


def world_matrix(position, yaw, scale):
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, 0.0, -s, 0.0], [0.0, 1.0, 0.0, 0.0], [s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])
    sc = np.diag([scale, scale, scale, 1.0])
    tr = np.eye(4)
    tr[3, :3] = position
    return rot @ sc @ tr


def view_matrix(position, target):
    position = np.asarray(position, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - position
    if np.linalg.norm(forward) == 0.0:
        raise ValueError("camera target equals camera position")
    forward = forward / np.linalg.norm(forward)
    right = np.cross((0.0, 1.0, 0.0), forward)
    if np.linalg.norm(right) < 1e-12:
        raise ValueError("camera forward is parallel to the y axis")
    right = right / np.linalg.norm(right)
    up = np.cross(forward, right)
    rot = np.stack([right, up, forward])  # ONB rows
    view = np.eye(4)
    view[:3, :3] = rot.T
    view[3, :3] = -position @ rot.T
    return view


def projection_matrix(fov_deg, aspect, near, far):
    if not (0.0 < near < far):
        raise ValueError("need 0 < near < far")
    if not (0.0 < fov_deg < 180.0):
        raise ValueError("need 0 < fov < 180 degrees")
    t = math.tan(math.radians(fov_deg) / 2.0)
    a = far / (far - near)
    b = -far * near / (far - near)
    return np.array([[1.0 / (t * aspect), 0, 0, 0], [0, 1.0 / t, 0, 0], [0, 0, a, 1.0], [0, 0, b, 0]],
                    dtype=np.float64)


# ---------------------------------------------------------------------------------------------
# Clipping


def _clip_polygon(poly, dist):
    """Sutherland–Hodgman against one plane; poly is a list of ROW vectors, keeps dist(v) >= 0."""
    out = []
    count = len(poly)
    for k in range(count):
        a, b = poly[k], poly[(k + 1) % count]
        da, db = dist(a), dist(b)
        if da >= 0.0:
            out.append(a)
        if (da >= 0.0) != (db >= 0.0):
            inside, outside, d_in, d_out = (a, b, da, db) if da >= 0.0 else (b, a, db, da)
            t = d_in / (d_in - d_out)
            out.append(inside + t * (outside - inside))
    return out


def _clip_triangle(rows, gx, gy):
    poly = [rows[0], rows[1], rows[2]]
    planes = [lambda v: v[2],
              lambda v: gx * v[3] - v[0], lambda v: gx * v[3] + v[0],
              lambda v: gy * v[3] - v[1], lambda v: gy * v[3] + v[1]]
    for plane in planes:
        poly = _clip_polygon(poly, plane)
        if len(poly) < 3:
            return []
    return poly


# ---------------------------------------------------------------------------------------------
# Fixed-point coverage


def _snap(value):
    return np.rint(np.asarray(value, dtype=np.float64) * SUBPIXEL).astype(np.int64)


def _screen(clip, width, height):
    w = clip[..., 3]
    sx = (clip[..., 0] / w + 1.0) * 0.5 * width
    sy = (1.0 - clip[..., 1] / w) * 0.5 * height
    return sx, sy, clip[..., 2] / w


def _is_top_left(xa, ya, xb, yb):
    dy, dx = yb - ya, xb - xa
    return dy < 0 or (dy == 0 and dx > 0)


def _raster_box(X, Y, width, height, ox=0, oy=0):
    """Pixel index ranges whose sample (the centre moved by ox, oy sub-pixel units) can lie in the
    snapped triangle, clamped to the screen."""
    i0 = max(0, -((-(min(X) - HALF_SUBPIXEL - ox)) // SUBPIXEL))
    i1 = min(width - 1, (max(X) - HALF_SUBPIXEL - ox) // SUBPIXEL)
    j0 = max(0, -((-(min(Y) - HALF_SUBPIXEL - oy)) // SUBPIXEL))
    j1 = min(height - 1, (max(Y) - HALF_SUBPIXEL - oy) // SUBPIXEL)
    return i0, i1, j0, j1


def _edge_functions(X, Y, i0, i1, j0, j1, ox=0, oy=0):
    """Integer edge functions (E0 opposite v0, E1 opposite v1, E2 opposite v2) and the coverage mask
    with the top-left rule, over the box, at each pixel's sample moved by (ox, oy) sub-pixel units
    from its centre; X, Y are Python ints of a clockwise (area > 0) triangle."""
    px = (np.arange(i0, i1 + 1, dtype=np.int64) * SUBPIXEL + HALF_SUBPIXEL + ox)[None, :]
    py = (np.arange(j0, j1 + 1, dtype=np.int64) * SUBPIXEL + HALF_SUBPIXEL + oy)[:, None]
    edges = []
    inside = None
    for a, b in ((1, 2), (2, 0), (0, 1)):
        e = (X[b] - X[a]) * (py - Y[a]) - (Y[b] - Y[a]) * (px - X[a])
        bias = 0 if _is_top_left(X[a], Y[a], X[b], Y[b]) else 1
        covered = e >= bias
        inside = covered if inside is None else inside & covered
        edges.append(e)
    return edges, inside


def coverage_reference_screen(xs, ys, width, height):
    """(height, width) bool coverage of one triangle given in screen pixels (y down), no culling:
    snapped to 8 sub-pixel bits, top-left rule; a counter-clockwise triangle is reordered."""
    X = [int(v) for v in _snap(xs)]
    Y = [int(v) for v in _snap(ys)]
    mask = np.zeros((height, width), dtype=bool)
    area = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0])
    if area == 0:
        return mask
    if area < 0:
        X[1], X[2], Y[1], Y[2] = X[2], X[1], Y[2], Y[1]
    i0, i1, j0, j1 = _raster_box(X, Y, width, height)
    if i0 > i1 or j0 > j1:
        return mask
    _, inside = _edge_functions(X, Y, i0, i1, j0, j1)
    mask[j0:j1 + 1, i0:i1 + 1] = inside
    return mask


# ---------------------------------------------------------------------------------------------
# Textures


def _load_texels(path):
    """The image as (H, W, 3) float64 texel values 0..255, or None."""
    if path is None:
        return None
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64)


def _box_weights(size, new_size):
    """(new_size, size): the overlap of texel j with new texel i's footprint [i·r, (i+1)·r),
    r = size / new_size, divided by r (each row sums to 1)."""
    r = size / new_size
    lo = np.arange(new_size)[:, None] * r
    j = np.arange(size)[None, :]
    return np.clip(np.minimum(lo + r, j + 1) - np.maximum(lo, j), 0.0, None) / r


def mipmap_levels(texels):
    """Every level of a map's mipmap chain (render spec, "Mipmaps"), level 0 the map itself:
    (H, W, 3) float64 texel values, each level the overlap-weighted box average of the one
    before, sizes max(1, floor(size/2)), rounded to 8 bits (ties to even), down to 1×1."""
    levels = [np.asarray(texels, dtype=np.float64)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        h, w = levels[-1].shape[:2]
        nh, nw = max(1, h // 2), max(1, w // 2)
        rows, cols = _box_weights(h, nh), _box_weights(w, nw)
        down = np.tensordot(rows, levels[-1], axes=(1, 0))  # (nh, w, 3)
        levels.append(np.rint(np.tensordot(down, cols, axes=(1, 1)).transpose(0, 2, 1)))
    return levels


def _sample_nearest(tex, uv):
    h, w = tex.shape[:2]
    tx = np.mod(np.floor(uv[:, 0] * w).astype(np.int64), w)
    ty = np.mod(np.floor(uv[:, 1] * h).astype(np.int64), h)
    return tex[ty, tx]


def _sample_bilinear(tex, uv):
    """The four texels around (u·W - ½, v·H - ½), each wrapped, weighted by distance."""
    h, w = tex.shape[:2]
    x = uv[:, 0] * w - 0.5
    y = uv[:, 1] * h - 0.5
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    x0, y0 = x0.astype(np.int64), y0.astype(np.int64)
    xa, xb = np.mod(x0, w), np.mod(x0 + 1, w)
    ya, yb = np.mod(y0, h), np.mod(y0 + 1, h)
    return ((1 - fy) * ((1 - fx) * tex[ya, xa] + fx * tex[ya, xb])
            + fy * ((1 - fx) * tex[yb, xa] + fx * tex[yb, xb]))


def _level_of_detail(shape, duv):
    """λ = log2 ρ per point (render spec, "Mipmaps"), ρ the longer of the screen-x and screen-y
    footprints in level-0 texels; duv (P, 2, 2) is [[du/dx, du/dy], [dv/dx, dv/dy]]."""
    h, w = shape[:2]
    along_x = np.hypot(duv[:, 0, 0] * w, duv[:, 1, 0] * h)
    along_y = np.hypot(duv[:, 0, 1] * w, duv[:, 1, 1] * h)
    with np.errstate(divide="ignore"):
        return np.log2(np.maximum(along_x, along_y))


def _sample_trilinear(levels, uv, duv, lod_bias=0.0):
    return _sample_at_level(levels, uv, _level_of_detail(levels[0].shape, duv) + lod_bias)


def _sample_at_level(levels, uv, lod):
    """Trilinear lookups at uv (P, 2) at levels of detail lod (P,): bilinear on level 0 where
    lod <= 0 (or NaN), else levels floor(lod) and floor(lod) + 1 (clamped) blended."""
    out = _sample_bilinear(levels[0], uv)
    minified = lod > 0.0
    if not minified.any():
        return out
    last = len(levels) - 1
    base = np.floor(lod[minified]).astype(np.int64)
    blend = (lod[minified] - base)[:, None]
    near_level, far_level = np.minimum(base, last), np.minimum(base + 1, last)
    uv_m = uv[minified]
    colour = np.zeros((len(uv_m), 3))
    for level in np.unique(np.concatenate([near_level, far_level])):
        sampled = _sample_bilinear(levels[level], uv_m)
        colour += np.where((near_level == level)[:, None], (1 - blend) * sampled, 0.0)
        colour += np.where((far_level == level)[:, None], blend * sampled, 0.0)
    out[minified] = colour
    return out


def _sample_anisotropic(levels, uv, duv, max_anisotropy, lod_bias=0.0):
    """The mean of N trilinear lookups along the longer of the screen-x and screen-y
    footprints (render spec, "Anisotropic"): N = min(ceil(ρmax/ρmin), max_anisotropy), or
    max_anisotropy where ρmin is 0, at level log2(ρmax/N), at uv + d·(i/(N+1) - 1/2)."""
    h, w = levels[0].shape[:2]
    along_x = np.hypot(duv[:, 0, 0] * w, duv[:, 1, 0] * h)
    along_y = np.hypot(duv[:, 0, 1] * w, duv[:, 1, 1] * h)
    x_is_longer = along_x >= along_y
    longer = np.where(x_is_longer, along_x, along_y)
    shorter = np.where(x_is_longer, along_y, along_x)
    with np.errstate(divide="ignore", invalid="ignore"):
        probes = np.ceil(longer / shorter)
        probes = np.where((shorter > 0.0) & (probes < max_anisotropy), probes, max_anisotropy)
        footprint = np.isfinite(along_x) & np.isfinite(along_y)  # else trilinear's lookup
        probes = np.where(footprint, probes, 1)
        lod = np.where(footprint, np.log2(longer / probes),
                       _level_of_detail(levels[0].shape, duv)) + lod_bias
    d = np.where(x_is_longer[:, None], duv[:, :, 0], duv[:, :, 1])  # (P, 2): du, dv
    d[~footprint] = 0.0
    total = np.zeros((len(uv), 3))
    for i in range(1, max_anisotropy + 1):
        taken = probes >= i
        if not taken.any():
            break
        at = uv[taken] + d[taken] * (i / (probes[taken] + 1) - 0.5)[:, None]
        total[taken] += _sample_at_level(levels, at, lod[taken])
    return total / probes[:, None]


class _Map:
    """One texture as the shader reads it: sample(uv (P, 2), duv (P, 2, 2)) -> (P, 3) in [0, 1].
    A missing map is the constant `missing`; `path` may be a constant (r, g, b) itself."""

    def __init__(self, path, texture_filter, missing=None, max_anisotropy=16, lod_bias=0.0):
        if isinstance(path, tuple):
            path, missing = None, path
        texels = _load_texels(path)
        self.present = texels is not None
        self.filter = texture_filter
        self.missing = missing
        self.max_anisotropy = max_anisotropy
        self.lod_bias = lod_bias
        if texels is not None:
            self.levels = (mipmap_levels(texels) if texture_filter in ("trilinear", "anisotropic")
                           else [texels])

    def sample(self, uv, duv):
        if not self.present:
            return np.broadcast_to(np.asarray(self.missing, dtype=np.float64), (len(uv), 3))
        if self.filter == "nearest":
            texels = _sample_nearest(self.levels[0], uv)
        elif self.filter == "bilinear":
            texels = _sample_bilinear(self.levels[0], uv)
        elif self.filter == "trilinear":
            texels = _sample_trilinear(self.levels, uv, duv, self.lod_bias)
        else:
            texels = _sample_anisotropic(self.levels, uv, duv, self.max_anisotropy, self.lod_bias)
        return texels / 255.0


# ---------------------------------------------------------------------------------------------
# Render


def phong_exponent(roughness):
    """glTF's roughness as a Phong exponent (render spec, Materials): (2/α² - 2)/4 with
    α = max(roughness, 0.05)²."""
    alpha = np.maximum(np.asarray(roughness, dtype=np.float64), 0.05) ** 2
    return (2.0 / alpha ** 2 - 2.0) / 4.0


def _dot(a, b):
    return np.sum(a * b, axis=-1, keepdims=True)


def _to_bytes(color):
    return np.rint(np.clip(color, 0.0, 1.0) * 255.0).astype(np.uint8)


def render_reference_buffers(obj_path, *, width=640, height=480, t=0.0,
                             camera_position=(0, 0, 0), camera_target=None,
                             fov_deg=45.0, near=0.1, far=100.0,
                             vehicle_position=(0, 0, 50), yaw=0.0, scale=1.0, rotation_speed=1.0,
                             rotate=True,
                             light_direction=(0.577, -0.577, 0.577), light_intensity=7.0,
                             mode="combined", normal_map=True, shininess=25.0,
                             ambient=(0.025, 0.025, 0.025), background=(0.392, 0.392, 0.392),
                             cull="back", diffuse=None, normal=None, specular=None, gloss=None,
                             texture_filter="nearest", msaa=1, msaa_offsets=None,
                             centroid=False, mesh=None, max_anisotropy=16, specular_aa="none",
                             lod_bias=0.0, double_sided=None, alpha_test=None,
                             emissive=None, emissive_factor=(1.0, 1.0, 1.0),
                             emissive_strength=1.0, metallic_roughness=None,
                             metallic_factor=1.0, roughness_factor=1.0,
                             normal_scale=1.0, blend=()) -> dict:
    """Render one frame; return image (H,W,3) uint8, color (H,W,3) float64 (before MaxToOne/8-bit,
    background included; with msaa the mean of the samples'), depth (H,W) z/w (+inf where
    uncovered), primitive (H,W) int64 (-1 where uncovered; pieces of one clipped triangle have
    distinct ids), triangle (H,W) int64 source index — with msaa, those three of the first sample —
    and samples_covered (H,W) int64, how many of the pixel's samples a triangle covers.
    ``texture_filter``: "nearest", "bilinear", "trilinear" or "anisotropic" (with
    ``max_anisotropy`` probes at most; ``lod_bias`` added to their level of detail).
    ``specular_aa``: "none" or "toksvig". ``msaa``: 1, 2, 4
    or 8 samples, at ``msaa_offsets`` (pixels from the centre, y down; default
    MSAA_OFFSETS[msaa]). ``centroid``: a primitive is shaded in a pixel at the mean of the
    positions of the samples it covers there, not at the centre (opaque primitives only).
    ``mesh``: an already loaded ``load_obj_reference(obj_path)`` dict (then obj_path is unused),
    which may have ``colors`` (N, 3), vertex colours that multiply the diffuse albedo.
    ``double_sided``: (M,) bool per triangle, or None: those are never culled, and where their
    back is seen the shading normal (after the normal map) points the other way.
    ``alpha_test``: (mask (M,) bool, alpha (h, w) float64 in [0, 1] or a float, cutoff), or
    None: a sample of a masked triangle where the alpha (its nearest texel at the sample's
    perspective-correct uv) is below the cutoff is not covered.
    ``emissive``: a texture (path or constant (r, g, b), filtered like the others) or None;
    combined mode adds ``emissive_factor · emissive · emissive_strength`` (glTF's emissive)
    before MaxToOne.
    ``metallic_roughness``: glTF's metallicRoughnessTexture (path or constant) or None; given,
    the material is glTF's: ``diffuse`` is its base colour, metallic = ``metallic_factor`` · B
    and roughness = ``roughness_factor`` · G of it, albedo = (1 - metallic)·base, ks =
    mix(0.04, base, metallic) with base times the vertex colours, the Phong exponent
    (2/α² - 2)/4 with α = max(roughness, 0.05)²; specular, gloss and shininess are unused.
    ``normal_scale``: glTF's normal texture scale, on s.x and s.y of the normal map.

    ``blend``: (mask (M,) bool, alpha) pairs, alpha as for ``alpha_test``: those triangles are
    blended. Each of their fragments in front of the opaque depth of its sample is shaded (at the
    pixel centre, as any), and a sample's are laid over its opaque colour farthest first (equal
    depths: the lower triangle index first), c = α·c_t + (1 − α)·c, after MaxToOne."""
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}")
    if texture_filter not in ("nearest", "bilinear", "trilinear", "anisotropic"):
        raise ValueError(f"unknown texture filter {texture_filter!r}")
    offsets = _sample_offsets(msaa, msaa_offsets)
    shade_mode = MODES[mode]
    if cull not in ("back", "front", "none"):
        raise ValueError(f"unknown cull {cull!r}")
    if mesh is None:
        mesh = load_obj_reference(obj_path)
    camera_position = np.asarray(camera_position, dtype=np.float64)
    if camera_target is None:
        camera_target = camera_position + (0.0, 0.0, 1.0)

    yaw_now = yaw + rotation_speed * t if rotate else yaw
    world = world_matrix(np.asarray(vehicle_position, dtype=np.float64), yaw_now, float(scale))
    view = view_matrix(camera_position, camera_target)
    proj = projection_matrix(fov_deg, width / height, near, far)
    clip_from_object = world @ view @ proj
    m3 = world[:3, :3]

    # Vertex stage: one table row per vertex, the layout clipping interpolates.
    positions = mesh["positions"]
    n_vert = len(positions)
    homog = np.concatenate([positions, np.ones((n_vert, 1))], axis=1)
    table = np.zeros((n_vert, ROW))
    table[:, CLIP] = homog @ clip_from_object
    table[:, WORLD] = (homog @ world)[:, :3]
    table[:, NORMAL] = _normalize_rows(mesh["normals"] @ m3)
    table[:, TANGENT] = _normalize_rows(mesh["tangents"] @ m3)
    table[:, UV] = mesh["uvs"]
    table[:, HAND] = mesh["handedness"]
    table[:, COLOR] = mesh.get("colors", 1.0)

    tris = mesh["triangles"]
    pw = table[:, WORLD]
    face_normals = _normalize_rows(np.cross(pw[tris[:, 1]] - pw[tris[:, 0]],
                                            pw[tris[:, 2]] - pw[tris[:, 0]]))

    gx = 2.0 * GUARD_BAND_PX / width
    gy = 2.0 * GUARD_BAND_PX / height

    # Vectorized setup for triangles that need no clipping (inside near plane and guard band).
    cz = table[:, 2]
    cw = table[:, 3]
    vert_in = (cz >= 0.0) & (np.abs(table[:, 0]) <= gx * cw) & (np.abs(table[:, 1]) <= gy * cw)
    with np.errstate(divide="ignore", invalid="ignore"):
        sx, sy, zndc = _screen(table[:, CLIP], width, height)
        sx = np.where(vert_in, sx, 0.0)
        sy = np.where(vert_in, sy, 0.0)
    vx, vy = _snap(sx), _snap(sy)
    simple = np.all(vert_in[tris], axis=1)
    needs_clip = ~simple & np.any(cz[tris] >= 0.0, axis=1)
    TX, TY = vx[tris], vy[tris]
    area = (TX[:, 1] - TX[:, 0]) * (TY[:, 2] - TY[:, 0]) - (TY[:, 1] - TY[:, 0]) * (TX[:, 2] - TX[:, 0])
    keep = simple & (area != 0)
    two_sided = (np.zeros(len(tris), bool) if double_sided is None
                 else np.asarray(double_sided, bool))
    if cull == "back":
        keep &= (area > 0) | two_sided
    elif cull == "front":
        keep &= (area < 0) | two_sided
    # Drop triangles whose snapped box holds no sample on screen (the box widened by the farthest
    # sample offset, so that no sample of any pixel is missed).
    lo_x, hi_x = TX.min(axis=1), TX.max(axis=1)
    lo_y, hi_y = TY.min(axis=1), TY.max(axis=1)
    reach = max(max(abs(ox), abs(oy)) for ox, oy in offsets)
    i0 = np.maximum(0, -((-(lo_x - HALF_SUBPIXEL - reach)) // SUBPIXEL))
    i1 = np.minimum(width - 1, (hi_x - HALF_SUBPIXEL + reach) // SUBPIXEL)
    j0 = np.maximum(0, -((-(lo_y - HALF_SUBPIXEL - reach)) // SUBPIXEL))
    j1 = np.minimum(height - 1, (hi_y - HALF_SUBPIXEL + reach) // SUBPIXEL)
    keep &= (i0 <= i1) & (j0 <= j1)
    candidates = np.flatnonzero(keep | needs_clip)

    samples = len(offsets)
    depth = np.full((samples, height, width), np.inf)
    prim_img = np.full((samples, height, width), -1, dtype=np.int64)
    prim_rows: list = []  # (3,) row indices into the vertex table, per primitive
    prim_tri: list = []
    prim_geom: list = []  # (X0, X1, X2, Y0, Y1, Y2, area) snapped, clockwise, per primitive
    prim_z: list = []  # the three z/w
    prim_flip: list = []  # a double-sided triangle seen from the back
    blended_alpha = {}  # triangle index → the alpha of its blend pair
    for mask, alpha in blend:
        blended_alpha.update(dict.fromkeys(np.flatnonzero(mask).tolist(), alpha))
    fragments: list = []  # blended: (sample, row, column, z, primitive, triangle, alpha) arrays
    extra_rows: list = []  # table rows made by clipping

    def row_of(r):
        return table[r] if r < n_vert else extra_rows[r - n_vert]

    def raster(rows_idx, X, Y, Z, tri_index, tri_area):
        if tri_area == 0:
            return
        two_sided = double_sided is not None and bool(double_sided[tri_index])
        if not two_sided and ((cull == "back" and tri_area < 0)
                              or (cull == "front" and tri_area > 0)):
            return
        flip = two_sided and tri_area < 0
        if tri_area < 0:
            rows_idx = [rows_idx[0], rows_idx[2], rows_idx[1]]
            X, Y, Z = [X[0], X[2], X[1]], [Y[0], Y[2], Y[1]], [Z[0], Z[2], Z[1]]
            tri_area = -tri_area
        pid = len(prim_rows)
        inv_area = 1.0 / tri_area
        won = False
        for s_index, (ox, oy) in enumerate(offsets):
            bi0, bi1, bj0, bj1 = _raster_box(X, Y, width, height, ox, oy)
            if bi0 > bi1 or bj0 > bj1:
                continue
            edges, inside = _edge_functions(X, Y, bi0, bi1, bj0, bj1, ox, oy)
            if not inside.any():
                continue
            l0, l1, l2 = (e * inv_area for e in edges)
            if alpha_test is not None and alpha_test[0][tri_index]:
                inside = inside & (_alpha_at(alpha_test[1], [row_of(r) for r in rows_idx],
                                             (l0, l1, l2)) >= alpha_test[2])
                if not inside.any():
                    continue
            z = l0 * Z[0] + l1 * Z[1] + l2 * Z[2]
            box = (slice(bj0, bj1 + 1), slice(bi0, bi1 + 1))
            if tri_index in blended_alpha:  # every fragment kept, none writes depth
                keep = inside & (z <= 1.0)
                if keep.any():
                    rows_k, cols_k = np.nonzero(keep)
                    alpha = _alpha_at(blended_alpha[tri_index], [row_of(r) for r in rows_idx],
                                      (l0, l1, l2))
                    fragments.append((np.full(len(rows_k), s_index), rows_k + bj0, cols_k + bi0,
                                      z[keep], np.full(len(rows_k), pid),
                                      np.full(len(rows_k), tri_index), alpha[keep]))
                    won = True
                continue
            win = inside & (z <= 1.0) & (z < depth[s_index][box])
            if not win.any():
                continue
            depth[s_index][box][win] = z[win]
            prim_img[s_index][box][win] = pid
            won = True
        if won:
            prim_rows.append(rows_idx)
            prim_tri.append(tri_index)
            prim_geom.append((*X, *Y, tri_area))
            prim_z.append(Z)
            prim_flip.append(flip)

    for ti in candidates:
        tri = tris[ti]
        if simple[ti]:
            raster([int(tri[0]), int(tri[1]), int(tri[2])],
                   [int(v) for v in TX[ti]], [int(v) for v in TY[ti]],
                   [float(zndc[v]) for v in tri], int(ti), int(area[ti]))
            continue
        poly = _clip_triangle([table[v] for v in tri], gx, gy)
        if not poly:
            continue
        base = n_vert + len(extra_rows)
        extra_rows.extend(poly)
        pc = np.array(poly)[:, CLIP]
        psx, psy, pz = _screen(pc, width, height)
        PX, PY = [int(v) for v in _snap(psx)], [int(v) for v in _snap(psy)]
        for k in range(1, len(poly) - 1):
            ids = [0, k, k + 1]
            X = [PX[i] for i in ids]
            Y = [PY[i] for i in ids]
            a = (X[1] - X[0]) * (Y[2] - Y[0]) - (Y[1] - Y[0]) * (X[2] - X[0])
            raster([base + i for i in ids], X, Y, [float(pz[i]) for i in ids], int(ti), a)

    if extra_rows:
        table = np.concatenate([table, np.array(extra_rows)], axis=0)

    bg = np.asarray(background, dtype=np.float64)
    sample_color = np.broadcast_to(bg, (samples, height, width, 3)).copy()
    sample_final = np.broadcast_to(np.clip(bg, 0.0, 1.0), (samples, height, width, 3)).copy()
    covered = prim_img >= 0
    shading = dict(camera_position=camera_position, light_direction=light_direction,
                   light_intensity=light_intensity, normal_map=normal_map, shininess=shininess,
                   ambient=ambient, diffuse=diffuse, normal=normal, specular=specular,
                   gloss=gloss, texture_filter=texture_filter, max_anisotropy=max_anisotropy,
                   specular_aa=specular_aa, lod_bias=lod_bias, emissive=emissive,
                   emissive_factor=emissive_factor, emissive_strength=emissive_strength,
                   metallic_roughness=metallic_roughness, metallic_factor=metallic_factor,
                   roughness_factor=roughness_factor, normal_scale=normal_scale)
    if covered.any():
        # Each primitive is shaded once per pixel where it covers any sample (render spec,
        # "Multisampling"), at the pixel centre; with one sample that is every covered pixel.
        sample_index, rows_j, cols_i = np.nonzero(covered)
        n_prims = len(prim_rows)
        keys = (rows_j * width + cols_i) * n_prims + prim_img[covered]
        unique, inverse = np.unique(keys, return_inverse=True)
        pid = unique % n_prims
        pixel = unique // n_prims
        lam, grads = _centre_barycentrics(np.array(prim_geom, dtype=np.int64)[pid],
                                          pixel % width, pixel // width)
        if centroid:  # barycentrics are affine on the screen: step them to the samples' mean
            at = np.asarray(offsets, dtype=np.float64)[sample_index] / SUBPIXEL
            covers = np.bincount(inverse, minlength=len(unique))
            mean_x = np.bincount(inverse, weights=at[:, 0], minlength=len(unique)) / covers
            mean_y = np.bincount(inverse, weights=at[:, 1], minlength=len(unique)) / covers
            lam = lam + grads[:, :, 0] * mean_x[:, None] + grads[:, :, 1] * mean_y[:, None]
        z = np.einsum("pk,pk->p", lam, np.array(prim_z, dtype=np.float64)[pid])
        prim_tri_arr = np.array(prim_tri, dtype=np.int64)
        shaded = _shade(shade_mode, table, np.array(prim_rows, dtype=np.int64)[pid], lam, grads,
                        z, face_normals[prim_tri_arr[pid]],
                        flip=np.array(prim_flip, dtype=bool)[pid], **shading)
        peak = shaded.max(axis=1, keepdims=True)
        final = np.where(peak > 1.0, shaded / np.where(peak > 1.0, peak, 1.0), shaded)
        sample_color[covered] = shaded[inverse]
        sample_final[covered] = np.clip(final, 0.0, 1.0)[inverse]
    if fragments:
        _composite(sample_final, depth, [np.concatenate(f) for f in zip(*fragments)], table,
                   prim_rows, prim_geom, prim_z, prim_tri, prim_flip, face_normals, width,
                   shade_mode, shading)
    image = _to_bytes(sample_final.mean(axis=0))
    first = prim_img[0]
    tri_img = np.full((height, width), -1, dtype=np.int64)
    if prim_tri:
        tri_img[first >= 0] = np.array(prim_tri, dtype=np.int64)[first[first >= 0]]
    return {"image": image, "color": sample_color.mean(axis=0), "depth": depth[0],
            "primitive": first, "triangle": tri_img,
            "samples_covered": covered.sum(axis=0).astype(np.int64)}


def _composite(sample_final, depth, fragments, table, prim_rows, prim_geom, prim_z, prim_tri,
               prim_flip, face_normals, width, shade_mode, shading):
    """Lay the blended fragments over sample_final (samples, H, W, 3) in place: those in front of
    their sample's opaque depth, shaded at their pixel centre, farthest first per sample."""
    sample, row, col, z, pid, tri, alpha = fragments
    front = z < depth[sample, row, col]
    sample, row, col, z, pid, tri, alpha = (a[front] for a in (sample, row, col, z, pid, tri,
                                                              alpha))
    if not len(z):
        return
    n_prims = len(prim_rows)
    keys = (row * width + col) * n_prims + pid
    unique, inverse = np.unique(keys, return_inverse=True)
    upid = unique % n_prims
    pixel = unique // n_prims
    lam, grads = _centre_barycentrics(np.array(prim_geom, dtype=np.int64)[upid], pixel % width,
                                      pixel // width)
    zc = np.einsum("pk,pk->p", lam, np.array(prim_z, dtype=np.float64)[upid])
    prim_tri_arr = np.array(prim_tri, dtype=np.int64)
    shaded = _shade(shade_mode, table, np.array(prim_rows, dtype=np.int64)[upid], lam, grads, zc,
                    face_normals[prim_tri_arr[upid]], flip=np.array(prim_flip, dtype=bool)[upid],
                    **shading)
    peak = shaded.max(axis=1, keepdims=True)
    final = np.clip(np.where(peak > 1.0, shaded / np.where(peak > 1.0, peak, 1.0), shaded),
                    0.0, 1.0)[inverse]
    # Per sample, farthest first, equal depths in triangle order: sort, then lay them rank by rank.
    order = np.lexsort((tri, -z, col, row, sample))
    sample, row, col, alpha, final = sample[order], row[order], col[order], alpha[order], final[order]
    place = (sample * depth.shape[1] + row) * depth.shape[2] + col
    start = np.r_[True, place[1:] != place[:-1]]
    group = np.cumsum(start) - 1
    rank = np.arange(len(place)) - np.flatnonzero(start)[group]
    for r in range(rank.max() + 1):
        at = rank == r
        s, y, x, a = sample[at], row[at], col[at], alpha[at][:, None]
        sample_final[s, y, x] = a * final[at] + (1.0 - a) * sample_final[s, y, x]


# Multisample positions in 1/16 pixel from the pixel centre, y down: the standard patterns of
# Direct3D 10.1+ (which GL implementations, llvmpipe among them, use too). The spec leaves them to
# the implementation; these are one fixed, documented choice per count, spread in both x and y.
MSAA_PATTERNS_16THS = {
    1: [(0, 0)],
    2: [(4, 4), (-4, -4)],
    4: [(-2, -6), (6, -2), (-6, 2), (2, 6)],
    8: [(1, -3), (-1, 3), (5, 1), (-3, -5), (-5, 5), (-7, -1), (3, 7), (7, -7)],
}
MSAA_OFFSETS = {k: [(x / 16, y / 16) for x, y in v] for k, v in MSAA_PATTERNS_16THS.items()}


def _sample_offsets(msaa, msaa_offsets):
    """Sample offsets in sub-pixel units (ints): the given ones in pixels, or the standard ones."""
    if msaa not in MSAA_OFFSETS:
        raise ValueError(f"msaa must be 1, 2, 4 or 8, got {msaa!r}")
    chosen = MSAA_OFFSETS[msaa] if msaa_offsets is None else list(msaa_offsets)
    if len(chosen) != msaa:
        raise ValueError(f"{msaa} samples need {msaa} offsets, got {len(chosen)}")
    snapped = [(float(x) * SUBPIXEL, float(y) * SUBPIXEL) for x, y in chosen]
    if any(x != round(x) or y != round(y) for x, y in snapped):
        raise ValueError("sample offsets must lie on the 1/256-pixel grid")
    return [(int(x), int(y)) for x, y in snapped]


def _alpha_at(alpha, rows, lam):
    """The alpha at the points of screen barycentrics lam (3 arrays) of a triangle with vertex
    table rows `rows`: the nearest texel of `alpha` (or the constant) at the perspective-correct
    uv."""
    if not isinstance(alpha, np.ndarray):
        return np.full(lam[0].shape, float(alpha))
    weights = [lam[k] / rows[k][3] for k in range(3)]  # λ_k / w_k
    total = weights[0] + weights[1] + weights[2]
    u = sum(weights[k] * rows[k][UV][0] for k in range(3)) / total
    v = sum(weights[k] * rows[k][UV][1] for k in range(3)) / total
    h, w = alpha.shape
    return alpha[np.mod(np.floor(v * h), h).astype(np.int64), np.mod(np.floor(u * w), w).astype(np.int64)]


def _centre_barycentrics(geom, cols, rows):
    """Screen barycentrics at the pixel centres (cols, rows) of clockwise snapped triangles, which
    may lie outside them (extrapolated from the triangle's planes), and their screen derivatives.
    geom (P, 7) int64: X0 X1 X2 Y0 Y1 Y2 area. Returns lam (P, 3) and grads (P, 3, 2), the
    derivative of each barycentric along screen x and y, per pixel."""
    X, Y, area = geom[:, 0:3], geom[:, 3:6], geom[:, 6]
    px = cols.astype(np.int64) * SUBPIXEL + HALF_SUBPIXEL
    py = rows.astype(np.int64) * SUBPIXEL + HALF_SUBPIXEL
    lam = np.empty((len(geom), 3))
    grads = np.empty((len(geom), 3, 2))
    inv_area = 1.0 / area
    for k, (a, b) in enumerate(((1, 2), (2, 0), (0, 1))):
        dx, dy = X[:, b] - X[:, a], Y[:, b] - Y[:, a]
        e = dx * (py - Y[:, a]) - dy * (px - X[:, a])
        lam[:, k] = e * inv_area
        grads[:, k, 0] = -dy * SUBPIXEL * inv_area
        grads[:, k, 1] = dx * SUBPIXEL * inv_area
    return lam, grads


def _shade(shade_mode, table, rows, lam, grads, z, face_n, *, camera_position, light_direction,
           light_intensity, normal_map, shininess, ambient, diffuse, normal, specular, gloss,
           texture_filter, max_anisotropy, specular_aa, lod_bias, flip=None, emissive=None,
           emissive_factor=(1.0, 1.0, 1.0), emissive_strength=1.0, metallic_roughness=None,
           metallic_factor=1.0, roughness_factor=1.0, normal_scale=1.0):
    """Shade P points: rows (P,3) vertex-table rows, lam (P,3) screen barycentrics, grads
    (P,3,2) their screen derivatives (for the mipmap level), z (P,) z/w; flip (P,) bool, or
    None: the points whose shading normal turns round (the back of a double-sided triangle)."""
    if shade_mode == "depth":
        zmin, zmax = z.min(), z.max()
        g = (z - zmin) / (zmax - zmin) if zmax > zmin else np.zeros_like(z)
        return np.repeat(g[:, None], 3, axis=1)

    verts = table[rows]  # (P, 3, ROW)
    inv_w = 1.0 / verts[:, :, 3]
    raw = lam * inv_w  # λ / w
    denominator = raw.sum(axis=1, keepdims=True)
    weight = raw / denominator

    def interp(cols):
        return np.einsum("pk,pkc->pc", weight, verts[:, :, cols])

    n = interp(NORMAL)
    n_len = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(n_len > LENGTH_EPS, n / np.where(n_len > LENGTH_EPS, n_len, 1.0), face_n)

    def texture(path, missing=None):
        return _Map(path, texture_filter, missing=missing, max_anisotropy=max_anisotropy,
                    lod_bias=lod_bias)

    normal_tex = texture(normal if normal_map else None)
    need_uv = normal_tex.present or shade_mode != "oa"
    uv = interp(UV) if need_uv else None
    duv = None
    if need_uv and texture_filter in ("trilinear", "anisotropic"):
        # d(N/D) = (dN - (N/D) dD) / D, with N = Σ λ uv/w and D = Σ λ/w (both affine on screen).
        d_den = np.einsum("pk,pkx->px", inv_w, grads)  # (P, 2)
        d_num = np.einsum("pk,pkx,pkc->pcx", inv_w, grads, verts[:, :, UV])  # (P, 2 uv, 2 xy)
        duv = (d_num - uv[:, :, None] * d_den[:, None, :]) / denominator[:, :, None]
    if normal_tex.present:
        tan = interp(TANGENT)
        t_len = np.linalg.norm(tan, axis=1, keepdims=True)
        fallback = _any_perpendicular(n)
        tan = np.where(t_len > LENGTH_EPS, tan / np.where(t_len > LENGTH_EPS, t_len, 1.0), fallback)
        hand = np.where(np.einsum("pk,pk->p", weight, verts[:, :, HAND]) < 0.0, -1.0, 1.0)[:, None]
        binormal = hand * np.cross(n, tan)
        s = 2.0 * normal_tex.sample(uv, duv) - 1.0
        mean_length = np.linalg.norm(s, axis=1, keepdims=True)  # for specular_aa
        s[:, :2] *= normal_scale  # glTF's normal scale
        mapped = s[:, 0:1] * tan + s[:, 1:2] * binormal + s[:, 2:3] * n
        m_len = np.linalg.norm(mapped, axis=1, keepdims=True)
        n = np.where(m_len > 0.0, mapped / np.where(m_len > 0.0, m_len, 1.0), n)
        normal_length = np.where(m_len > 0.0, np.minimum(1.0, mean_length + math.sqrt(3) / 255),
                                 1.0)
    else:
        normal_length = np.ones((len(rows), 1))
    if flip is not None:
        n = np.where(flip[:, None], -n, n)

    light = np.asarray(light_direction, dtype=np.float64)
    light = light / np.linalg.norm(light)
    oa = np.maximum(0.0, _dot(n, -light))
    if shade_mode == "oa":
        return np.repeat(oa, 3, axis=1)

    colour = interp(COLOR)  # a mesh's vertex colours (1 without)
    if metallic_roughness is None:  # only the maps the mode reads
        if shade_mode in ("diffuse", "combined"):
            albedo = texture(diffuse, (1.0, 1.0, 1.0)).sample(uv, duv) * colour
        if shade_mode in ("specular", "combined"):
            ks = texture(specular, (1.0, 1.0, 1.0)).sample(uv, duv)
            exponent = texture(gloss, (1.0, 1.0, 1.0)).sample(uv, duv)[:, 0:1] * shininess
    else:  # glTF's metallic-roughness, `diffuse` its base colour (render spec, Materials)
        base_colour = texture(diffuse, (1.0, 1.0, 1.0)).sample(uv, duv) * colour
        stored = texture(metallic_roughness).sample(uv, duv)
        metal = metallic_factor * stored[:, 2:3]
        albedo = (1.0 - metal) * base_colour
        ks = 0.04 * (1.0 - metal) + metal * base_colour
        exponent = phong_exponent(roughness_factor * stored[:, 1:2])
    out = np.zeros((len(rows), 3))
    if shade_mode in ("diffuse", "combined"):
        out += light_intensity * albedo / math.pi * oa
    if shade_mode in ("specular", "combined"):
        pixel_world = interp(WORLD)
        v = _normalize_rows(pixel_world - camera_position)
        r = light - 2.0 * _dot(n, light) * n
        base = np.maximum(0.0, _dot(r, -v))
        energy = 1.0
        if specular_aa == "toksvig":
            # Toksvig's factor for the Blinn-Phong exponent 4e, back to Phong's e, and his
            # energy term (render spec, "Specular anti-aliasing").
            toksvig = normal_length / (normal_length + 4.0 * exponent * (1.0 - normal_length))
            energy = (1.0 + toksvig * exponent) / (1.0 + exponent)
            exponent = toksvig * exponent
        out += ks * np.power(base, exponent) * oa * energy
    if shade_mode == "combined":
        out += np.asarray(ambient, dtype=np.float64)
        if emissive is not None:  # glTF: emissiveFactor · emissiveTexture · emissiveStrength
            out += (np.asarray(emissive_factor, dtype=np.float64)
                    * texture(emissive).sample(uv, duv) * emissive_strength)
    return out


def render_reference(obj_path, *, width=640, height=480, t=0.0,
                     camera_position=(0, 0, 0), camera_target=None,
                     fov_deg=45.0, near=0.1, far=100.0,
                     vehicle_position=(0, 0, 50), yaw=0.0, scale=1.0, rotation_speed=1.0, rotate=True,
                     light_direction=(0.577, -0.577, 0.577), light_intensity=7.0,
                     mode="combined", normal_map=True, shininess=25.0, ambient=(0.025, 0.025, 0.025),
                     background=(0.392, 0.392, 0.392), cull="back",
                     diffuse=None, normal=None, specular=None, gloss=None,
                     texture_filter="nearest", msaa=1, msaa_offsets=None, centroid=False,
                     max_anisotropy=16, specular_aa="none", lod_bias=0.0) -> np.ndarray:
    """One frame as (height, width, 3) uint8, row 0 at the top. See the module docstring."""
    return render_reference_buffers(
        obj_path, width=width, height=height, t=t, camera_position=camera_position,
        camera_target=camera_target, fov_deg=fov_deg, near=near, far=far,
        vehicle_position=vehicle_position, yaw=yaw, scale=scale, rotation_speed=rotation_speed,
        rotate=rotate, light_direction=light_direction, light_intensity=light_intensity, mode=mode,
        normal_map=normal_map, shininess=shininess, ambient=ambient, background=background,
        cull=cull, diffuse=diffuse, normal=normal, specular=specular, gloss=gloss,
        texture_filter=texture_filter, msaa=msaa, msaa_offsets=msaa_offsets, centroid=centroid,
        max_anisotropy=max_anisotropy, specular_aa=specular_aa, lod_bias=lod_bias)["image"]
