"""The matrices of render spec "Spaces and matrices" against hand-computed values."""

import math

import numpy as np

from rastercli.scene import Camera, Vehicle
from rastercli.transforms import clip_from_view, rotation_y, view_from_world, world_from_object


def apply(point, matrix):
    return np.append(np.asarray(point, dtype=float), 1.0) @ matrix


def test_rotation_y_rows():
    expected = np.array([[0, 0, -1, 0], [0, 1, 0, 0], [1, 0, 0, 0], [0, 0, 0, 1]], dtype=float)
    np.testing.assert_allclose(rotation_y(math.pi / 2), expected, atol=1e-15)
    # Row vectors: +x turns to -z, +z turns to +x.
    np.testing.assert_allclose(apply((1, 0, 0), rotation_y(math.pi / 2))[:3], (0, 0, -1), atol=1e-15)


def test_world_rotates_then_scales_then_translates():
    vehicle = Vehicle(position=(1.0, 2.0, 3.0), scale=2.0, yaw=math.pi / 2, rotation_speed=0.0)
    np.testing.assert_allclose(apply((1, 0, 0), world_from_object(vehicle, 0.0)),
                               (1, 2, 1, 1), atol=1e-14)
    turning = Vehicle(position=(0.0, 0.0, 0.0), yaw=0.0, rotation_speed=0.5)
    np.testing.assert_allclose(world_from_object(turning, math.pi), rotation_y(math.pi / 2), atol=1e-15)


def test_view_of_the_default_camera_is_identity():
    np.testing.assert_array_equal(view_from_world(Camera()), np.eye(4))


def test_view_of_a_camera_looking_along_x():
    camera = Camera(position=(1.0, 2.0, 3.0), target=(11.0, 2.0, 3.0))
    # forward = +x, right = cross(+y, forward) = -z, up = +y.
    np.testing.assert_allclose(apply((6, 2, 3), view_from_world(camera)), (0, 0, 5, 1), atol=1e-14)
    np.testing.assert_allclose(apply((1, 2, 1), view_from_world(camera)), (2, 0, 0, 1), atol=1e-14)
    np.testing.assert_allclose(apply((1, 5, 3), view_from_world(camera)), (0, 3, 0, 1), atol=1e-14)


def test_projection_is_perspective_fov_lh():
    camera = Camera(fov=90.0, near=1.0, far=11.0)
    m = clip_from_view(camera, aspect=2.0)
    a, b = 11.0 / 10.0, -11.0 / 10.0
    expected = np.array([[0.5, 0, 0, 0], [0, 1, 0, 0], [0, 0, a, 1], [0, 0, b, 0]])
    np.testing.assert_allclose(m, expected, rtol=1e-15)
    near, far = apply((0, 0, 1), m), apply((0, 0, 11), m)
    assert near[2] / near[3] == 0.0 and math.isclose(far[2] / far[3], 1.0, rel_tol=1e-15)
    assert near[3] == 1.0 and far[3] == 11.0  # w = view z


def test_handout_fov_45():
    m = clip_from_view(Camera(), aspect=640 / 480)
    t = math.tan(math.radians(22.5))
    assert math.isclose(m[1, 1], 1 / t) and math.isclose(m[0, 0], 1 / (t * 640 / 480))
