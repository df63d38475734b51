"""Frame plans and output names."""

from pathlib import Path

import pytest

from rastercli.animate import FrameFiles, VideoFile, parse_output, plan_frames

@pytest.mark.parametrize("seconds, fps, frames, expected", [
    (6, 30, None, range(0, 180)),
    (0.1, 30, None, range(0, 3)),
    (1, 24, "0:5", range(0, 5)),
    (1, 24, "5:24", range(5, 24)),
    (1, 24, "3:", range(3, 24)),
    (1, 24, ":4", range(0, 4)),
    (1, 24, "1:24:5", range(1, 24, 5)),
])
def test_the_frame_plan(seconds, fps, frames, expected):
    plan = plan_frames(seconds, fps, frames)
    assert plan.frames == expected
    assert plan.total == round(seconds * fps)
    assert plan.seconds_of(7) == 7 / fps


@pytest.mark.parametrize("seconds, fps, frames, message", [
    (-1, 30, None, "--seconds must be a number > 0"),
    (6, 0, None, "--fps must be a number > 0"),
    (0.01, 30, None, "less than one frame"),
    (1, 30, "0:31", "END must be ≤ 30"),
    (1, 30, "7:3", "START must be < END"),
    (1, 30, "30:", "START must be < END"),
    (1, 30, "0:10:0", "STEP must be ≥ 1"),
    (1, 30, "-1:5", "must look like START:END"),
    (1, 30, "five", "must look like START:END"),
])
def test_bad_plans_say_why(seconds, fps, frames, message):
    with pytest.raises(ValueError, match=message):
        plan_frames(seconds, fps, frames)


def test_output_names(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # "out" names a folder wherever one exists (make demo's out/)
    assert parse_output(None, "default") == VideoFile(Path("default.mp4"))
    assert parse_output("a/b.MP4", "x") == VideoFile(Path("a/b.MP4"))
    folder = parse_output(f"{tmp_path}/new/", "x")
    assert folder.path_of(7) == tmp_path / "new" / "frame_0007.png"
    assert parse_output(str(tmp_path), "x").path_of(12345) == tmp_path / "frame_12345.png"
    assert parse_output("r/car_###.png", "x").path_of(5) == Path("r/car_005.png")
    assert parse_output("r/car.{frame:05d}.png", "x").path_of(5) == Path("r/car.00005.png")
    assert parse_output("r/{frame}.png", "x").path_of(5) == Path("r/5.png")
    for bad, message in [("out.avi", "unknown extension '.avi'"), ("out", "without an extension"),
                         ("r/####.jpg", "must end in .png"), ("r/##_##.png", "one run of #"),
                         ("r/{frame:4d}.png", "one {frame}"), ("r/{x}.png", "unknown extension"),
                         ("r/{frame}{frame}.png", "one {frame}"),
                         ("####/a.png", "goes in the file name")]:
        with pytest.raises(ValueError, match=message.replace("{", r"\{").replace("(", r"\(")):
            parse_output(bad, "x")


def test_frame_files_are_found_by_their_exact_names(tmp_path):
    files = FrameFiles(tmp_path, "car_", 3, ".png")
    for name in ("car_000.png", "car_001.png", "car_1000.png", "car_02.png", "car_003.png.tmp",
                 "bus_004.png"):
        (tmp_path / name).write_bytes(b"")
    assert list(files.existing()) == [0, 1, 1000]
