"""One rule for every command's output: missing folders are created; a path that cannot be
written is refused before any work, naming what is in the way, as a usage error (exit 2)."""

import os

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
