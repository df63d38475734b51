"""`rastercli render --buffers DIR`: the frame's buffers, checked against its image and against
the reference renderer."""

import dataclasses

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.buffers import interpolated
from rastercli.cli import main
from rastercli.scene import override
from tests.reference_renderer import render_reference_buffers

SIZE = (160, 120)


@pytest.mark.parametrize("mode, arrays", [
    ("combined", {"normal": 3, "uv": 2, "tangent": 3}),
    ("observed-area", {"normal": 3, "uv": 2, "tangent": 3}),  # it reads the normal map
    ("depth", {}),
])
def test_buffers_are_the_frame_behind_the_image(tmp_path, mode, arrays):
    out, folder = tmp_path / "frame.png", tmp_path / "buffers"
    args = ["render", "-o", out, "--size", f"{SIZE[0]}x{SIZE[1]}", "--mode", mode,
            "--buffers", folder]
    result = CliRunner().invoke(main, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    image = np.asarray(Image.open(out))
    width, height = SIZE
    expected = {"depth": ((height, width), np.float64), "triangle": ((height, width), np.int32),
                "coverage": ((height, width), np.int32),
                **{name: ((height, width, c), np.float64) for name, c in arrays.items()}}
    if mode != "depth":
        expected["color"] = ((height, width, 3), np.float64)
    assert sorted(p.stem for p in folder.iterdir()) == sorted(expected)
    buffers = {name: np.load(folder / f"{name}.npy") for name in expected}
    for name, (shape, dtype) in expected.items():
        assert buffers[name].shape == shape and buffers[name].dtype == dtype, name
    covered = buffers["triangle"] >= 0
    assert 0 < covered.sum() < covered.size
    assert np.isfinite(buffers["depth"][covered]).all() and np.isinf(buffers["depth"][~covered]).all()
    assert (buffers["coverage"][covered] >= 1).all()
    frame = Renderer(override(load_scene(), mode=mode, size=SIZE)).render_frame()
    assert np.array_equal(frame.triangle_ids, buffers["triangle"])
    assert np.array_equal(frame.image, image)
    if mode != "depth":
        # The colour before rounding is what the PNG rounds, to the bit.
        assert np.array_equal(np.rint(buffers["color"] * 255).astype(np.uint8), image)
    for name in arrays:
        assert np.isfinite(buffers[name][covered]).all() and np.isnan(buffers[name][~covered]).all()
        if name != "uv":
            assert np.allclose(np.linalg.norm(buffers[name][covered], axis=-1), 1.0)


def test_the_float_colour_rounds_to_the_image_with_alpha_and_samples():
    scene = override(load_scene(), size=SIZE, samples=4)
    for render in (dataclasses.replace(scene.render, transparent=True),
                   dataclasses.replace(scene.render, transparent=True, samples=1, msaa=4)):
        renderer = Renderer(dataclasses.replace(scene, render=render))
        frame = renderer.render_frame(float_color=True)
        assert np.array_equal(frame.image, renderer.render())
        assert np.array_equal(np.rint(frame.color * 255).astype(np.uint8), frame.image)


def test_normals_agree_with_the_reference_renderer():
    # Observed area without the normal map is max(0, n·(−L)) of the interpolated normal, and the
    # reference renderer's float colour holds it before any rounding.
    scene = override(load_scene(), mode="observed-area", normal_map=False, size=SIZE)
    s = scene
    reference = render_reference_buffers(
        s.vehicle.mesh, width=s.render.width, height=s.render.height,
        camera_position=s.camera.position, camera_target=s.camera.look_at, fov_deg=s.camera.fov,
        near=s.camera.near, far=s.camera.far, vehicle_position=s.vehicle.position,
        yaw=s.vehicle.yaw, scale=s.vehicle.scale, rotation_speed=s.vehicle.rotation_speed,
        rotate=s.vehicle.rotate, light_direction=s.light.direction,
        light_intensity=s.light.intensity, mode=s.shading.mode, normal_map=False,
        background=s.render.background, cull=s.render.cull)
    renderer = Renderer(scene)
    frame = renderer.render_frame()
    normal = interpolated(renderer, frame.triangle_ids)["normal"]
    light = np.asarray(scene.light.unit_direction)
    same = (frame.triangle_ids >= 0) & (frame.triangle_ids == reference["triangle"])
    assert same.sum() > 0.99 * (frame.triangle_ids >= 0).sum()
    observed_area = np.maximum(0.0, normal[same] @ -light)
    # float32 mesh against the reference's float64 OBJ: a millionth, far below an 8-bit step.
    assert np.abs(observed_area - reference["color"][same][:, 0]).max() < 1e-6
