"""Frames carry what made them: --resume keeps only frames made the same way, encode refuses a
folder whose frames were made differently, and nothing ever mixes."""

import os

import numpy as np
import pytest
from PIL import Image

from rastercli import RastercliError, Renderer, load_scene
from rastercli.animate.cluster import render_png_chunk
from rastercli.provenance import making_digest, parse_frame_text, read_frame_text, scene_making
from rastercli.scene import override
from tests.animate.support import FPS, files_of, read, run_cli


def test_resume_with_another_mode_renders_every_frame_again(scenes, tmp_path):
    out = tmp_path / "fr"
    args = ["animate", scenes["vehicle"], "--seconds", "0.2", "--size", "160x120"]
    result = run_cli(*args, "-o", f"{out}/")
    assert result.exit_code == 0, result.output
    (out / "frame_0003.png").unlink()
    result = run_cli(*args, "--mode", "observed-area", "--resume", "-o", f"{out}/")
    assert result.exit_code == 0, result.output
    assert "kept from before" not in result.stdout and ", observed-area," in result.stdout
    renderer = Renderer(override(load_scene(scenes["vehicle"]), mode="observed-area",
                                 size=(160, 120)))
    for i in range(6):
        np.testing.assert_array_equal(read(out / f"frame_{i:04d}.png"), renderer.render(i / FPS))


def frame_making(path):
    """(digest, t) that a frame file records."""
    return parse_frame_text(read_frame_text(path))


def test_each_frame_records_its_making_and_time(scenes, tmp_path):
    result = run_cli("animate", scenes["box"], "--seconds", "0.1", "-o", f"{tmp_path}/f/")
    assert result.exit_code == 0, result.output
    digest = making_digest(scene_making(load_scene(scenes["box"])))
    assert [frame_making(tmp_path / "f" / f"frame_{i:04d}.png") for i in range(3)] == \
        [(digest, i / FPS) for i in range(3)]


def copy_scene(scenes, folder):
    """The box scene and its mesh in a folder of their own."""
    folder.mkdir()
    for name in ("box.toml", "box.obj"):
        (folder / name).write_bytes((scenes["box"].parent / name).read_bytes())
    return folder / "box.toml"


def test_resume_follows_the_content_of_files_not_their_names(scenes, tmp_path):
    scene = copy_scene(scenes, tmp_path / "a")
    out = f"{tmp_path}/f/"
    assert run_cli("animate", scene, "--seconds", "0.1", "-o", out).exit_code == 0
    moved = copy_scene(scenes, tmp_path / "b")  # the same bytes elsewhere: the same frames
    result = run_cli("animate", moved, "--seconds", "0.1", "--resume", "-o", out)
    assert result.exit_code == 0 and "3 kept from before" in result.stdout
    with open(moved.parent / "box.obj", "a") as mesh:  # other bytes: other frames, maybe
        mesh.write("# edited\n")
    result = run_cli("animate", moved, "--seconds", "0.1", "--resume", "-o", out)
    assert result.exit_code == 0 and "kept" not in result.stdout
    for option in (["--size", "32x24"], ["--fps", "20"], ["--samples", "4"], ["--no-rotate"]):
        result = run_cli("animate", moved, "--seconds", "0.1", *option, "--resume", "-o", out)
        assert result.exit_code == 0 and "kept" not in result.stdout, option


def test_a_worker_with_other_files_is_refused(scenes):
    scene = load_scene(scenes["box"])
    making = scene_making(scene)
    assert len(render_png_chunk(scene, making, [0.0])) == 1
    elsewhere = {**making, "scene": {**making["scene"], "vehicle": {
        **making["scene"]["vehicle"], "mesh": "sha256:" + "0" * 64}}}
    with pytest.raises(RastercliError, match="its scene.vehicle.mesh differs"):
        render_png_chunk(scene, elsewhere, [0.0])
    with pytest.raises(RastercliError, match="its rastercli differs"):
        render_png_chunk(scene, {**making, "rastercli": "0.0.1"}, [0.0])


