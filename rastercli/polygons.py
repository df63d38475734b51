"""Polygons to triangles (render spec, "OBJ, as read": ear clipping).

A polygon is cut by ear clipping in the plane of its Newell normal, starting at its first corner:
the first ear tried is (corner 0, 1, 2); after an ear is cut the next one tried shares its first
corner, after a corner that is no ear the next corner is tried. A polygon without a reflex corner
is the fan from its first corner, exactly what ear clipping gives it, without the search; so only
concave polygons take the per-polygon loop. A polygon with no ear (it crosses itself) is fanned.
"""

from __future__ import annotations

import numpy as np

from rastercli.notices import say_once

# Relative to the corner's two edges and the normal: below it a corner counts as straight.
_TURN_EPSILON = 1e-12


def _fan(starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """(sum(sizes - 2), 3) int64 corner indices of (0, i, i+1) per polygon."""
    fan_sizes = sizes - 2
    first = np.repeat(starts, fan_sizes)
    step = np.arange(int(fan_sizes.sum())) - np.repeat(np.cumsum(fan_sizes) - fan_sizes,
                                                       fan_sizes)
    return np.stack([first, first + step + 1, first + step + 2], axis=1)


def _plane_coordinates(points: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(n, 2) coordinates of (n, 3) points in a basis (a, b) of the plane with a × b along normal,
    so a polygon whose Newell normal is `normal` runs counter-clockwise in them."""
    axis = np.eye(3)[int(np.argmin(np.abs(normal)))]
    a = np.cross(normal, axis)
    a /= np.linalg.norm(a)
    b = np.cross(normal / np.linalg.norm(normal), a)
    relative = points - points[0]
    return np.stack([relative @ a, relative @ b], axis=1)


def _cross2(o: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    return (p[..., 0] - o[..., 0]) * (q[..., 1] - o[..., 1]) \
        - (p[..., 1] - o[..., 1]) * (q[..., 0] - o[..., 0])


def _clip_ears(points: np.ndarray) -> list[tuple[int, int, int]] | None:
    """Ear clipping of one counter-clockwise (n, 2) polygon; None when it runs out of ears."""
    remaining = list(range(len(points)))
    scale = float(np.abs(points).max()) or 1.0
    triangles = []
    position = 1  # the ear tried first is (0, 1, 2)
    failures = 0
    while len(remaining) > 3:
        count = len(remaining)
        position %= count
        previous, current, following = (remaining[(position + k) % count] for k in (-1, 0, 1))
        o, p, q = points[previous], points[current], points[following]
        is_ear = _cross2(o, p, q) > _TURN_EPSILON * scale * scale
        if is_ear:
            others = [i for i in remaining if i not in (previous, current, following)]
            candidates = points[others]
            # A corner on the ear's boundary blocks it too, unless it sits on one of its corners.
            inside = ((_cross2(o, p, candidates) >= 0) & (_cross2(p, q, candidates) >= 0)
                      & (_cross2(q, o, candidates) >= 0))
            at_corner = ((candidates == o) | (candidates == p) | (candidates == q)).all(axis=1)
            is_ear = not (inside & ~at_corner).any()
        if is_ear:
            triangles.append((previous, current, following))
            remaining.pop(position)
            failures = 0
        else:
            position += 1
            failures += 1
            if failures >= count:
                return None
    triangles.append(tuple(remaining))  # type: ignore[arg-type]
    return triangles


def triangulate(points: np.ndarray, sizes: np.ndarray) -> tuple[np.ndarray, int]:
    """Triangles of polygons given corner by corner.

    points (C, 3) float: each corner's position, polygon after polygon; sizes (F,) int64 ≥ 3:
    corners per polygon. Returns ((sum(sizes - 2), 3) int64 indices into the corners, in each
    polygon's own winding, polygon after polygon; the number of polygons that had no ear and
    were fanned).
    """
    sizes = np.asarray(sizes, dtype=np.int64)
    starts = np.concatenate(([0], np.cumsum(sizes)[:-1])).astype(np.int64)
    triangles = _fan(starts, sizes)
    if (sizes == 3).all():
        return triangles, 0
    points = np.asarray(points, dtype=np.float64)
    polygon = np.repeat(np.arange(len(sizes)), sizes)
    local = np.arange(len(points)) - np.repeat(starts, sizes)
    following = starts[polygon] + (local + 1) % sizes[polygon]
    preceding = starts[polygon] + (local - 1) % sizes[polygon]
    relative = points - points[np.repeat(starts, sizes)]
    newell = np.add.reduceat(np.cross(relative, relative[following]), starts, axis=0)
    incoming = points - points[preceding]
    outgoing = points[following] - points
    turn = np.einsum("ij,ij->i", np.cross(incoming, outgoing), newell[polygon])
    scale = (np.linalg.norm(incoming, axis=1) * np.linalg.norm(outgoing, axis=1)
             * np.linalg.norm(newell[polygon], axis=1))
    reflex = turn < -_TURN_EPSILON * scale
    concave = np.flatnonzero(np.bitwise_or.reduceat(reflex, starts) & (sizes > 3))
    fallbacks = 0
    first_triangle = np.concatenate(([0], np.cumsum(sizes - 2)[:-1]))
    for f in concave:
        start, size = int(starts[f]), int(sizes[f])
        flat = _plane_coordinates(points[start:start + size], newell[f])
        ears = _clip_ears(flat)
        if ears is None:
            fallbacks += 1
            continue
        row = int(first_triangle[f])
        triangles[row:row + size - 2] = np.asarray(ears, dtype=np.int64) + start
    return triangles, fallbacks


def triangulate_faces(points: np.ndarray, sizes: np.ndarray, shown: str) -> np.ndarray:
    """`triangulate`, saying once on stderr (naming the file `shown`) how many polygons had no
    ear and were fanned. Returns the triangles only."""
    triangles, fallbacks = triangulate(points, sizes)
    if fallbacks:
        say_once(f"{shown}: {fallbacks} self-intersecting polygon(s) without an ear, fanned "
                 f"from the first corner")
    return triangles
