"""The first minutes with one's own model: nothing lost, nothing grey without a word, every knob
on the command line. Each test runs the command line as a new user would, in the model's folder."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer
from rastercli.assets import scene_for_mesh
from rastercli.scene import Camera, Light, RenderSettings, Scene, Shading, Textures, Vehicle, \
    load_scene
from tests.bars import REFERENCE
from tests.models import write_blob, write_maps, write_sphere
from tests.reference_renderer import render_reference

SIZE = "48x36"


def pixels(path):
    with Image.open(path) as image:
        return np.asarray(image.convert("RGBA" if "A" in image.mode else "RGB")).astype(int)


def snapshot(folder):
    return {p.name: p.read_bytes() for p in folder.iterdir() if p.is_file()}


def solid(path, rgb, size=8):
    Image.fromarray(np.full((size, size, 3), rgb, np.uint8)).save(path)
    return path


def model_pixels(image):
    """The pixels the model covers: those that differ from the default background."""
    return (np.abs(image[..., :3] - 100) > 0).any(axis=2)


# A render never replaces a file it reads, and a default name never replaces a user's file.

def test_a_render_never_replaces_the_map_it_reads(run, tmp_path):
    write_sphere(tmp_path / "tuktuk.obj", mtllib="tuktuk.mtl")
    (tmp_path / "tuktuk.mtl").write_text("newmtl skin\nmap_Kd tuktuk.png\n")
    solid(tmp_path / "tuktuk.png", (200, 30, 30))
    before = snapshot(tmp_path)
    result = run("render", "tuktuk.obj", "--size", SIZE)
    assert result.exit_code == 2, result.output
    assert "tuktuk.png" in result.stderr and "-o" in result.stderr
    result = run("render", "tuktuk.obj", "--size", SIZE, "-o", "tuktuk.png")
    assert result.exit_code == 2, result.output
    assert "tuktuk.png" in result.stderr and "tuktuk.mtl" in result.stderr
    assert snapshot(tmp_path) == before


def test_no_input_of_a_scene_is_replaced_by_render_or_animate(run, tmp_path):
    mesh = write_sphere(tmp_path / "ball.obj")
    solid(tmp_path / "paint.png", (30, 200, 30))
    (tmp_path / "s.toml").write_text(
        'version = 1\n[camera]\nframe = true\n[vehicle]\nmesh = "ball.obj"\n'
        'position = [0, 0, 0]\n[vehicle.textures]\ndiffuse = "paint.png"\n')
    before = snapshot(tmp_path)
    result = run("render", "s.toml", "--size", SIZE, "-o", "paint.png")
    assert result.exit_code == 2 and "paint.png" in result.stderr, result.output
    (tmp_path / "frames").mkdir()
    solid(tmp_path / "frames" / "frame_0000.png", (1, 2, 3))
    (tmp_path / "s2.toml").write_text((tmp_path / "s.toml").read_text().replace(
        "paint.png", "frames/frame_0000.png"))
    result = run("animate", "s2.toml", "--size", SIZE, "--seconds", "0.1", "--fps", "10",
                 "-o", "frames/", "-q")
    assert result.exit_code == 2 and "frame_0000.png" in result.stderr, result.output
    assert mesh.read_bytes() == before["ball.obj"] and snapshot(tmp_path) == {
        **before, "s2.toml": (tmp_path / "s2.toml").read_bytes()}


def test_the_default_name_replaces_only_what_rastercli_made(run, tmp_path):
    write_sphere(tmp_path / "head.obj")
    solid(tmp_path / "head.png", (10, 20, 30))  # the user's own picture, read by nothing
    before = snapshot(tmp_path)
    result = run("render", "head.obj", "--size", SIZE)
    assert result.exit_code == 2, result.output
    assert "head.png" in result.stderr and "-o" in result.stderr
    assert snapshot(tmp_path) == before
    # Named with -o, it may be replaced; from then on it is rastercli's own, and the default
    # name replaces it again.
    assert run("render", "head.obj", "--size", SIZE, "-o", "head.png").exit_code == 0
    made = (tmp_path / "head.png").read_bytes()
    assert made != before["head.png"]
    result = run("render", "head.obj", "--size", SIZE, "--time", "1")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "head.png").read_bytes() != made


def test_a_mode_all_sheet_is_replaced_by_the_next_one(run, tmp_path):
    write_sphere(tmp_path / "ball.obj")
    assert run("render", "ball.obj", "--size", SIZE, "--mode", "all").exit_code == 0
    result = run("render", "ball.obj", "--size", SIZE, "--mode", "all")
    assert result.exit_code == 0, result.output


# Every mode renders every model; what is missing is said once, and so is what lies beside it.

def test_maps_beside_a_bare_model_are_named_with_the_flag_to_use_them(run, tmp_path):
    write_sphere(tmp_path / "african_head.obj")
    solid(tmp_path / "african_head_diffuse.png", (200, 30, 30))
    solid(tmp_path / "african_head_nm_tangent.png", (128, 128, 255))
    solid(tmp_path / "african_head_spec.png", (40, 40, 40))
    result = run("render", "african_head.obj", "--size", SIZE, "-o", "grey.png")
    assert result.exit_code == 0, result.output
    assert "--diffuse african_head_diffuse.png" in result.stderr
    assert "--normal african_head_nm_tangent.png" in result.stderr
    assert "--specular african_head_spec.png" in result.stderr
    grey = pixels(tmp_path / "grey.png")
    covered = model_pixels(grey)
    assert covered.any()
    assert (grey[covered][:, 0] == grey[covered][:, 1]).all()  # never used unasked
    result = run("render", "african_head.obj", "--size", SIZE, "-o", "red.png",
                 "--diffuse", "african_head_diffuse.png")
    assert result.exit_code == 0, result.output
    red = pixels(tmp_path / "red.png")
    assert (red[covered][:, 0] > red[covered][:, 1]).mean() > 0.9
    assert "--diffuse" not in result.stderr


@pytest.mark.parametrize("suffix", [".gif", ".webp", ".apng"])
def test_a_turntable_beside_the_model_is_not_named_as_its_map(run, tmp_path, suffix):
    """The animation rastercli wrote of a model, named after it, is no map of it."""
    write_sphere(tmp_path / "ball.obj")
    result = run("animate", "ball.obj", "--size", SIZE, "--seconds", "0.2", "-o",
                 f"ball{suffix}")
    assert result.exit_code == 0, result.output
    solid(tmp_path / "ball_spec.png", (40, 40, 40))  # a still image beside it still is
    result = run("render", "ball.obj", "--size", SIZE, "-o", "x.png")
    assert result.exit_code == 0, result.output
    assert "--specular ball_spec.png" in result.stderr
    assert f"ball{suffix}" not in result.stderr


def test_a_constant_from_the_command_line_colours_a_model_without_materials(run, tmp_path):
    write_sphere(tmp_path / "ball.obj")
    result = run("render", "ball.obj", "--size", SIZE, "--diffuse", "0,0,1", "-o", "blue.png")
    assert result.exit_code == 0, result.output
    image = pixels(tmp_path / "blue.png")
    covered = model_pixels(image)
    assert covered.any() and (image[covered][:, :2] == 0).all()
    assert (image[covered][:, 2] > 0).mean() > 0.5  # the side away from the light is black
    result = run("render", "ball.obj", "--diffuse", "0,1", "-o", "x.png")
    assert result.exit_code == 2 and "--diffuse" in result.stderr
    result = run("render", "ball.obj", "--normal", "0,0,1", "-o", "x.png")
    assert result.exit_code == 2 and "--normal" in result.stderr
    result = run("render", "ball.obj", "--gloss", "missing.png", "-o", "x.png")
    assert result.exit_code == 2 and "missing.png" in result.stderr


def test_an_mtl_of_the_models_name_without_mtllib_is_named(run, tmp_path):
    write_sphere(tmp_path / "head.obj")
    (tmp_path / "head.mtl").write_text("newmtl skin\nKd 1 0 0\n")
    result = run("render", "head.obj", "--size", SIZE, "-o", "x.png")
    assert result.exit_code == 0, result.output
    assert "head.mtl" in result.stderr and "mtllib head.mtl" in result.stderr


def test_every_mode_renders_a_model_with_map_kd_only(run, tmp_path):
    write_sphere(tmp_path / "m.obj", mtllib="m.mtl")
    (tmp_path / "m.mtl").write_text("newmtl skin\nmap_Kd paint.png\n")
    solid(tmp_path / "paint.png", (200, 30, 30))
    result = run("render", "m.obj", "--size", SIZE, "--mode", "all", "-o", "all.png")
    assert result.exit_code == 0, result.output
    said = [line for line in result.stderr.splitlines() if "Ks" in line]
    assert len(said) == 1 and "Ns" in said[0], result.stderr
    result = run("render", "m.obj", "--size", SIZE, "--mode", "specular", "-o", "spec.png")
    assert result.exit_code == 0, result.output
    image = pixels(tmp_path / "spec.png")
    covered = model_pixels(image)
    assert covered.any() and (image[covered] == 0).all()  # no Ks: no highlight
    for mode in ("combined", "diffuse"):
        result = run("render", "m.obj", "--size", SIZE, "--mode", mode, "-o", f"{mode}.png")
        assert result.exit_code == 0, result.output
    assert run("render", "m.obj", "--size", SIZE, "--mode", "diffuse", "--specular", "0.5",
               "--gloss", "1", "-o", "lit.png").exit_code == 0


def test_a_scene_missing_maps_renders_with_the_defaults_and_says_so(run, tmp_path):
    write_sphere(tmp_path / "ball.obj")
    (tmp_path / "s.toml").write_text('version = 1\n[camera]\nframe = true\n[vehicle]\n'
                                     'mesh = "ball.obj"\nposition = [0, 0, 0]\n')
    result = run("render", "s.toml", "--size", SIZE, "--mode", "combined", "-o", "c.png")
    assert result.exit_code == 0, result.output
    assert result.stderr.count("\n") == 2, result.stderr  # the defaults, the flat normals
    assert "diffuse" in result.stderr and "normal" in result.stderr


def test_normal_map_on_without_a_normal_map_is_said_once(run, tmp_path):
    write_sphere(tmp_path / "ball.obj")
    solid(tmp_path / "paint.png", (30, 200, 30))
    (tmp_path / "s.toml").write_text(
        'version = 1\n[camera]\nframe = true\n[vehicle]\nmesh = "ball.obj"\n'
        'position = [0, 0, 0]\n[vehicle.textures]\ndiffuse = "paint.png"\n'
        '[shading]\nmode = "diffuse"\n')
    result = run("animate", "s.toml", "--size", SIZE, "--seconds", "0.2", "--fps", "10",
                 "-o", "f/", "-q")
    assert result.exit_code == 0, result.output
    said = [line for line in result.stderr.splitlines() if "normal" in line]
    assert len(said) == 1 and "shading.normal_map" in said[0], result.stderr


# Flags for the background, the camera's elevation and an orbit.

def test_background_flag(run, tmp_path):
    write_sphere(tmp_path / "ball.obj")
    result = run("render", "ball.obj", "--size", SIZE, "--background", "0,0,1", "-o", "b.png")
    assert result.exit_code == 0, result.output
    assert pixels(tmp_path / "b.png")[0, 0].tolist() == [0, 0, 255]
    result = run("render", "ball.obj", "--size", SIZE, "--background", "transparent",
                 "-o", "t.png")
    assert result.exit_code == 0, result.output
    assert pixels(tmp_path / "t.png")[0, 0, 3] == 0
    for bad in ("2,0,0", "red", "0,0"):
        result = run("render", "ball.obj", "--background", bad, "-o", "x.png")
        assert result.exit_code == 2 and "--background" in result.stderr, result.output


def test_elevation_flag_moves_the_camera(run, tmp_path):
    write_sphere(tmp_path / "ball.obj")
    solid(tmp_path / "paint.png", (30, 200, 30))
    ball = tmp_path / "ball.obj"
    assert run("render", ball, "--size", SIZE, "-o", "a.png").exit_code == 0
    result = run("render", ball, "--size", SIZE, "--elevation", "50", "-o", "b.png")
    assert result.exit_code == 0, result.output
    scene, _ = scene_for_mesh(ball)
    scene = dataclasses.replace(scene, render=RenderSettings(width=48, height=36),
                                camera=dataclasses.replace(scene.camera, elevation=50.0))
    assert np.array_equal(pixels(tmp_path / "b.png"), Renderer(scene).render(0.0))
    assert not np.array_equal(pixels(tmp_path / "a.png"), pixels(tmp_path / "b.png"))
    # A scene with a fixed camera is framed from that elevation instead.
    result = run("render", "--size", SIZE, "--elevation", "50", "-o", "d.png")
    assert result.exit_code == 0, result.output
    result = run("render", ball, "--elevation", "90", "-o", "x.png")
    assert result.exit_code == 2 and "--elevation" in result.stderr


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


def test_orbit_flag_and_key(run, tmp_path):
    ball = write_sphere(tmp_path / "ball.obj")
    solid(tmp_path / "paint.png", (30, 200, 30))
    common = ("--size", SIZE, "--diffuse", "paint.png", "--time", "2")
    assert run("render", ball, *common, "-o", "turn.png").exit_code == 0
    result = run("render", ball, *common, "--orbit", "-o", "orbit.png")
    assert result.exit_code == 0, result.output
    assert not np.array_equal(pixels(tmp_path / "turn.png"), pixels(tmp_path / "orbit.png"))
    result = run("animate", ball, "--size", SIZE, "--seconds", "0.3", "--fps", "10",
                 "--turns", "1", "--orbit", "-o", "f/", "-q")
    assert result.exit_code == 0, result.output
    frames = sorted((tmp_path / "f").iterdir())
    assert len(frames) == 3 and not np.array_equal(pixels(frames[0]), pixels(frames[1]))
    (tmp_path / "s.toml").write_text('version = 1\n[camera]\nframe = true\norbit = true\n'
                                     '[vehicle]\nmesh = "ball.obj"\nposition = [0, 0, 0]\n')
    assert load_scene(tmp_path / "s.toml").camera.orbit is True


# init --mesh: every key does what it says.

def test_after_init_mesh_editing_elevation_changes_the_picture(run, tmp_path):
    write_sphere(tmp_path / "model" / "ball.obj")
    assert run("init", "work", "--mesh", "model/ball.obj").exit_code == 0
    scene_file = tmp_path / "work" / "scene.toml"
    text = scene_file.read_text()
    assert "frame = true" in text and "elevation = 15.0" in text
    assert run("render", scene_file, "--size", SIZE, "-o", "a.png").exit_code == 0
    scene_file.write_text(text.replace("elevation = 15.0", "elevation = 50.0"))
    result = run("render", scene_file, "--size", SIZE, "-o", "b.png")
    assert result.exit_code == 0, result.output
    assert not np.array_equal(pixels(tmp_path / "a.png"), pixels(tmp_path / "b.png"))
    # The fixed camera is there to uncomment: the same picture, pinned.
    lines = [line[2:] if line.startswith("# position") or line.startswith("# target")
             or line.startswith("# near") or line.startswith("# far") else line
             for line in text.splitlines()]
    scene_file.write_text("\n".join(lines).replace("frame = true", "frame = false") + "\n")
    result = run("render", scene_file, "--size", SIZE, "-o", "c.png")
    assert result.exit_code == 0, result.output
    assert np.array_equal(pixels(tmp_path / "a.png"), pixels(tmp_path / "c.png"))


# The smaller items.

def test_an_empty_map_is_called_empty(run, tmp_path):
    write_sphere(tmp_path / "ball.obj")
    (tmp_path / "paint.png").write_bytes(b"")
    result = run("render", "ball.obj", "--diffuse", "paint.png", "-o", "x.png")
    assert result.exit_code == 1 and "is empty" in result.stderr, result.output


def test_compare_refuses_an_animated_image(run, tmp_path):
    frames = [Image.new("RGB", (4, 4), c) for c in ((0, 0, 0), (255, 255, 255))]
    frames[0].save(tmp_path / "a.gif", save_all=True, append_images=frames[1:])
    frames[0].save(tmp_path / "b.png")
    result = run("compare", "b.png", "a.gif")
    assert result.exit_code == 2 and "2 frames" in result.stderr, result.output


def test_encode_names_a_glob_as_the_frames_argument(run, tmp_path):
    result = run("encode", "q_*.png")
    assert result.exit_code == 2, result.output
    assert "FRAMES" in result.stderr and "####" in result.stderr
    assert "unknown extension" not in result.stderr


def test_transparent_false_beside_a_transparent_background_is_an_error(run, tmp_path):
    (tmp_path / "s.toml").write_text('version = 1\n[render]\nbackground = "transparent"\n'
                                     'transparent = false\n')
    result = run("render", "s.toml", "-o", "x.png")
    assert result.exit_code == 1 and "render.transparent" in result.stderr, result.output


def test_help_speaks_of_the_model_not_the_handouts_keys(run):
    for command in ("render", "animate"):
        text = run(command, "--help").output
        assert "F5" not in text and "F6" not in text and "F7" not in text
        assert "vehicle's rotation" not in text
        for flag in ("--diffuse", "--normal", "--specular", "--gloss", "--background",
                     "--elevation", "--orbit"):
            assert flag in text


def test_compare_never_writes_its_diff_over_an_image_it_compares(run, tmp_path):
    solid(tmp_path / "a.png", (0, 0, 0))
    solid(tmp_path / "b.png", (9, 9, 9))
    before = snapshot(tmp_path)
    result = run("compare", "a.png", "b.png", "--diff", "a.png")
    assert result.exit_code == 2 and "GOLDEN" in result.stderr, result.output
    assert snapshot(tmp_path) == before
