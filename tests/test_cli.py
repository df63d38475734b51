"""The command line: outputs, overrides, exit codes and messages, nothing written on failure."""

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.scene import HANDOUT_MODES, override
from tests.helpers import REPO


def read(path):
    return np.asarray(Image.open(path).convert("RGB"))


def test_render_writes_the_default_scene(run, tmp_path):
    result = run("render")
    assert result.exit_code == 0, result.output
    assert result.output.startswith("wrote default.png (640×480, combined, t = 0 s)")
    np.testing.assert_array_equal(read(tmp_path / "default.png"), Renderer(load_scene()).render(0.0))


def test_flags_override_the_scene(run, tmp_path):
    result = run("render", "-o", "x.png", "--size", "80x60", "--mode", "diffuse",
                 "--no-normal-map", "--no-rotate", "--time", "2.5")
    assert result.exit_code == 0, result.output
    scene = override(load_scene(), mode="diffuse", normal_map=False, rotate=False, size=(80, 60))
    np.testing.assert_array_equal(read(tmp_path / "x.png"), Renderer(scene).render(2.5))
    # Without rotation the time changes nothing.
    np.testing.assert_array_equal(read(tmp_path / "x.png"), Renderer(scene).render(0.0))


def test_mode_all_is_a_labelled_sheet_of_the_four_handout_modes(run, tmp_path):
    result = run("render", "--mode", "all", "--size", "64x48", "-o", "sheet.png", "--time", "1")
    assert result.exit_code == 0, result.output
    sheet = read(tmp_path / "sheet.png")
    assert sheet.shape == (96, 128, 3)
    for index, mode in enumerate(HANDOUT_MODES):
        single = Renderer(override(load_scene(), mode=mode, size=(64, 48))).render(1.0)
        y, x = (index // 2) * 48, (index % 2) * 64
        quadrant = sheet[y:y + 48, x:x + 64]
        # Below the label the quadrant is the single-mode render; the label itself differs.
        np.testing.assert_array_equal(quadrant[24:], single[24:])
        assert (quadrant[:12] != single[:12]).any()


@pytest.mark.parametrize("args, code, message", [
    (["--size", "64"], 2, "Invalid value for '--size': must look like 640x480, got '64'"),
    (["--size", "0x10"], 2, "Invalid value for '--size': each side must be in 1…16384, got '0x10'"),
    (["-o", "out.jpg"], 2, "Invalid value for '-o' / '--output': must end in .png, got 'out.jpg'"),
    (["--mode", "shiny"], 2, "Invalid value for '--mode'"),
    (["missing.toml"], 2, "Invalid value for '[SCENE]': File 'missing.toml' does not exist."),
    (["--time", "nan"], 2, "Invalid value for '--time': must be a finite number, got nan"),
    (["--max-anisotropy", "17"], 2, "Invalid value for '--max-anisotropy': 17 is not in the "
                                    "range 1<=x<=16."),
    (["--filter", "aniso"], 2, "Invalid value for '--filter': 'aniso' is not one of"),
    (["--lod-bias", "-5"], 2, "Invalid value for '--lod-bias': -5.0 is not in the range "
                              "-4.0<=x<=4.0."),
    (["--specular-aa", "lean"], 2, "Invalid value for '--specular-aa': 'lean' is not one of "
                                   "'none', 'toksvig'."),
])
def test_usage_errors(run, tmp_path, args, code, message):
    result = run("render", *args)
    assert result.exit_code == code
    assert message in result.output
    assert "Traceback" not in result.output
    assert list(tmp_path.iterdir()) == []


def scene_file(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("scene_text, obj_text, message", [
    ("[camera]\nfov = 190\n", None, "Error: scene.toml: camera.fov: must be in (0, 180), got 190"),
    ("[camera]\nfvo = 19\n", None, "Error: scene.toml: camera.fvo: unknown key (did you mean 'fov'?)"),
    ("[camera\n", None, "Error: scene.toml: invalid TOML:"),
    ("[render]\nmax_anisotropy = 0\n", None,
     "Error: scene.toml: render.max_anisotropy: must be in 1…16, got 0"),
    ("[render]\nmax_anisotropy = 4.0\n", None,
     "Error: scene.toml: render.max_anisotropy: must be an integer, got 4.0"),
    ('[render]\nfilter = "anisotropc"\n', None,
     "Error: scene.toml: render.filter: must be one of 'nearest', 'bilinear', 'trilinear', "
     "'anisotropic'"),
    ("[render]\nlod_bias = 4.5\n", None,
     "Error: scene.toml: render.lod_bias: must be in [-4, 4], got 4.5"),
    ('[render]\nlod_bias = "sharp"\n', None,
     "Error: scene.toml: render.lod_bias: must be a number, got 'sharp'"),
    ('[render]\nspecular_aa = "toksvik"\n', None,
     "Error: scene.toml: render.specular_aa: must be one of 'none', 'toksvig'"),
    ("[render]\ncentroid = 1\n", None,
     "Error: scene.toml: render.centroid: must be true or false, got 1"),
    ('[vehicle.textures]\ndiffuse = "gone.png"\n', None,
     "Error: scene.toml: vehicle.textures.diffuse: cannot read '"),
    ('[vehicle]\nmesh = "car.obj"\n[shading]\nmode = "depth"\n', "v 0 0 0\nv 1 0 0\nf 1 2 x\n",
     "car.obj:3: face vertex 'x' is not of the form v, v/vt, v//vn or v/vt/vn"),
    ('[vehicle]\nmesh = "car.obj"\n[shading]\nmode = "depth"\n', "v 0 0 0\nv 1 0 0\nf 1 2 3\n",
     "car.obj:3: v index 3 is out of range (2 defined in the file)"),
    ('[vehicle]\nmesh = "car.obj"\n', "mtllib gone.mtl\nusemtl a\nv 0 0 0\nv 1 0 0\nv 0 1 0\n"
     "f 1 2 3\n", "car.obj:1: mtllib 'gone.mtl': cannot read"),
    ('[vehicle.textures]\ndiffuse = "fake.png"\n', None, "not an image Pillow can read"),
])
def test_bad_input_is_one_line_exit_1_and_leaves_the_output_alone(run, tmp_path, scene_text,
                                                                  obj_text, message):
    scene_file(tmp_path, scene_text)
    if obj_text is not None:
        (tmp_path / "car.obj").write_text(obj_text)
    (tmp_path / "fake.png").write_text("not a png")
    previous = b"an earlier render"
    (tmp_path / "out.png").write_bytes(previous)
    before = sorted(p.name for p in tmp_path.iterdir())
    result = run("render", "scene.toml", "-o", "out.png")
    assert result.exit_code == 1
    assert message in result.output
    assert result.output.count("\n") == 1 and "Traceback" not in result.output
    assert (tmp_path / "out.png").read_bytes() == previous
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_init_writes_an_editable_copy_of_the_default_scene(run, tmp_path):
    result = run("init", "start")
    assert result.exit_code == 0, result.output
    names = sorted(p.name for p in (tmp_path / "start").iterdir())
    assert names == ["scene.toml", "vehicle.obj", "vehicle_diffuse.png", "vehicle_gloss.png",
                     "vehicle_normal.png", "vehicle_specular.png"]
    copied = load_scene(tmp_path / "start" / "scene.toml")
    assert copied.vehicle.mesh == tmp_path / "start" / "vehicle.obj"
    assert copied.vehicle.textures.gloss == tmp_path / "start" / "vehicle_gloss.png"
    small = dict(size=(96, 72))
    np.testing.assert_array_equal(Renderer(override(copied, **small)).render(0.5),
                                  Renderer(override(load_scene(), **small)).render(0.5))
    # A second init refuses to overwrite.
    (tmp_path / "start" / "scene.toml").write_text("# mine\n")
    result = run("init", "start")
    assert result.exit_code == 1
    assert "start/scene.toml exists already; use --force to overwrite" in result.output
    assert (tmp_path / "start" / "scene.toml").read_text() == "# mine\n"


def test_python_dash_m_and_help(tmp_path):
    result = subprocess.run([sys.executable, "-m", "rastercli", "render", "--help"],
                            capture_output=True, text=True, cwd=tmp_path)
    assert result.returncode == 0
    for option in ("--time", "--mode", "--normal-map / --no-normal-map", "--rotate / --no-rotate",
                   "--size", "--output"):
        assert option in result.stdout


def test_the_command_skips_numbas_blas_probe_and_leaves_scipy_importable():
    """rastercli's own process skips numba's scipy.linalg import (a BLAS probe no kernel needs),
    and scipy.linalg imports as usual afterwards; rastercli as a library does not touch it."""
    pytest.importorskip("scipy.linalg")
    probe = ("import sys; from rastercli.cli import _skip_numba_blas_probe; {call}"
             "import numba.np.arraymath as m; skipped = 'scipy.linalg' not in sys.modules; "
             "import scipy.linalg; print(not m._HAVE_BLAS, skipped)")
    for call, expected in (("_skip_numba_blas_probe(); ", "True True"), ("", "False False")):
        result = subprocess.run([sys.executable, "-c", probe.format(call=call)],
                                capture_output=True, text=True, check=True, cwd=REPO)
        assert result.stdout.split() == expected.split()


def render_in_subprocess(tmp_path, threads, name, *args):
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    out = tmp_path / name
    subprocess.run([sys.executable, "-m", "rastercli", "render", "-o", str(out), *args],
                   check=True, capture_output=True, env=env, cwd=REPO)
    return out.read_bytes()


@pytest.mark.parametrize("args", [["--time", "0.4"], ["--mode", "depth", "--time", "2"]])
def test_one_and_two_threads_write_identical_files(tmp_path, args):
    one = render_in_subprocess(tmp_path, 1, "one.png", *args)
    two = render_in_subprocess(tmp_path, 2, "two.png", *args)
    again = render_in_subprocess(tmp_path, 2, "again.png", *args)
    assert one == two == again


def test_the_package_ships_the_default_scene(tmp_path):
    # What `pip install .` installs: the wheel must carry the scene and every vehicle file.
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps",
                    "-q", "-w", str(tmp_path), str(REPO)], check=True, capture_output=True)
    import zipfile

    wheel = next(Path(tmp_path).glob("rastercli-*.whl"))
    names = set(zipfile.ZipFile(wheel).namelist())
    for data in ("default.toml", "vehicle.obj", "vehicle_diffuse.png", "vehicle_normal.png",
                 "vehicle_specular.png", "vehicle_gloss.png"):
        assert f"rastercli/data/{data}" in names


