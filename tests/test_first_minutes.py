"""The camera's orbit about a still model, against the independent reference renderer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rastercli import Renderer
from rastercli.scene import Camera, Light, RenderSettings, Scene, Shading, Textures, Vehicle
from tests.bars import REFERENCE
from tests.models import write_blob, write_maps
from tests.reference_renderer import render_reference


def orbit_scene(mesh, textures, orbit, camera=None):
    return Scene(
        render=RenderSettings(width=96, height=72),
        camera=camera or Camera(position=(5.0, 12.0, 0.0), target=(0.0, 0.0, 40.0), orbit=orbit),
        vehicle=Vehicle(mesh=mesh, position=(0.0, 0.0, 40.0), textures=textures, yaw=0.3,
                        rotation_speed=0.9),
        light=Light(), shading=Shading())



@pytest.fixture(scope="module")
def blob(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blob")
    mesh = write_blob(folder / "blob.obj", rings=16, segments=32)
    return mesh, Textures(**write_maps(folder, "blob", 64, seed=3, suffix=".png"))



def test_an_orbit_frame_is_the_still_model_seen_from_the_orbits_camera(blob):
    """Against the independent reference: the model at its yaw, the light where it was, the
    camera turned about the vertical through the model's position by -rotation_speed · t."""
    from rastercli.framing import orbiting_camera

    mesh, textures = blob
    scene = orbit_scene(mesh, textures, orbit=True)
    t = 1.3
    camera = orbiting_camera(scene.camera, -0.9 * t, scene.vehicle.position)
    expected = render_reference(
        mesh, width=96, height=72, t=0.0, camera_position=camera.position,
        camera_target=camera.look_at, fov_deg=camera.fov, near=camera.near, far=camera.far,
        vehicle_position=scene.vehicle.position, yaw=0.3, rotation_speed=0.9, rotate=False,
        light_direction=scene.light.direction, mode="combined", normal_map=True,
        **{kind: getattr(textures, kind) for kind in ("diffuse", "normal", "specular", "gloss")})
    REFERENCE.check(expected, Renderer(scene).render(t))
    position = np.subtract(camera.position, camera.look_at)
    assert math.isclose(math.atan2(position[0], -position[2]), 0.9 * t + math.atan2(5.0, 40.0))



def test_an_orbit_keeps_the_light_in_the_world(blob):
    mesh, textures = blob
    orbit, turning = (Renderer(orbit_scene(mesh, textures, flag)) for flag in (True, False))
    assert np.array_equal(orbit.render(0.0), turning.render(0.0))
    # Half a turn on: the same silhouette (the view is the same), other sides lit.
    t = math.pi / 0.9
    a, b = orbit.render_frame(t), turning.render_frame(t)
    assert ((a.triangle_ids >= 0) == (b.triangle_ids >= 0)).mean() > 0.99
    assert np.abs(a.image.astype(int) - b.image.astype(int)).mean() > 10

