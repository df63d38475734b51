"""The matrices of render spec "Spaces and matrices", as float64 numpy arrays.

Row vectors: a point transforms as `p_clip = [x y z 1] · world_from_object · view_from_world ·
clip_from_view`, so a product reads left to right in the order the transforms apply. Names say
`dest_from_source`.
"""

from __future__ import annotations

import math

import numpy as np

from rastercli.scene import Camera, Vehicle


def rotation_y(angle: float) -> np.ndarray:
    """RotationY(a): rows [cos a, 0, -sin a], [0, 1, 0], [sin a, 0, cos a]."""
    c, s = math.cos(angle), math.sin(angle)
    m = np.eye(4)
    m[0, 0], m[0, 2] = c, -s
    m[2, 0], m[2, 2] = s, c
    return m


def scaling(factor: float) -> np.ndarray:
    m = np.eye(4) * factor
    m[3, 3] = 1.0
    return m


def translation(offset) -> np.ndarray:
    m = np.eye(4)
    m[3, :3] = offset
    return m


def pivot_in_object(vehicle: Vehicle) -> np.ndarray:
    """The pivot in the renderer's object space (left-handed: the file's z negated).

    vehicle.pivot "center" is a placeholder that `rastercli.assets.resolve_scene` replaces by the
    point once the mesh is read; it cannot be turned into a matrix.
    """
    if vehicle.pivot == "origin":
        return np.zeros(3)
    if isinstance(vehicle.pivot, str):
        raise ValueError(f"vehicle.pivot = {vehicle.pivot!r} needs the mesh: resolve the scene "
                         f"first (rastercli.assets.resolve_scene)")
    return np.asarray(vehicle.pivot, dtype=np.float64) * (1.0, 1.0, -1.0)


def world_from_object(vehicle: Vehicle, t: float) -> np.ndarray:
    """World = Translation(-pivot) · RotationY(yaw(t)) · Scale(s) · Translation(position).

    The pivot term moves the point the vehicle turns about to the object origin first; with
    pivot "origin" it is left out, which is the render spec's matrix exactly.
    """
    world = rotation_y(vehicle.yaw_at(t)) @ scaling(vehicle.scale) @ translation(vehicle.position)
    if vehicle.pivot == "origin":
        return world
    return translation(-pivot_in_object(vehicle)) @ world


def world_from_view(camera: Camera) -> np.ndarray:
    """The camera's orthonormal basis: rows right, up, forward, position."""
    position = np.asarray(camera.position, dtype=np.float64)
    forward = np.asarray(camera.look_at, dtype=np.float64) - position
    forward /= np.linalg.norm(forward)
    right = np.cross((0.0, 1.0, 0.0), forward)
    right /= np.linalg.norm(right)
    up = np.cross(forward, right)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3], m[3, :3] = right, up, forward, position
    return m


def view_from_world(camera: Camera) -> np.ndarray:
    """Inverse of the camera basis: the rotation transposed, then the position undone."""
    basis = world_from_view(camera)
    rotation_t = basis[:3, :3].T
    m = np.eye(4)
    m[:3, :3] = rotation_t
    m[3, :3] = -basis[3, :3] @ rotation_t
    return m


def clip_from_view(camera: Camera, aspect: float) -> np.ndarray:
    """Direct3D PerspectiveFovLH: w = view z, and z/w runs 0 at near to 1 at far."""
    t = math.tan(math.radians(camera.fov) / 2.0)
    near, far = camera.near, camera.far
    a = far / (far - near)
    b = -far * near / (far - near)
    m = np.zeros((4, 4))
    m[0, 0] = 1.0 / (t * aspect)
    m[1, 1] = 1.0 / t
    m[2, 2], m[2, 3] = a, 1.0
    m[3, 2] = b
    return m
