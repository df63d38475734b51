"""Vertex stage: object space to clip and world space, with outcodes for clipping."""

import math

import numpy as np
from numba import njit

from rastercli.kernels import BOTTOM, FAR, LEFT, NEAR, RIGHT, TOP, UNPLACEABLE
from rastercli.kernels.setup import placeable


@njit(inline="always")
def _direction_to_world(x, y, z, r):
    """A direction through the 3x3 part of r (row vectors), normalized; zero stays zero."""
    x, y, z = np.float64(x), np.float64(y), np.float64(z)
    wx = x * r[0, 0] + y * r[1, 0] + z * r[2, 0]
    wy = x * r[0, 1] + y * r[1, 1] + z * r[2, 1]
    wz = x * r[0, 2] + y * r[1, 2] + z * r[2, 2]
    length = math.sqrt(wx * wx + wy * wy + wz * wz)
    inv = 1.0 / length if length > 1e-30 else 0.0
    return wx * inv, wy * inv, wz * inv


@njit(cache=True, nogil=True)
def transform_vertices(positions, normals, tangents, clip_from_object, world_from_object,
                       guard_x, guard_y, clip, world, world_normals, world_tangents, outcodes):
    """Transform every vertex (row vectors: p · M); a thread's share is a slice of each array.

    positions, normals (N, 3) float32; tangents (N, 3) float32 or (0, 3) when not needed;
    clip_from_object, world_from_object (4, 4) float64. Writes clip (N, 4), world (N, 3),
    world_normals (N, 3) and world_tangents (N or 0, 3) float64, the last two normalized (zero
    stays zero), and outcodes (N,) int32 (kernels.NEAR … UNPLACEABLE).
    """
    n = positions.shape[0]
    with_tangents = tangents.shape[0] == n
    m = clip_from_object
    r = world_from_object
    for i in range(n):
        x = np.float64(positions[i, 0])
        y = np.float64(positions[i, 1])
        z = np.float64(positions[i, 2])
        for c in range(4):
            clip[i, c] = x * m[0, c] + y * m[1, c] + z * m[2, c] + m[3, c]
        for c in range(3):
            world[i, c] = x * r[0, c] + y * r[1, c] + z * r[2, c] + r[3, c]
        # Normals and tangents by the 3x3 part (scale is uniform), then normalized.
        world_normals[i, 0], world_normals[i, 1], world_normals[i, 2] = _direction_to_world(
            normals[i, 0], normals[i, 1], normals[i, 2], r)
        if with_tangents:
            world_tangents[i, 0], world_tangents[i, 1], world_tangents[i, 2] = \
                _direction_to_world(tangents[i, 0], tangents[i, 1], tangents[i, 2], r)
        cx, cy, cz, cw = clip[i, 0], clip[i, 1], clip[i, 2], clip[i, 3]
        code = 0
        if cz < 0.0:
            code |= NEAR
        if cz > cw:
            code |= FAR
        if cx > guard_x * cw:
            code |= RIGHT
        if cx < -guard_x * cw:
            code |= LEFT
        if cy > guard_y * cw:
            code |= TOP
        if cy < -guard_y * cw:
            code |= BOTTOM
        if not placeable(cx, cy, cz, cw):
            code |= UNPLACEABLE
        outcodes[i] = code
