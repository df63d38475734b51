"""`render.compat = "course"`: the course framework's documented differences from the render
spec (docs/render-spec.md, "The course framework's differences"), so that a render made the
handout's way can be matched exactly. Each is applied to arrays around the kernels, which stay
as the spec has them: the mesh and tangents before the vertex stage, the triangle list before
setup, and the float colour where it becomes 8 bits.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from rastercli.kernels import NEAR
from rastercli.mesh import Mesh

TRUNCATE = "truncate"  # 8 bits: floor(clamp(c, 0, 1)·255), not round
BINORMAL = "binormal"  # the binormal is n × tangent, without the handedness
FACE_TANGENTS = "face-tangents"  # each triangle's own tangent, not the sum at its vertices
NEAR_CULL = "near-cull"  # a triangle reaching past the near plane is dropped, not clipped
# What each render.compat value changes.
DIFFERENCES = {"none": frozenset(),
               "course": frozenset({TRUNCATE, BINORMAL, FACE_TANGENTS, NEAR_CULL})}


def unwelded(mesh: Mesh) -> Mesh:
    """The mesh with three vertices of its own per triangle (positions, uvs and normals copied
    from the corners it had): the tangents computed on it are each triangle's own. Triangle
    order, and so every triangle id, stays; the positions are the same numbers, so coverage and
    depth are the same too. A model file's own tangents are dropped (the course computed every
    tangent per face), its vertex colours copied like the rest."""
    corners = mesh.triangles.reshape(-1)
    triangles = np.arange(corners.size, dtype=np.int32).reshape(-1, 3)
    colors = None if mesh.colors is None else np.ascontiguousarray(mesh.colors[corners])
    return dataclasses.replace(mesh, positions=np.ascontiguousarray(mesh.positions[corners]),
                               uvs=np.ascontiguousarray(mesh.uvs[corners]),
                               normals=np.ascontiguousarray(mesh.normals[corners]),
                               triangles=triangles, tangents=None, colors=colors)


def without_handedness(handedness: np.ndarray) -> np.ndarray:
    """Handedness (N,) float32 of +1 everywhere: the binormal h·(n × tangent) is n × tangent."""
    return np.ones_like(handedness)


def culled_at_near_plane(triangles: np.ndarray, outcodes: np.ndarray) -> np.ndarray:
    """triangles (M, 3) int32 with every triangle that has a corner nearer than the near plane
    (outcodes (N,) int32, the vertex stage's) made a point at that corner: beyond the near
    plane whole, setup rejects it, and the others keep their index."""
    near = (outcodes[triangles] & NEAR) != 0
    culled = near.any(axis=1)
    corner = triangles[np.arange(len(triangles)), near.argmax(axis=1)]
    return np.where(culled[:, None], corner[:, None], triangles).astype(np.int32)


def truncated(color: np.ndarray) -> np.ndarray:
    """8-bit colour channels (H, W, 3) uint8 from the float colour (H, W, 3) in [0, 1] the
    course's way, floor(c·255), so that only 1.0 gives 255."""
    return np.floor(np.clip(color, 0.0, 1.0) * 255.0).astype(np.uint8)
