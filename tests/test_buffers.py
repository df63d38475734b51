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
from rastercli.transforms import clip_from_view, view_from_world, world_from_object
from tests.helpers import tiny_scene, write_obj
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
    assert np.isfinite(buffers["depth"][covered]).all()
    assert np.isinf(buffers["depth"][~covered]).all()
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


@pytest.mark.parametrize("near", [0.1, 48.5])  # 48.5: the near plane cuts the car
def test_normals_agree_with_the_reference_renderer(near):
    # Observed area without the normal map is max(0, n·(−L)) of the interpolated normal, and the
    # reference renderer's float colour holds it before any rounding.
    base = override(load_scene(), mode="observed-area", normal_map=False)
    s = scene = dataclasses.replace(base, camera=dataclasses.replace(base.camera, near=near))
    reference = render_reference_buffers(
        s.vehicle.mesh, width=s.render.width, height=s.render.height,
        camera_position=s.camera.position, camera_target=s.camera.look_at, fov_deg=s.camera.fov,
        near=s.camera.near, far=s.camera.far, vehicle_position=s.vehicle.position,
        yaw=s.vehicle.yaw, scale=s.vehicle.scale, rotation_speed=s.vehicle.rotation_speed,
        rotate=s.vehicle.rotate, light_direction=s.light.direction,
        light_intensity=s.light.intensity, mode=s.shading.mode, normal_map=False,
        background=s.render.background, cull=s.render.cull)
    renderer = Renderer(scene)
    ids = renderer.render_frame().triangle_ids
    normal = interpolated(renderer, ids)["normal"]
    light = np.asarray(scene.light.unit_direction)
    same = (ids >= 0) & (ids == reference["triangle"])
    assert same.sum() > 0.99 * (ids >= 0).sum()
    error = np.abs(np.maximum(0.0, normal @ -light) - reference["color"][..., 0])
    resolved = renderer.scene
    clip_from_object = world_from_object(resolved.vehicle, 0.0) @ view_from_world(
        resolved.camera) @ clip_from_view(resolved.camera, s.render.width / s.render.height)
    z = (renderer.mesh.positions.astype(np.float64) @ clip_from_object[:3, 2]
         + clip_from_object[3, 2])
    crossing = (z[renderer.mesh.triangles] < 0).any(axis=1)[np.maximum(ids, 0)] & same
    # float32 mesh against the reference's float64 OBJ: a millionth, far below an 8-bit step.
    assert error[same & ~crossing].max() < 1e-6
    # Across the near plane the renderer snaps the clipped corners, this the triangle's own:
    # still below an 8-bit step.
    assert (crossing.sum() > 100) == (near > 1)
    if crossing.any():
        assert error[crossing].max() < 1 / 255


def test_normals_of_a_floor_reaching_behind_the_camera(tmp_path):
    # Two triangles with corners behind the camera (w < 0): the renderer clips them, the
    # buffers project the corners as they are.
    positions = [(-10, -1, -5), (10, -1, -5), (10, -1, 20), (-10, -1, 20)]
    normals = [(0.6, 0.8, 0), (0, 0.8, 0.6), (-0.6, 0.8, 0), (0, 0.8, -0.6)]
    obj = write_obj(tmp_path / "floor.obj", positions, [(0, 2, 1), (0, 3, 2)], normals=normals)
    light = (0.3, -1.0, 0.2)
    scene = tiny_scene(obj, size=64, light=light)
    reference = render_reference_buffers(
        obj, width=64, height=64, fov_deg=90.0, vehicle_position=(0, 0, 0), rotate=False,
        light_direction=light, mode="observed-area", normal_map=False, background=(0, 0, 0),
        cull="none")
    renderer = Renderer(scene)
    ids = renderer.render_frame().triangle_ids
    assert np.array_equal(ids, reference["triangle"]) and (ids >= 0).sum() > 1000
    normal = interpolated(renderer, ids)["normal"]
    observed_area = np.maximum(0.0, normal @ -np.asarray(scene.light.unit_direction))
    assert np.abs(observed_area - reference["color"][..., 0])[ids >= 0].max() < 1e-6


def test_buffers_refuse_what_they_cannot_write(tmp_path):
    in_the_way = tmp_path / "notes.txt"
    in_the_way.write_text("mine")
    for extra, words in ((["--buffers", in_the_way / "b"], "is a file, not a folder"),
                         (["--mode", "all", "--buffers", tmp_path / "b"], "not --mode all")):
        args = ["render", "-o", tmp_path / "f.png", "--size", "32x24", *extra]
        result = CliRunner().invoke(main, [str(a) for a in args])
        assert result.exit_code == 2 and words in result.output, result.output
        assert not (tmp_path / "f.png").exists()
    assert in_the_way.read_text() == "mine"
