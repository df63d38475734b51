"""Independent reference renderer for docs/render-spec.md: a test oracle, pure numpy float64.

Written from the render spec (docs/render-spec.md, the authority) and the course handout only, without
looking at rastercli, so that the two can disagree. Speed is secondary: triangles are looped over in
Python and each triangle's pixel bounding box is evaluated with numpy; shading is deferred (the depth
pass stores, per pixel, the winning primitive and its screen barycentrics; the visible pixels are shaded
once at the end, which gives the same image as shading every depth-test pass).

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
 5. Fanning: polygon ``a0 a1 ... ak`` gives ``(a0, ai, ai+1)`` for i = 1..k-1, in that order; each is then
    swapped to ``(a0, ai+1, ai)``. "Triangle index order" (for depth ties) is this order.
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
 20. Normal mapping applies in every shading mode (the handout's F6 is independent of F7), depth excepted.
 21. A missing texture: diffuse → albedo (1, 1, 1); specular → ks (1, 1, 1); gloss → 1 (a 1×1 white
     map, in each case); normal → no normal mapping (as if ``normal_map=False``).
 22. ``v = normalize(pixel_world - camera_position)``; if that is zero, v = 0 (so the specular base is 0).
     ``L`` is the normalized ``light_direction``. Exponent is ``gloss_red · shininess``; ``0**0 = 1``.
 23. Depth mode: ``z`` is the stored depth ``z/w``; gray ``(z - zmin)/(zmax - zmin)`` over the covered
     pixels; when ``zmax == zmin`` every covered pixel is 0 (black).
 24. 8-bit: MaxToOne, then ``rint(clamp(c, 0, 1) · 255)`` (numpy rint: ties to even). The background
     gets only ``rint(clamp(bg, 0, 1) · 255)`` (it is not shaded, so no MaxToOne).
 25. ``mode`` accepts ``observed-area`` and the spec's ``observed_area``.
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
ROW = 16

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
    """Read an OBJ per the render spec, 'OBJ, as read'.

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
                for i in range(1, len(corners) - 1):
                    triangles.append((corners[0], corners[i + 1], corners[i]))  # fan, then (0,2,1)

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


