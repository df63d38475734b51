"""One rule for every command's output: missing folders are created; a path that cannot be
written is refused before any work, naming what is in the way, as a usage error (exit 2)."""

import os
import subprocess

import imageio_ffmpeg
import pytest

from tests.animate.support import run_cli

COMMANDS = {
    "render": lambda scene, out: ["render", scene, "-o", out],
    "animate": lambda scene, out: ["animate", scene, "--seconds", "0.1", "-o", out],
    "encode": lambda frames, out: ["encode", frames, "-o", out],
}


def arguments(command, scenes, twelve_frames, out):
    return COMMANDS[command](twelve_frames if command == "encode" else scenes["box"], out)


@pytest.mark.parametrize("command, name", [
    ("render", "x.png"), ("animate", "x.mp4"), ("animate", "x.gif"), ("animate", "f_####.png"),
    ("animate", "frames/"), ("encode", "x.mp4"), ("encode", "x.webp"),
])
def test_missing_folders_are_created(scenes, twelve_frames, tmp_path, command, name):
    out = f"{tmp_path}/new/deeper/{name}"
    result = run_cli(*arguments(command, scenes, twelve_frames, out))
    assert result.exit_code == 0, result.output
    written = os.listdir(tmp_path / "new" / "deeper")
    if "#" in name:
        assert "f_0000.png" in written
    elif name == "frames/":
        assert written == ["frames"]
    else:
        assert written == [name]


@pytest.mark.parametrize("command, name", [
    ("render", "x.png"), ("animate", "x.mp4"), ("animate", "x.webm"), ("animate", "f_####.png"),
    ("animate", "frames/"), ("encode", "x.mp4"), ("encode", "x.apng"),
])
@pytest.mark.parametrize("where", ["afile/", "afile/sub/"])
def test_a_file_in_the_way_is_named_and_exits_2(scenes, twelve_frames, tmp_path, command, name,
                                                 where):
    (tmp_path / "afile").write_text("mine")
    result = run_cli(*arguments(command, scenes, twelve_frames, f"{tmp_path}/{where}{name}"))
    assert result.exit_code == 2, result.output
    assert "Invalid value for '-o' / '--output'" in result.output
    assert f"'{tmp_path}/afile' is a file, not a folder" in result.output
    assert os.listdir(tmp_path) == ["afile"] and (tmp_path / "afile").read_text() == "mine"


@pytest.mark.parametrize("command", ["render", "animate", "encode"])
def test_a_folder_where_the_file_goes_exits_2(scenes, twelve_frames, tmp_path, command):
    suffix = ".png" if command == "render" else ".mp4"
    (tmp_path / f"x{suffix}").mkdir()
    result = run_cli(*arguments(command, scenes, twelve_frames, tmp_path / f"x{suffix}"))
    if command == "animate":  # an existing folder is where animate writes frames
        assert result.exit_code == 0, result.output
        assert os.listdir(tmp_path / f"x{suffix}")
        return
    assert result.exit_code == 2, result.output
    assert "it is a folder" in result.output


# --- The default output name: <scene name>.mp4 (animate), <folder name>.mp4 (encode) -----------

def default_run(command, scenes, twelve_frames, cwd, *args):
    """The command run in cwd (with no -o unless args say), and the file it writes there by
    default."""
    source = ["animate", scenes["box"], "--seconds", "0.1"] if command == "animate" else [
        "encode", twelve_frames]
    return run_cli(*source, *args, cwd=cwd), cwd / default_name(command, twelve_frames)


def default_name(command, twelve_frames):
    return "box.mp4" if command == "animate" else f"{twelve_frames.name}.mp4"


def foreign_mp4(path):
    """A real MP4 that rastercli did not make: ffmpeg's own, with a comment of its own."""
    subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-f", "lavfi", "-i",
                    "color=c=red:s=32x32:d=0.2", "-metadata", "comment=holiday", "-c:v",
                    "libx264", str(path)], check=True)


@pytest.mark.parametrize("command", ["animate", "encode"])
@pytest.mark.parametrize("theirs", ["text", "video"])
def test_the_default_name_never_replaces_a_file_rastercli_did_not_make(
        scenes, twelve_frames, tmp_path, command, theirs):
    out = tmp_path / default_name(command, twelve_frames)
    if theirs == "text":
        out.write_text("mine")
    else:
        foreign_mp4(out)
    before = out.read_bytes()
    result = default_run(command, scenes, twelve_frames, tmp_path)[0]
    assert result.exit_code == 2, result.output
    assert (f"Invalid value for '-o' / '--output': '{out.name}' exists, and rastercli did not "
            f"make it: pass -o {out.stem}_render.mp4 to write elsewhere, or -o {out.name} to "
            f"replace it") in result.output
    assert os.listdir(tmp_path) == [out.name] and out.read_bytes() == before
    result = default_run(command, scenes, twelve_frames, tmp_path, "-o", out.name)[0]
    assert result.exit_code == 0, result.output  # an explicit -o replaces it
    assert out.read_bytes() != before


@pytest.mark.parametrize("command", ["animate", "encode"])
def test_the_default_name_replaces_the_video_rastercli_made_there(scenes, twelve_frames,
                                                                  tmp_path, command):
    result, out = default_run(command, scenes, twelve_frames, tmp_path)
    assert result.exit_code == 0, result.output
    first = out.read_bytes()
    result = default_run(command, scenes, twelve_frames, tmp_path)[0]
    assert result.exit_code == 0, result.output
    assert os.listdir(tmp_path) == [out.name] and out.read_bytes() == first