# A square of side 2 at the world origin, facing a camera on -z; only where the camera is set
# differs between the cases.
OUT_OF_VIEW = {
    "behind the camera": "position = [0.0, 0.0, 5.0]\ntarget = [0.0, 0.0, 10.0]\n",
    "past far": "position = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\nfar = 4.0\n",
    "beside the image": "position = [10.0, 0.0, -5.0]\ntarget = [10.0, 0.0, 0.0]\n",
}
IN_VIEW = "position = [0.0, 0.0, -5.0]\ntarget = [0.0, 0.0, 0.0]\n"


def square_scene(folder: Path, camera: str) -> Path:
    (folder / "square.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n")
    return scene_file(folder, '[render]\nwidth = 8\nheight = 8\ncull = "none"\n'
                              f'[camera]\n{camera}'
                              '[vehicle]\nmesh = "square.obj"\nposition = [0.0, 0.0, 0.0]\n'
                              '[shading]\nmode = "observed-area"\nnormal_map = false\n')


@pytest.mark.parametrize("camera", OUT_OF_VIEW.values(), ids=OUT_OF_VIEW.keys())
def test_a_model_outside_the_view_is_said_on_stderr_with_exit_0(run, tmp_path, camera):
    square_scene(tmp_path, camera)
    result = run("render", "scene.toml", "-o", "out.png", "--time", "0.5")
    assert result.exit_code == 0, result.output
    assert result.stderr.splitlines() == [
        "warning: the model is outside the view (behind the camera, past camera.far or beyond "
        "an image edge) at t = 0.5 s: out.png shows only the background"]
    assert result.stdout.startswith("wrote out.png")
    assert (read(tmp_path / "out.png") == 100).all()  # the default background, 100/255

    result = run("animate", "scene.toml", "--seconds", "0.1", "-o", "frames/", "--quiet")
    assert result.exit_code == 0, result.output
    assert len(list((tmp_path / "frames").iterdir())) == 3
    assert result.stderr.splitlines() == [
        "warning: the model is outside the view (behind the camera, past camera.far or beyond "
        "an image edge) in every frame: each shows only the background"]


