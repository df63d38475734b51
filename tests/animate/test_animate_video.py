"""Videos: whole files with every frame, `encode` joins frames into the same video."""

import os

import numpy as np
import pytest

from rastercli import Renderer, load_scene
from rastercli.animate import VideoFile, animate, plan_frames
from rastercli.animate.writers.video import VIDEO_FORMATS
from rastercli.output import temporary_file
from rastercli.scene import override
from tests.animate.support import FPS, files_of, run_cli, video_frames

def test_mp4_holds_every_frame_padded_to_even(scenes, tmp_path):
    result = run_cli("animate", scenes["box"], "--seconds", "0.3", "--size", "65x49",
                     "-o", tmp_path / "box.mp4")
    assert result.exit_code == 0, result.output
    assert os.listdir(tmp_path) == ["box.mp4"]
    meta, frames = video_frames(tmp_path / "box.mp4")
    assert len(frames) == 9
    assert meta["size"] == (66, 50) and meta["codec"].startswith("h264")
    assert meta["pix_fmt"].startswith("yuv420p") and meta["fps"] == FPS
    scene = override(load_scene(scenes["box"]), size=(65, 49))
    expected = Renderer(scene).render(8 / FPS).astype(int)
    last = frames[8].astype(int)
    assert np.abs(last[:49, :65] - expected).mean() < 3  # lossy, but the same picture
    assert np.abs(last[:49, 65] - expected[:, 64]).mean() < 6  # padding repeats the edge


def test_encode_joins_frames_into_the_same_video(scenes, twelve_frames, tmp_path):
    result = run_cli("encode", twelve_frames, "-o", tmp_path / "joined.mp4", "--crf", "23")
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith(f"wrote {tmp_path}/joined.mp4 (12 frames, 64×48, 30 fps)")
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "--crf", "23",
                     "-o", tmp_path / "direct.mp4")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "joined.mp4").read_bytes() == (tmp_path / "direct.mp4").read_bytes()
    meta, frames = video_frames(tmp_path / "joined.mp4")
    assert len(frames) == 12 and meta["size"] == (64, 48)


def test_encode_refuses_a_gap(twelve_frames, tmp_path):
    frames = tmp_path / "frames"
    frames.mkdir()
    for name, data in files_of(twelve_frames).items():
        if name != "frame_0004.png":
            (frames / name).write_bytes(data)
    result = run_cli("encode", frames, "-o", tmp_path / "x.mp4")
    assert result.exit_code == 1
    assert "lacks frame_0004.png" in result.output
    assert sorted(os.listdir(tmp_path)) == ["frames"]


@pytest.mark.parametrize("suffix", VIDEO_FORMATS)
def test_a_failed_run_keeps_the_earlier_video(scenes, tmp_path, suffix):
    video = tmp_path / f"turn{suffix}"
    result = run_cli("animate", scenes["box"], "--seconds", "0.2", "-o", video)
    assert result.exit_code == 0, result.output
    before = video.read_bytes()
    stale, fd = temporary_file(video)[::-1]  # as a SIGKILLed run leaves it
    os.close(fd)
    scene = load_scene(scenes["box"])

    def interrupt_at_frame_3(frame):
        if frame == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        animate(scene, plan_frames(1, FPS), VideoFile(video), on_frame=interrupt_at_frame_3)
    assert os.listdir(tmp_path) == [video.name] and video.read_bytes() == before
    assert not stale.exists()


def test_a_stepped_range_plays_at_the_real_speed(scenes, tmp_path):
    """Every 3rd frame of a 30 fps sequence plays at 10 fps, from animate and from encode of
    the frames animate wrote: the same video."""
    result = run_cli("animate", scenes["box"], "--seconds", "0.4", "--frames", "0:12:3",
                     "-o", tmp_path / "direct.mp4")
    assert result.exit_code == 0, result.output
    assert "(4 frames, 64×48, observed-area, 30 fps, plays at 10 fps)" in result.stdout
    meta, frames = video_frames(tmp_path / "direct.mp4")
    assert len(frames) == 4 and meta["fps"] == 10
    result = run_cli("animate", scenes["box"], "--seconds", "0.4", "--frames", "0:12:3",
                     "-o", f"{tmp_path}/frames/")
    assert result.exit_code == 0, result.output
    result = run_cli("encode", tmp_path / "frames", "-o", tmp_path / "joined.mp4")
    assert result.exit_code == 0, result.output
    assert "(4 frames, 64×48, 10 fps)" in result.stdout
    assert (tmp_path / "joined.mp4").read_bytes() == (tmp_path / "direct.mp4").read_bytes()
    (tmp_path / "frames" / "frame_0006.png").unlink()
    result = run_cli("encode", tmp_path / "frames", "-o", tmp_path / "gap.mp4")
    assert result.exit_code == 1 and "lacks frame_0006.png" in result.output
