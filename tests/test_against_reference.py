"""rastercli against the independent float64 reference (tests/reference_renderer.py), written
from the render spec alone, on models and views it was not tuned on: the embedded vehicle, a lumpy
blob with mirrored UVs and TGA maps, and a camera inside the blob so that triangles cross the near
plane and every screen edge. The bar is tests/bars.py's REFERENCE, what the README claims:
≥ 99.99 % of pixels within 1/255, PSNR ≥ 80 dB, and no bias (mean signed difference within
±0.001/255 per channel)."""

import dataclasses

import pytest

from rastercli import Renderer, load_scene
from rastercli.bench import accepts
from rastercli.scene import (Camera, Light, RenderSettings, Scene, Shading, Textures, Vehicle,
                             override)
from tests.bars import REFERENCE
from tests.conftest import REPO, skip_unless_observed_area_reads_the_normal_map
from tests.models import write_blob, write_maps
from tests.reference_renderer import load_obj_reference, render_reference

MODES = ["observed-area", "diffuse", "specular", "combined", "depth"]
CASES = [(mode, True) for mode in MODES] + [(m, False) for m in MODES if m != "depth"]


@pytest.fixture(scope="module")
def blob(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blob")
    mesh = write_blob(folder / "blob.obj")
    maps = write_maps(folder, "blob", 512, seed=7, suffix=".tga")
    return mesh, Textures(**maps), load_obj_reference(mesh)


def blob_scene(mesh, textures, camera, size=(320, 240)):
    return Scene(
        render=RenderSettings(width=size[0], height=size[1]),
        camera=camera,
        vehicle=Vehicle(mesh=mesh, position=(0.0, 0.0, 40.0), textures=textures, yaw=0.3),
        light=Light(),
        shading=Shading(),
    )


def reference_of(scene, t, texture_filter=None):
    """The reference's frame of a rastercli scene; texture_filter overrides the scene's."""
    s = scene
    return render_reference(
        s.vehicle.mesh, width=s.render.width, height=s.render.height, t=t,
        camera_position=s.camera.position, camera_target=s.camera.look_at, fov_deg=s.camera.fov,
        near=s.camera.near, far=s.camera.far, vehicle_position=s.vehicle.position,
        yaw=s.vehicle.yaw, scale=s.vehicle.scale, rotation_speed=s.vehicle.rotation_speed,
        rotate=s.vehicle.rotate, light_direction=s.light.direction,
        light_intensity=s.light.intensity, mode=s.shading.mode,
        normal_map=s.shading.normal_map,
        shininess=s.shading.shininess, ambient=s.shading.ambient,
        background=s.render.background, cull=s.render.cull,
        texture_filter=texture_filter or s.render.filter, msaa=s.render.msaa,
        **{kind: getattr(s.vehicle.textures, kind) for kind in ("diffuse", "normal", "specular", "gloss")},
    )


def assert_agrees(scene, t):
    skip_unless_observed_area_reads_the_normal_map(scene.shading.mode, scene.shading.normal_map)
    REFERENCE.check(reference_of(scene, t), Renderer(scene).render(t))


def with_mode(scene, mode, normal_map):
    return dataclasses.replace(scene, shading=dataclasses.replace(scene.shading, mode=mode,
                                                                  normal_map=normal_map))


@pytest.mark.parametrize("mode, normal_map", CASES)
def test_the_blob_from_outside(blob, mode, normal_map):
    mesh, textures, _ = blob
    scene = blob_scene(mesh, textures, Camera(position=(4.0, 6.0, 0.0), target=(0.0, 0.0, 40.0)))
    assert_agrees(with_mode(scene, mode, normal_map), t=0.7)


@pytest.mark.parametrize("mode, normal_map", CASES)
def test_the_camera_inside_the_blob(blob, mode, normal_map):
    mesh, textures, _ = blob
    camera = Camera(position=(2.0, 1.0, 36.0), target=(-3.0, 0.0, 40.0), fov=70.0, near=0.1)
    scene = dataclasses.replace(blob_scene(mesh, textures, camera),
                                render=RenderSettings(width=320, height=240, cull="none"))
    assert_agrees(with_mode(scene, mode, normal_map), t=0.0)


@pytest.mark.parametrize("mode, normal_map", CASES)
@pytest.mark.parametrize("t", [0.0, 1.0])
def test_the_default_scene(mode, normal_map, t):
    scene = load_scene()
    if not scene.vehicle.mesh.exists():
        pytest.skip("the embedded vehicle is not generated yet")
    assert_agrees(with_mode(scene, mode, normal_map), t=t)


# The quality settings, on the default scene and on the textured one (big maps, minified detail).
TEXTURED = REPO / "scenes" / "textured" / "textured.toml"


def quality_scene(name):
    if name == "default":
        return load_scene()
    return override(load_scene(TEXTURED), size=(480, 270))


def with_render(scene, **settings):
    if not accepts(scene, **settings):
        shown = ", ".join(f"{k} = {v!r}" for k, v in settings.items())
        pytest.skip(f"rastercli's RenderSettings does not take {shown} yet")
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **settings))


@pytest.mark.parametrize("name", ["default", "textured"])
@pytest.mark.parametrize("texture_filter", ["bilinear", "trilinear"])
def test_texture_filters_agree(name, texture_filter):
    assert_agrees(with_render(quality_scene(name), filter=texture_filter), t=0.5)


@pytest.mark.parametrize("msaa", [2, 4, 8])
def test_multisampling_agrees(msaa):
    assert_agrees(with_render(quality_scene("default"), msaa=msaa), t=0.5)


def test_multisampled_trilinear_agrees_on_the_textured_scene():
    assert_agrees(with_render(quality_scene("textured"), msaa=4, filter="trilinear"), t=0.5)
