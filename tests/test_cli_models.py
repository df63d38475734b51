"""A bare OBJ on the command line: render, animate and init --mesh make the same framed scene."""

import numpy as np
from PIL import Image

from tests.models import write_offset_box


def covered(path):
    image = np.asarray(Image.open(path).convert("RGB")).astype(int)
    return (np.abs(image - 100) > 0).any(axis=2)


def test_render_a_bare_obj_framed_and_say_what_it_left_out(run, tmp_path):
    model = write_offset_box(tmp_path / "speck.obj")
    result = run("render", model, "--size", "64x48", "--time", "2")
    assert result.exit_code == 0, result.output + result.stderr
    assert result.stdout.startswith("wrote speck.png (64×48, observed-area, t = 2 s)")
    assert "observed-area mode: no Kd or map_Kd" in result.stderr
    assert "normal map off" in result.stderr
    mask = covered(tmp_path / "speck.png")
    rows, columns = np.nonzero(mask)
    assert rows.min() > 0 and columns.min() > 0 and rows.max() < 47 and columns.max() < 63
    assert np.ptp(columns) + 1 >= 32 or np.ptp(rows) + 1 >= 24
    # Asked for a mode, it says nothing of the mode it would have chosen.
    result = run("render", model, "--size", "64x48", "--mode", "depth", "--no-normal-map")
    assert result.exit_code == 0 and result.stderr == ""


def test_init_mesh_writes_the_scene_render_makes(run, tmp_path):
    model = write_offset_box(tmp_path / "models" / "speck.obj")
    assert run("init", "work", "--mesh", model).exit_code == 0
    assert run("render", model, "--time", "1.5", "-o", "direct.png").exit_code == 0
    result = run("render", "work/scene.toml", "--time", "1.5", "-o", "pinned.png")
    assert result.exit_code == 0, result.output + result.stderr
    assert result.stderr == ""
    assert (tmp_path / "direct.png").read_bytes() == (tmp_path / "pinned.png").read_bytes()


def test_animate_a_bare_obj(run, tmp_path):
    model = write_offset_box(tmp_path / "speck.obj")
    result = run("animate", model, "--seconds", "0.2", "--fps", "10", "--size", "32x24",
                 "-o", "frames/", "-q")
    assert result.exit_code == 0, result.output + result.stderr
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == ["frame_0000.png",
                                                                     "frame_0001.png"]
    assert all(covered(p).any() for p in (tmp_path / "frames").iterdir())


def test_a_bad_obj_is_one_line(run, tmp_path):
    (tmp_path / "bad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    result = run("render", tmp_path / "bad.obj")
    assert result.exit_code == 1
    assert result.stderr.count("\n") == 1 and "bad.obj:2: v index 2 is out of range" in \
        result.stderr


def test_a_bare_obj_whose_mtl_is_missing_still_renders_and_says_so(run, tmp_path):
    model = write_offset_box(tmp_path / "speck.obj")
    model.write_text("mtllib gone.mtl\nusemtl paint\n" + model.read_text())
    result = run("render", model, "--size", "32x24")
    assert result.exit_code == 0, result.output
    assert "observed-area mode: no Kd or map_Kd in 'paint'" in result.stderr
    assert "speck.obj:1: mtllib 'gone.mtl': cannot read" in result.stderr


def test_a_ply_without_colours_is_told_which_flags_give_them(run, tmp_path):
    """STL and PLY have no materials, so the notes name the command line's map flags, not MTL
    statements the file cannot hold."""
    header = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
              "property float z\n{}element face 1\nproperty list uchar int vertex_indices\n"
              "end_header\n")
    (tmp_path / "grey.ply").write_text(header.format("") + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    (tmp_path / "tinted.ply").write_text(
        header.format("property uchar red\nproperty uchar green\nproperty uchar blue\n")
        + "0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n")
    cases = [(("grey.ply",), "grey.ply: observed-area mode: grey.ply has no colours (--diffuse "
                             "gives a map or a colour)\ngrey.ply: normal map off: grey.ply has no "
                             "normal map (--normal gives one)\n"),
             (("tinted.ply",), "tinted.ply: diffuse mode: tinted.ply has no specular or gloss map "
                               "(--specular and --gloss give them)\n"),
             (("tinted.ply", "--specular", "0.5"), "tinted.ply: diffuse mode: tinted.ply has no "
                                                   "gloss map (--gloss gives one)\n")]
    for arguments, said in cases:
        result = run("render", *arguments, "--size", "32x24",
                     "-o", "out.png")
        assert result.exit_code == 0, result.output + result.stderr
        assert result.stderr.startswith(said), result.stderr
        assert "Kd" not in result.stderr and "map_Bump" not in result.stderr


def test_a_command_that_fails_says_its_error_alone(run, tmp_path):
    """The notes on what a bare model's materials lack come after every check the command makes
    before its work: a missing map of the .mtl, or a bad output name, is the one line said."""
    model = write_offset_box(tmp_path / "speck.obj")
    model.write_text("mtllib paint.mtl\nusemtl paint\n" + model.read_text())
    model = model.name
    (tmp_path / "paint.mtl").write_text("newmtl paint\nKd 1 0 0\nmap_Kd gone.png\n")
    for arguments in [("render", model, "-o", "out.png"),
                      ("render", model, "--mode", "all", "-o", "out.png"),
                      ("animate", model, "--seconds", "0.1", "-o", "out.gif", "-q")]:
        result = run(*arguments, "--size", "32x24")
        assert result.exit_code == 1, result.output
        assert result.stderr == "Error: paint.mtl:3: cannot read 'gone.png': No such file or " \
                                "directory\n", result.stderr
    (tmp_path / "paint.mtl").write_text("newmtl paint\nKd 1 0 0\n")
    result = run("render", model, "--size", "32x24", "-o", "out.jpg")
    assert result.exit_code == 2 and "no Ks" not in result.stderr, result.stderr
    assert result.stderr.endswith("Error: Invalid value for '-o' / '--output': must end in .png, "
                                  "got 'out.jpg'\n")
    # Rendered, the same notes are said.
    result = run("render", model, "--size", "32x24", "-o", "out.png")
    assert result.exit_code == 0
    assert result.stderr == ("speck.obj: diffuse mode: no Ks or map_Ks or Ns or map_Ns in 'paint' "
                             "(paint.mtl:1)\nspeck.obj: normal map off: no norm or map_Bump in "
                             "'paint' (paint.mtl:1)\n"), result.stderr