def test_encode_refuses_frames_of_two_makings(scenes, twelve_frames, tmp_path):
    out = tmp_path / "frames"
    out.mkdir()
    for name, data in files_of(twelve_frames).items():
        (out / name).write_bytes(data)
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "--frames", "7:8",
                     "--mode", "observed-area", "-o", out)
    assert result.exit_code == 0, result.output
    result = run_cli("encode", out, "-o", tmp_path / "x.mp4")
    assert result.exit_code == 1
    assert result.output == ("Error: frame_0007.png was made differently from frame_0000.png "
                             "(another scene, option, frame rate or rastercli version): frames "
                             "of one making only\n")
    assert sorted(os.listdir(tmp_path)) == ["frames"]


def test_encode_refuses_frames_of_two_frame_rates(scenes, tmp_path):
    out = f"{tmp_path}/f/"
    assert run_cli("animate", scenes["box"], "--seconds", "0.1", "-o", out).exit_code == 0
    assert run_cli("animate", scenes["box"], "--seconds", "1", "--fps", "24", "--frames", "3:5",
                   "-o", out).exit_code == 0
    result = run_cli("encode", out, "-o", tmp_path / "x.gif")
    assert result.exit_code == 1 and "frame_0003.png was made differently" in result.output


def test_encode_plays_frames_at_the_rate_they_record(scenes, tmp_path):
    out = f"{tmp_path}/f/"
    assert run_cli("animate", scenes["box"], "--seconds", "0.2", "--fps", "20",
                   "-o", out).exit_code == 0
    result = run_cli("encode", out, "-o", tmp_path / "x.mp4")
    assert result.exit_code == 0 and "(4 frames, 64×48, 20 fps)" in result.stdout
    result = run_cli("encode", out, "--fps", "10", "-o", tmp_path / "y.mp4")
    assert result.exit_code == 0 and "(4 frames, 64×48, 10 fps)" in result.stdout


def test_encode_takes_frames_without_provenance_but_not_a_mixture(twelve_frames, tmp_path):
    """PNG files of the user's own (no provenance) join at --fps; one such file among frames
    that record their making is refused."""
    theirs = tmp_path / "theirs"
    theirs.mkdir()
    for name in files_of(twelve_frames):
        Image.open(twelve_frames / name).save(theirs / name)  # Pillow writes no tEXt chunk
    result = run_cli("encode", theirs, "-o", tmp_path / "theirs.mp4")
    assert result.exit_code == 0 and "(12 frames, 64×48, 30 fps)" in result.stdout
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    for name, data in files_of(twelve_frames).items():
        (mixed / name).write_bytes(data)
    (mixed / "frame_0005.png").write_bytes((theirs / "frame_0005.png").read_bytes())
    result = run_cli("encode", mixed, "-o", tmp_path / "mixed.mp4")
    assert result.exit_code == 1
    assert "frame_0005.png was made differently from frame_0000.png" in result.output


def test_the_making_follows_the_mtl_and_the_maps_it_names(tmp_path):
    """A frame of an OBJ with materials is made by its .mtl and by every map that names: an
    edited map or .mtl makes other frames, the same bytes elsewhere the same ones."""
    import shutil

    from tests.helpers import REPO

    def making_of(folder):
        (folder / "boxes.toml").write_text('[vehicle]\nmesh = "boxes.obj"\n')
        return making_digest(scene_making(load_scene(folder / "boxes.toml")))

    first = tmp_path / "a"
    shutil.copytree(REPO / "scenes" / "models" / "boxes", first)
    digest = making_of(first)
    second = tmp_path / "b"
    shutil.copytree(first, second)
    assert making_of(second) == digest
    with open(second / "blue.png", "ab") as image:
        image.write(b"\0")
    assert making_of(second) != digest
    shutil.copy(first / "blue.png", second / "blue.png")
    (second / "boxes.mtl").write_text((first / "boxes.mtl").read_text().replace("Ns 50", "Ns 51"))
    assert making_of(second) != digest
