"""Polygons by ear clipping (render spec, "OBJ, as read"): concave faces keep their shape from
every starting corner, convex ones are the fan they always were."""

import numpy as np
import pytest

from rastercli import render
from rastercli.polygons import triangulate
from tests.helpers import screen_to_view, tiny_scene

SIZE = 32
# An L in pixels (y down), clockwise on screen: the notch is the square (16..28, 4..16).
L_SHAPE = [(4, 4), (16, 4), (16, 16), (28, 16), (28, 28), (4, 28)]


def area(points, triangles):
    p = np.asarray(points, dtype=float)
    a, b, c = (p[triangles[:, k]] for k in range(3))
    return np.abs(np.cross(b - a, c - a)[:, 2]).sum() / 2


def write_face(path, corners_px, start=0, reverse=False):
    """One OBJ face through the pixel corners, listed from `start` (OBJ's z and winding)."""
    view = screen_to_view(corners_px, SIZE, 4.0)
    order = list(range(len(corners_px)))
    order = order[start:] + order[:start]
    if reverse:
        order = order[::-1]
    lines = [f"v {x!r} {y!r} {-z!r}" for x, y, z in view.tolist()]
    lines.append("f " + " ".join(str(i + 1) for i in order))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_an_l_shape_is_cut_into_its_own_area_from_every_corner():
    points = np.array([(x, y, 0.0) for x, y in L_SHAPE])
    for start in range(6):
        rolled = np.roll(points, -start, axis=0)
        triangles, fallbacks = triangulate(rolled, np.array([6]))
        assert fallbacks == 0 and triangles.shape == (4, 3)
        assert area(rolled, triangles) == pytest.approx(12 * 24 + 12 * 12)


def test_a_convex_polygon_is_its_fan_and_triangles_pass_through():
    hexagon = np.array([(np.cos(a), np.sin(a), 0.0) for a in np.linspace(0, 2 * np.pi, 7)[:-1]])
    triangles, fallbacks = triangulate(hexagon, np.array([6]))
    assert fallbacks == 0
    assert triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]
    # A square with a corner on an edge (a straight corner) is no concave polygon either.
    square = np.array([(0, 0, 0), (1, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)], dtype=float)
    triangles, _ = triangulate(square, np.array([5]))
    assert triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4]]
    tris = np.arange(9).reshape(3, 3)
    assert (triangulate(np.zeros((9, 3)), np.array([3, 3, 3]))[0] == tris).all()


def test_a_polygon_mixed_with_others_indexes_its_own_corners():
    l_points = np.array([(x, y, 1.0) for x, y in L_SHAPE])
    points = np.concatenate([np.zeros((3, 3)), l_points, np.eye(3)])
    triangles, _ = triangulate(points, np.array([3, 6, 3]))
    assert triangles.shape == (6, 3)
    assert triangles[0].tolist() == [0, 1, 2] and triangles[5].tolist() == [9, 10, 11]
    assert ((triangles[1:5] >= 3) & (triangles[1:5] < 9)).all()
    assert area(points, triangles[1:5]) == pytest.approx(12 * 24 + 12 * 12)


def test_a_self_intersecting_polygon_is_fanned_and_counted():
    # Its first edge crosses its fourth; whatever is cut first, what is left has no ear.
    crossed = np.array([(0, 4, 0), (4, 0, 0), (3, 2, 0), (3, 0, 0), (3, 3, 0), (4, 1, 0)],
                       dtype=float)
    triangles, fallbacks = triangulate(crossed, np.array([6]))
    assert fallbacks == 1
    assert triangles.tolist() == [[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 5]]


@pytest.mark.parametrize("reverse", [False, True])
def test_an_l_face_renders_the_same_pixels_from_every_starting_corner(tmp_path, reverse):
    images = []
    for start in range(6):
        mesh = write_face(tmp_path / f"l{start}.obj", L_SHAPE, start, reverse)
        # Lit from the camera's side whichever way the face was listed.
        light = (0.0, 0.0, 1.0) if reverse else (0.0, 0.0, -1.0)
        images.append(render(tiny_scene(mesh, size=SIZE, light=light)))
    covered = images[0].any(axis=2)
    # The notch stays empty, the L is full.
    assert not covered[5:15, 17:27].any()
    assert covered[5:27, 5:15].all() and covered[17:27, 5:27].all()
    for image in images[1:]:
        assert np.array_equal(image, images[0])


def test_a_convex_face_renders_as_its_fan(tmp_path):
    pentagon = [(16, 3), (29, 12), (24, 28), (8, 28), (3, 12)]
    face = render(tiny_scene(write_face(tmp_path / "face.obj", pentagon), size=SIZE,
                             light=(0.0, 0.0, -1.0)))
    view = screen_to_view(pentagon, SIZE, 4.0)
    lines = [f"v {x!r} {y!r} {-z!r}" for x, y, z in view.tolist()]
    lines += ["f 1 2 3", "f 1 3 4", "f 1 4 5"]
    (tmp_path / "fan.obj").write_text("\n".join(lines) + "\n")
    fan = render(tiny_scene(tmp_path / "fan.obj", size=SIZE, light=(0.0, 0.0, -1.0)))
    assert face.any() and np.array_equal(face, fan)
