"""rastercli against the independent float64 reference (tests/reference_renderer.py), written
from the render spec alone, on models and views it was not tuned on: the embedded vehicle, a lumpy
blob with mirrored UVs and TGA maps, and a camera inside the blob so that triangles cross the near
plane and every screen edge. The bar is tests/bars.py's REFERENCE, what the README claims:
≥ 99.99 % of pixels within 1/255, PSNR ≥ 80 dB, and no bias (mean signed difference within
±0.001/255 per channel)."""

import numpy as np
import pytest

from rastercli import Renderer, load_scene
from rastercli.scene import Camera, Textures, override
from tests.bars import REFERENCE
from tests.helpers import MODES, TEXTURED, blob_scene, reference_of, with_mode, with_render
from tests.models import write_blob, write_maps
from tests.reference_renderer import load_obj_reference

CASES = [(mode, True) for mode in MODES] + [(m, False) for m in MODES if m != "depth"]


@pytest.fixture(scope="module")
def blob(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blob")
    mesh = write_blob(folder / "blob.obj")
    maps = write_maps(folder, "blob", 512, seed=7, suffix=".tga")
    return mesh, Textures(**maps), load_obj_reference(mesh)


def assert_agrees(scene, t):
    REFERENCE.check(reference_of(scene, t), Renderer(scene).render(t))


@pytest.mark.parametrize("mode, normal_map", CASES)
def test_the_blob_from_outside(blob, mode, normal_map):
    mesh, textures, _ = blob
    scene = blob_scene(mesh, textures, Camera(position=(4.0, 6.0, 0.0), target=(0.0, 0.0, 40.0)))
    assert_agrees(with_mode(scene, mode, normal_map), t=0.7)


@pytest.mark.parametrize("mode, normal_map", CASES)
def test_the_camera_inside_the_blob(blob, mode, normal_map):
    mesh, textures, _ = blob
    camera = Camera(position=(2.0, 1.0, 36.0), target=(-3.0, 0.0, 40.0), fov=70.0, near=0.1)
    scene = blob_scene(mesh, textures, camera, cull="none")
    assert_agrees(with_mode(scene, mode, normal_map), t=0.0)


@pytest.mark.parametrize("mode, normal_map", CASES)
@pytest.mark.parametrize("t", [0.0, 1.0])
def test_the_default_scene(mode, normal_map, t):
    assert_agrees(with_mode(load_scene(), mode, normal_map), t=t)


# The quality settings, on the default scene and on the textured one (big maps, minified detail).
def quality_scene(name):
    if name == "default":
        return load_scene()
    return override(load_scene(TEXTURED), size=(480, 270))


@pytest.mark.parametrize("name", ["default", "textured"])
@pytest.mark.parametrize("texture_filter", ["bilinear", "trilinear", "anisotropic"])
def test_texture_filters_agree(name, texture_filter):
    assert_agrees(with_render(quality_scene(name), filter=texture_filter), t=0.5)


@pytest.mark.parametrize("msaa", [2, 4, 8])
def test_multisampling_agrees(msaa):
    assert_agrees(with_render(quality_scene("default"), msaa=msaa), t=0.5)


def test_multisampled_trilinear_agrees_on_the_textured_scene():
    assert_agrees(with_render(quality_scene("textured"), msaa=4, filter="trilinear"), t=0.5)


@pytest.mark.parametrize("max_anisotropy", [1, 4])
def test_fewer_anisotropic_probes_agree_on_the_textured_scene(max_anisotropy):
    scene = with_render(quality_scene("textured"), filter="anisotropic",
                        max_anisotropy=max_anisotropy)
    assert_agrees(scene, t=0.5)


def test_multisampled_anisotropic_agrees_on_the_textured_scene():
    assert_agrees(with_render(quality_scene("textured"), msaa=4, filter="anisotropic"), t=0.5)


def changed_pixels(scene, t, **settings):
    """How many pixels these settings change by more than 1/255."""
    before = Renderer(scene).render(t).astype(int)
    after = Renderer(with_render(scene, **settings)).render(t).astype(int)
    return int((np.abs(after - before).max(axis=-1) > 1).sum())


# Toksvig changes over a thousand pixels of these frames (a highlight over a minified normal
# map), and none with nearest sampling, where one texel's length counts as unit.
@pytest.mark.parametrize("texture_filter, changed", [("nearest", 0), ("trilinear", 1000),
                                                     ("anisotropic", 1000)])
def test_toksvig_specular_aa_agrees(texture_filter, changed):
    scene = with_render(quality_scene("textured"), filter=texture_filter)
    assert_agrees(with_render(scene, specular_aa="toksvig"), t=0.5)
    if changed:
        assert changed_pixels(scene, 0.5, specular_aa="toksvig") > changed
    else:
        assert changed_pixels(scene, 0.5, specular_aa="toksvig") == 0


def test_toksvig_specular_aa_agrees_on_the_default_scene_with_msaa():
    scene = with_render(quality_scene("default"), filter="trilinear", msaa=4)
    assert_agrees(with_render(scene, specular_aa="toksvig"), t=0.5)
    assert changed_pixels(scene, 0.5, specular_aa="toksvig") > 1000


@pytest.mark.parametrize("texture_filter, msaa", [("trilinear", 4), ("anisotropic", 1)])
def test_a_lod_bias_agrees_on_the_textured_scene(texture_filter, msaa):
    scene = with_render(quality_scene("textured"), filter=texture_filter, msaa=msaa)
    assert_agrees(with_render(scene, lod_bias=-1.0), t=0.5)
    assert changed_pixels(scene, 0.5, lod_bias=-1.0) > 5000


# Centroid shading: a triangle that covers part of a pixel is shaded at the mean of its samples
# there, so its uv and normal are not extrapolated past its edges. It changes thousands of
# pixels of these frames (the textured rover's small triangles, with their own uv islands,
# most), and with one sample none.
@pytest.mark.parametrize("name, texture_filter, msaa, changed", [
    ("default", "bilinear", 4, 3000), ("default", "nearest", 2, 2500),
    ("textured", "bilinear", 4, 5000), ("textured", "anisotropic", 8, 5500),
    ("default", "bilinear", 1, 0)])
def test_centroid_shading_agrees(name, texture_filter, msaa, changed):
    scene = with_render(quality_scene(name), filter=texture_filter, msaa=msaa)
    assert_agrees(with_render(scene, centroid=True), t=0.5)
    if changed:
        assert changed_pixels(scene, 0.5, centroid=True) > changed
    else:
        assert changed_pixels(scene, 0.5, centroid=True) == 0