def test_a_model_in_view_gets_no_warning(run, tmp_path):
    square_scene(tmp_path, IN_VIEW)
    result = run("render", "scene.toml", "-o", "out.png")
    assert result.exit_code == 0 and result.stderr == ""
    assert (read(tmp_path / "out.png") != 100).any()
    result = run("animate", "scene.toml", "--seconds", "0.1", "-o", "frames/", "--quiet")
    assert result.exit_code == 0 and result.stderr == ""


def test_in_view_holds_when_only_some_frames_see_the_model(tmp_path):
    # The square sits 3 units off its own origin and turns about it: at t = 0 it is in front of
    # the camera, half a turn later behind it. The animation is not warned about; the frame is.
    (tmp_path / "square.obj").write_text("v -1 -1 3\nv 1 -1 3\nv 1 1 3\nv -1 1 3\nf 1 2 3 4\n")
    scene = load_scene(scene_file(tmp_path, '[camera]\nposition = [0.0, 0.0, 0.0]\n'
                                            'target = [0.0, 0.0, -1.0]\nfov = 60.0\n'
                                            '[vehicle]\nmesh = "square.obj"\n'
                                            'position = [0.0, 0.0, 0.0]\nrotation_speed = 1.0\n'
                                            '[shading]\nmode = "observed-area"\n'))
    renderer = Renderer(scene)
    assert renderer.in_view(0.0) and not renderer.in_view(np.pi)


def test_the_test_extra_installs_every_optional_package_the_tests_use():
    # `pip install -e '.[test]'` runs the whole suite: without distributed the Dask tests would
    # skip, without flip-evaluator the FLIP tests fail.
    import re
    import tomllib

    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]

    def names(requirements):
        return {re.split(r"[<>=!~\[; ]", r, maxsplit=1)[0].lower() for r in requirements}

    for extra in ("compare", "distributed"):
        assert names(extras[extra]) <= names(extras["test"]), extra
