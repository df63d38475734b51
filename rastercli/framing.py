"""Placing the camera so that a turning model fills the frame (camera.frame = true).

The camera looks at the vehicle's pivot (its world `position`) from `camera.elevation` degrees
above the horizontal, along +z as the handout's camera does; the model turns about +y through
that point. Over a whole turn each vertex runs along a circle about the turn axis, of radius r
and at height h relative to the pivot (object units × scale). In the camera's frame, with
c = cos(elevation), s = sin(elevation) and the camera at distance d:
    x_view = r cos φ,   y_view = c h + s r sin φ,   z_view = d - s h + c r sin φ.
A point stays inside the frame, `margin` of each half-side left free, when |x_view| ≤ kx z_view
and |y_view| ≤ ky z_view, with kx = tan(fov/2) · aspect · (1 - margin) and ky = tan(fov/2) ·
(1 - margin). Each is linear in cos φ and sin φ, so its maximum over the whole turn is exact:
    d ≥ s h + r √(1 + kx² c²) / kx                        (left and right)
    d ≥ ((c + ky s) h + r |s - ky c|) / ky                 (top)
    d ≥ ((ky s - c) h + r |s + ky c|) / ky                 (bottom)
The distance is the largest of these over the vertices: the frame's tightest side touches the
margin at some angle of the turn, and no vertex leaves it at any angle. Both inequalities of a
side together give z_view ≥ 0; near and far are then set around the depths the turn reaches.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from rastercli.errors import SceneError
from rastercli.scene import Camera, Vec3, Vehicle

# near and far leave this factor of room around the closest and farthest depth of the turn.
_DEPTH_ROOM = 2.0
# The closest point is kept at least this share of the model's radius in front of the camera.
_MIN_CLEARANCE = 0.01


def turn_circles(vehicle: Vehicle, positions: np.ndarray, pivot: np.ndarray) -> np.ndarray:
    """(N, 2) float64: each vertex's radius about the turn axis and height above the pivot,
    in world units. positions (N, 3) in object space, pivot (3,) in object space."""
    relative = (np.asarray(positions, dtype=np.float64) - pivot) * vehicle.scale
    return np.stack([np.hypot(relative[:, 0], relative[:, 2]), relative[:, 1]], axis=1)


def framed_camera(camera: Camera, vehicle: Vehicle, positions: np.ndarray, pivot: np.ndarray,
                  aspect: float) -> Camera:
    """The camera with position, target, near and far placed to frame the whole turn, and
    frame off (so the result is a plain camera a scene file can pin)."""
    circles = turn_circles(vehicle, positions, pivot)
    r, h = circles[:, 0], circles[:, 1]
    reach = float(np.max(np.hypot(r, h))) if len(r) else 0.0
    if not reach > 0.0:
        raise SceneError("camera.frame", "cannot frame a mesh whose vertices are all at its pivot")
    elevation = math.radians(camera.elevation)
    c, s = math.cos(elevation), math.sin(elevation)
    tangent = math.tan(math.radians(camera.fov) / 2.0) * (1.0 - camera.margin)
    kx, ky = tangent * aspect, tangent
    distance = max(
        float(np.max(s * h + r * math.sqrt(1.0 + (kx * c) ** 2) / kx)),
        float(np.max(((c + ky * s) * h + r * abs(s - ky * c)) / ky)),
        float(np.max(((ky * s - c) * h + r * abs(s + ky * c)) / ky)),
    )
    closest = distance - float(np.max(s * h + c * r))
    if closest < _MIN_CLEARANCE * reach:
        distance += _MIN_CLEARANCE * reach - closest
        closest = _MIN_CLEARANCE * reach
    farthest = distance + float(np.max(c * r - s * h))
    target = np.asarray(vehicle.position, dtype=np.float64)
    forward = np.array([0.0, -s, c])
    position = target - distance * forward
    return dataclasses.replace(
        camera, frame=False, position=tuple(float(v) for v in position),
        target=tuple(float(v) for v in target), near=closest / _DEPTH_ROOM,
        far=farthest * _DEPTH_ROOM)


def orbiting_camera(camera: Camera, angle: float, center: Vec3) -> Camera:
    """The camera turned by `angle` radians about the vertical through `center`: its position
    and the point it looks at, relative to `center`, multiplied by RotationY(angle) (render spec
    "Spaces and matrices").

    The vertical through a model's `position` is the axis the model turns about; turning the
    camera by -a about it shows the model as turning the model by a would, except for the
    light, which stays where it is in the world (camera.orbit)."""
    c, s = math.cos(angle), math.sin(angle)
    origin = np.asarray(center, dtype=np.float64)

    def turned(point: Vec3) -> tuple[float, float, float]:
        x, y, z = np.asarray(point, dtype=np.float64) - origin
        return tuple(float(v) for v in origin + (x * c + z * s, y, -x * s + z * c))

    return dataclasses.replace(camera, position=turned(camera.position),
                               target=turned(camera.look_at))
