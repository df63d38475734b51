"""camera.frame and vehicle.pivot: the model fills the frame, with its margin, at every angle of
its turn, and turns about its centre."""

import dataclasses
import math

import numpy as np
import pytest

from rastercli import load_scene
from rastercli.assets import load_geometry, resolve_scene, scene_for_mesh
from rastercli.pipeline import Renderer
from rastercli.scene import override
from rastercli.transforms import clip_from_view, view_from_world, world_from_object
from tests.models import write_figure, write_materials_model, write_offset_box, write_sphere

ANGLES = 16


@pytest.fixture(params=["materials", "parts", "broken_normals", "tiny_off_centre"])
def model_scene(request, tmp_path):
    """The four stand-in models, each as the scene `rastercli render` would make of it."""
    if request.param == "parts":
        return load_scene(write_figure(tmp_path))
    path = {"materials": lambda: write_materials_model(tmp_path),
            "broken_normals": lambda: write_sphere(tmp_path / "s.obj", inward_normals=True),
            "tiny_off_centre": lambda: write_offset_box(tmp_path / "b.obj")}[request.param]()
    return scene_for_mesh(path)[0]


def projected(scene, positions, t):
    """(N, 2) NDC x and y of object-space positions at time t, and their view depths."""
    aspect = scene.render.width / scene.render.height
    clip_from_object = world_from_object(scene.vehicle, t) @ view_from_world(scene.camera) \
        @ clip_from_view(scene.camera, aspect)
    points = np.hstack([positions.astype(np.float64), np.ones((len(positions), 1))])
    clip = points @ clip_from_object
    return clip[:, :2] / clip[:, 3:4], clip[:, 3], clip[:, 2] / clip[:, 3]


@pytest.mark.parametrize("size, elevation, margin", [((640, 480), 15.0, 0.1),
                                                     ((200, 400), 40.0, 0.25),
                                                     ((300, 100), -20.0, 0.0)])
def test_the_whole_turn_fits_with_its_margin_and_fills_the_frame(model_scene, size, elevation,
                                                                 margin):
    scene = override(model_scene, size=size)
    scene = dataclasses.replace(scene, camera=dataclasses.replace(
        scene.camera, frame=True, elevation=elevation, margin=margin))
    resolved = resolve_scene(scene)
    positions = load_geometry(resolved).mesh.positions
    turn = 2 * math.pi / resolved.vehicle.rotation_speed
    largest = 0.0
    for i in range(720):
        ndc, w, depth = projected(resolved, positions, turn * i / 720)
        assert (w > resolved.camera.near).all() and (depth < 1.0).all()
        assert (np.abs(ndc) <= 1.0 - margin + 1e-9).all()
        spans = ndc.max(axis=0) - ndc.min(axis=0)
        if i % (720 // ANGLES) == 0 and (size, margin) == ((640, 480), 0.1):
            # Half the width or the height (NDC spans 2). Not a promise for any frame: a long
            # model seen end-on in a portrait frame is narrow whatever the distance.
            assert spans.max() >= 1.0
        largest = max(largest, float(np.abs(ndc).max()))
    # Tight: at some angle of the turn the model touches the margin.
    assert largest >= (1.0 - margin) * (1 - 1e-3)


def test_the_model_turns_about_its_centre(tmp_path):
    scene = resolve_scene(scene_for_mesh(write_offset_box(tmp_path / "b.obj"))[0])
    positions = load_geometry(scene).mesh.positions.astype(np.float64)
    centre = (positions.min(axis=0) + positions.max(axis=0)) / 2
    assert scene.vehicle.pivot == pytest.approx((3.0, 5.0, -7.0))  # the file's own z
    for t in np.linspace(0.0, 6.0, 7):
        world = np.append(centre, 1.0) @ world_from_object(scene.vehicle, float(t))
        np.testing.assert_allclose(world[:3], scene.vehicle.position, atol=1e-12)


def test_the_pivot_comes_first_in_world_from_object(tmp_path):
    scene = load_scene()
    assert np.array_equal(world_from_object(scene.vehicle, 0.7),
                          world_from_object(dataclasses.replace(scene.vehicle, pivot="origin"),
                                            0.7))
    moved = dataclasses.replace(scene.vehicle, pivot=(1.0, 2.0, 3.0))
    # The file's (1, 2, 3) is (1, 2, -3) in object space: it lands on the vehicle's position.
    point = np.array([1.0, 2.0, -3.0, 1.0]) @ world_from_object(moved, 0.7)
    np.testing.assert_allclose(point[:3], scene.vehicle.position, atol=1e-12)


def test_the_handouts_scene_is_not_moved():
    scene = load_scene()
    assert resolve_scene(scene) is scene


@pytest.mark.parametrize("t", [i * 2 * math.pi / ANGLES for i in range(ANGLES)])
def test_covered_pixels_stay_inside_and_fill_the_frame(model_scene, t):
    # Observed area needs no map: the Renderer of today draws the merged mesh as it is.
    scene = resolve_scene(override(model_scene, mode="observed-area", normal_map=False,
                                   size=(64, 48)))
    frame = Renderer(scene, mesh=load_geometry(scene).mesh).render_frame(t)
    rows, columns = np.nonzero(frame.triangle_ids >= 0)
    assert rows.size
    assert rows.min() > 0 and columns.min() > 0 and rows.max() < 47 and columns.max() < 63
    assert columns.max() - columns.min() + 1 >= 32 or rows.max() - rows.min() + 1 >= 24
