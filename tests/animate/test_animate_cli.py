"""The animate and encode commands: usage errors, and what a terminal shows."""

import os
import re

import numpy as np
import pytest

from rastercli import Renderer, load_scene
from tests.animate.support import files_of, run_cli, run_on_a_terminal, video_frames

@pytest.mark.parametrize("args, message", [
    (["--seconds", "-1"], "Invalid value for '--seconds': must be a number > 0, got -1"),
    (["--seconds", "0"], "Invalid value for '--seconds'"),
    (["--seconds", "nan"], "Invalid value for '--seconds'"),
    (["--seconds", "1", "--fps", "0"], "Invalid value for '--fps': must be a number > 0"),
    ([], "Missing option '--seconds'"),
    (["--seconds", "1", "--frames", "20:40"], "'--frames': END must be ≤ 30"),
    (["--seconds", "1", "--frames", "9:2"], "'--frames': START must be < END"),
    (["--seconds", "1", "-o", "out.avi"], "unknown extension '.avi'"),
    (["--seconds", "1", "-o", "a_file/out.mp4"], "'a_file' is a file, not a folder"),
    (["--seconds", "1", "-o", "a_file/frames/"], "'a_file' is a file, not a folder"),
    (["--seconds", "1", "-o", "a_file/new/x.gif"], "'a_file' is a file, not a folder"),
    (["--seconds", "1", "-o", "a_file"], "without an extension"),
    (["--seconds", "1", "--resume"], "'--resume': needs PNG frames"),
    (["--seconds", "1", "-o", "f/", "--crf", "20"], "'--crf': applies to MP4 and WebM output only"),
    (["--seconds", "1", "--crf", "60"], "'--crf'"),
    (["--seconds", "1", "--mode", "all"], "'--mode'"),
    (["--seconds", "1", "--scheduler", " "], "'--scheduler'"),
])
def test_bad_arguments_exit_2_before_any_work(scenes, tmp_path, args, message):
    (tmp_path / "a_file").write_text("")
    result = run_cli("animate", scenes["box"], *args, cwd=tmp_path)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert os.listdir(tmp_path) == ["a_file"]


@pytest.mark.parametrize("args, message", [
    (["missing/"], "does not exist"),
    (["frames/", "-o", "x.avi"], "must be a .mp4, .webm, .gif, .webp or .apng file"),
    (["frames/", "-o", "x.gif", "--crf", "20"], "'--crf': applies to MP4 and WebM output only"),
    (["frames/", "-o", "x.webm", "--crf", "64"], "'--crf': must be in 0…63 for .webm"),
    (["frames/", "--fps", "0"], "Invalid value for '--fps'"),
])
def test_encode_usage_errors(tmp_path, args, message):
    (tmp_path / "frames").mkdir()
    result = run_cli("encode", *args, cwd=tmp_path)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert os.listdir(tmp_path) == ["frames"]



def test_the_default_turntable_with_a_progress_bar(scenes, tmp_path):
    """The first use of animate: 6 s of the default scene, a 180-frame 640×480 H.264 MP4."""
    result, bar = run_on_a_terminal(["animate", "--seconds", "6"], tmp_path)
    assert result.returncode == 0, bar
    lines = bar.removesuffix("\r\n").split("\r")  # the terminal ends the line with \r\n
    assert len(lines) > 3 and "0/180 frames" in lines[1]
    assert re.search(r"\] 180/180 frames +\d+\.\d fps  00:00:00 left", lines[-1])
    # Mid-run, click's estimate of the time left is drawn.
    assert any(re.search(r"/180 frames +\d+\.\d fps  \d\d:\d\d:\d\d left", line)
               for line in lines[2:-1])
    assert result.stdout.startswith("wrote default.mp4 (180 frames, 640×480, combined, 30 fps) "
                                    "in ")
    meta, frames = video_frames(tmp_path / "default.mp4")
    assert len(frames) == 180 and meta["size"] == (640, 480)
    assert meta["codec"].startswith("h264") and meta["pix_fmt"].startswith("yuv420p")
    expected = Renderer(load_scene()).render(3.0).astype(int)
    assert np.abs(frames[90].astype(int) - expected).mean() < 3  # lossy, but the same picture


def test_the_progress_bar_counts_what_it_renders_and_quiet_hides_it(scenes, twelve_frames,
                                                                     tmp_path):
    out = tmp_path / "frames"
    out.mkdir()
    for name, data in files_of(twelve_frames).items():
        if name >= "frame_0009.png":
            (out / name).write_bytes(data)
    result, bar = run_on_a_terminal(["animate", scenes["vehicle"], "--seconds", "0.4",
                                     "--resume", "-o", out], tmp_path)
    assert result.returncode == 0, bar
    assert "3 kept, rendering [" in bar and "] 9/9 frames" in bar
    (out / "frame_0000.png").unlink()
    result, bar = run_on_a_terminal(["animate", scenes["vehicle"], "--seconds", "0.4",
                                     "--resume", "-q", "-o", out], tmp_path)
    assert result.returncode == 0 and "11 kept from before" in result.stdout
    assert bar == ""