def _raster_box(X, Y, width, height):
    """Pixel index ranges whose sample centres can lie in the snapped triangle, clamped to the screen."""
    i0 = max(0, -((-(min(X) - HALF_SUBPIXEL)) // SUBPIXEL))
    i1 = min(width - 1, (max(X) - HALF_SUBPIXEL) // SUBPIXEL)
    j0 = max(0, -((-(min(Y) - HALF_SUBPIXEL)) // SUBPIXEL))
    j1 = min(height - 1, (max(Y) - HALF_SUBPIXEL) // SUBPIXEL)
    return i0, i1, j0, j1


def _edge_functions(X, Y, i0, i1, j0, j1):
    """Integer edge functions (E0 opposite v0, E1 opposite v1, E2 opposite v2) and the coverage mask
    with the top-left rule, over the box; X, Y are Python ints of a clockwise (area > 0) triangle."""
    px = (np.arange(i0, i1 + 1, dtype=np.int64) * SUBPIXEL + HALF_SUBPIXEL)[None, :]
    py = (np.arange(j0, j1 + 1, dtype=np.int64) * SUBPIXEL + HALF_SUBPIXEL)[:, None]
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


def _load_texture(path):
    if path is None:
        return None
    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0


def _sample_nearest(tex, uv):
    h, w = tex.shape[:2]
    tx = np.mod(np.floor(uv[:, 0] * w).astype(np.int64), w)
    ty = np.mod(np.floor(uv[:, 1] * h).astype(np.int64), h)
    return tex[ty, tx]


# ---------------------------------------------------------------------------------------------
# Render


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
                             mesh=None) -> dict:
    """Render one frame; return image (H,W,3) uint8, color (H,W,3) float64 (before MaxToOne/8-bit,
    background included), depth (H,W) z/w (+inf where uncovered), primitive (H,W) int64 (-1 where
    uncovered; pieces of one clipped triangle have distinct ids), triangle (H,W) int64 source index.
    ``mesh``: an already loaded ``load_obj_reference(obj_path)`` dict (then obj_path is unused)."""
    if mode not in MODES:
        raise ValueError(f"unknown mode {mode!r}")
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
    if cull == "back":
        keep &= area > 0
    elif cull == "front":
        keep &= area < 0
    # Drop triangles whose snapped box holds no sample centre on screen.
    lo_x, hi_x = TX.min(axis=1), TX.max(axis=1)
    lo_y, hi_y = TY.min(axis=1), TY.max(axis=1)
    i0 = np.maximum(0, -((-(lo_x - HALF_SUBPIXEL)) // SUBPIXEL))
    i1 = np.minimum(width - 1, (hi_x - HALF_SUBPIXEL) // SUBPIXEL)
    j0 = np.maximum(0, -((-(lo_y - HALF_SUBPIXEL)) // SUBPIXEL))
    j1 = np.minimum(height - 1, (hi_y - HALF_SUBPIXEL) // SUBPIXEL)
    keep &= (i0 <= i1) & (j0 <= j1)
    candidates = np.flatnonzero(keep | needs_clip)

    depth = np.full((height, width), np.inf)
    prim_img = np.full((height, width), -1, dtype=np.int64)
    lam = np.zeros((height, width, 3))
    prim_rows: list = []  # (3,) row indices into the vertex table, per primitive
    prim_tri: list = []
    extra_rows: list = []  # table rows made by clipping

    def raster(rows_idx, X, Y, Z, tri_index, tri_area):
        if tri_area == 0:
            return
        if (cull == "back" and tri_area < 0) or (cull == "front" and tri_area > 0):
            return
        if tri_area < 0:
            rows_idx = [rows_idx[0], rows_idx[2], rows_idx[1]]
            X, Y, Z = [X[0], X[2], X[1]], [Y[0], Y[2], Y[1]], [Z[0], Z[2], Z[1]]
            tri_area = -tri_area
        bi0, bi1, bj0, bj1 = _raster_box(X, Y, width, height)
        if bi0 > bi1 or bj0 > bj1:
            return
        edges, inside = _edge_functions(X, Y, bi0, bi1, bj0, bj1)
        if not inside.any():
            return
        inv_area = 1.0 / tri_area
        l0, l1, l2 = (e * inv_area for e in edges)
        z = l0 * Z[0] + l1 * Z[1] + l2 * Z[2]
        box = (slice(bj0, bj1 + 1), slice(bi0, bi1 + 1))
        win = inside & (z <= 1.0) & (z < depth[box])
        if not win.any():
            return
        pid = len(prim_rows)
        prim_rows.append(rows_idx)
        prim_tri.append(tri_index)
        depth[box][win] = z[win]
        prim_img[box][win] = pid
        lam_box = lam[box]
        lam_box[..., 0][win] = l0[win]
        lam_box[..., 1][win] = l1[win]
        lam_box[..., 2][win] = l2[win]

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
    color = np.broadcast_to(bg, (height, width, 3)).copy()
    image = np.broadcast_to(_to_bytes(bg), (height, width, 3)).copy()
    tri_img = np.full((height, width), -1, dtype=np.int64)
    covered = prim_img >= 0
    if covered.any():
        pid = prim_img[covered]
        prim_tri_arr = np.array(prim_tri, dtype=np.int64)
        tri_img[covered] = prim_tri_arr[pid]
        shaded = _shade(shade_mode, table, np.array(prim_rows, dtype=np.int64)[pid], lam[covered],
                        depth[covered], face_normals[prim_tri_arr[pid]],
                        camera_position=camera_position, light_direction=light_direction,
                        light_intensity=light_intensity, normal_map=normal_map,
                        shininess=shininess, ambient=ambient, diffuse=diffuse, normal=normal,
                        specular=specular, gloss=gloss)
        color[covered] = shaded
        peak = shaded.max(axis=1, keepdims=True)
        shaded = np.where(peak > 1.0, shaded / np.where(peak > 1.0, peak, 1.0), shaded)
        image[covered] = _to_bytes(shaded)
    return {"image": image, "color": color, "depth": depth, "primitive": prim_img,
            "triangle": tri_img}


def _shade(shade_mode, table, rows, lam, z, face_n, *, camera_position, light_direction,
           light_intensity, normal_map, shininess, ambient, diffuse, normal, specular, gloss):
    """Shade P covered pixels: rows (P,3) vertex-table rows, lam (P,3) screen barycentrics."""
    if shade_mode == "depth":
        zmin, zmax = z.min(), z.max()
        g = (z - zmin) / (zmax - zmin) if zmax > zmin else np.zeros_like(z)
        return np.repeat(g[:, None], 3, axis=1)

    verts = table[rows]  # (P, 3, ROW)
    weight = lam / verts[:, :, 3]  # λ / w
    weight = weight / weight.sum(axis=1, keepdims=True)

    def interp(cols):
        return np.einsum("pk,pkc->pc", weight, verts[:, :, cols])

    n = interp(NORMAL)
    n_len = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(n_len > LENGTH_EPS, n / np.where(n_len > LENGTH_EPS, n_len, 1.0), face_n)

    normal_tex = _load_texture(normal) if normal_map else None
    need_uv = normal_tex is not None or shade_mode != "oa"
    uv = interp(UV) if need_uv else None
    if normal_tex is not None:
        tan = interp(TANGENT)
        t_len = np.linalg.norm(tan, axis=1, keepdims=True)
        fallback = _any_perpendicular(n)
        tan = np.where(t_len > LENGTH_EPS, tan / np.where(t_len > LENGTH_EPS, t_len, 1.0), fallback)
        hand = np.where(np.einsum("pk,pk->p", weight, verts[:, :, HAND]) < 0.0, -1.0, 1.0)[:, None]
        binormal = hand * np.cross(n, tan)
        s = 2.0 * _sample_nearest(normal_tex, uv) - 1.0
        mapped = s[:, 0:1] * tan + s[:, 1:2] * binormal + s[:, 2:3] * n
        m_len = np.linalg.norm(mapped, axis=1, keepdims=True)
        n = np.where(m_len > 0.0, mapped / np.where(m_len > 0.0, m_len, 1.0), n)

    light = np.asarray(light_direction, dtype=np.float64)
    light = light / np.linalg.norm(light)
    oa = np.maximum(0.0, _dot(n, -light))
    if shade_mode == "oa":
        return np.repeat(oa, 3, axis=1)

    out = np.zeros((len(rows), 3))
    if shade_mode in ("diffuse", "combined"):
        tex = _load_texture(diffuse)
        albedo = np.ones((len(rows), 3)) if tex is None else _sample_nearest(tex, uv)
        out += light_intensity * albedo / math.pi * oa
    if shade_mode in ("specular", "combined"):
        ks_tex, gloss_tex = _load_texture(specular), _load_texture(gloss)
        ks = np.ones((len(rows), 3)) if ks_tex is None else _sample_nearest(ks_tex, uv)
        g = np.ones((len(rows), 1)) if gloss_tex is None else _sample_nearest(gloss_tex, uv)[:, 0:1]
        pixel_world = interp(WORLD)
        v = _normalize_rows(pixel_world - camera_position)
        r = light - 2.0 * _dot(n, light) * n
        base = np.maximum(0.0, _dot(r, -v))
        out += ks * np.power(base, g * shininess) * oa
    if shade_mode == "combined":
        out += np.asarray(ambient, dtype=np.float64)
    return out


def render_reference(obj_path, *, width=640, height=480, t=0.0,
                     camera_position=(0, 0, 0), camera_target=None,
                     fov_deg=45.0, near=0.1, far=100.0,
                     vehicle_position=(0, 0, 50), yaw=0.0, scale=1.0, rotation_speed=1.0, rotate=True,
                     light_direction=(0.577, -0.577, 0.577), light_intensity=7.0,
                     mode="combined", normal_map=True, shininess=25.0, ambient=(0.025, 0.025, 0.025),
                     background=(0.392, 0.392, 0.392), cull="back",
                     diffuse=None, normal=None, specular=None, gloss=None) -> np.ndarray:
    """One frame as (height, width, 3) uint8, row 0 at the top. See the module docstring."""
    return render_reference_buffers(
        obj_path, width=width, height=height, t=t, camera_position=camera_position,
        camera_target=camera_target, fov_deg=fov_deg, near=near, far=far,
        vehicle_position=vehicle_position, yaw=yaw, scale=scale, rotation_speed=rotation_speed,
        rotate=rotate, light_direction=light_direction, light_intensity=light_intensity, mode=mode,
        normal_map=normal_map, shininess=shininess, ambient=ambient, background=background,
        cull=cull, diffuse=diffuse, normal=normal, specular=specular, gloss=gloss)["image"]
