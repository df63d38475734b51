"""PNG frames: equal to single renders, ranges that partition a sequence, resumable after
SIGINT and SIGKILL, whole files with the usual permissions."""

import os
import signal
import subprocess

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.output import temporary_file
from rastercli.scene import override
from tests.animate.support import BIN, FPS, files_of, read, run_cli, start_and_pause_midway

@pytest.mark.parametrize("name", ["vehicle", "box"])
def test_png_frames_are_single_renders(scenes, tmp_path, name):
    result = run_cli("animate", scenes[name], "--seconds", "0.2", "-o", f"{tmp_path}/frames/")
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith(f"wrote {tmp_path}/frames/frame_####.png (6 frames, 64×48")
    renderer = Renderer(load_scene(scenes[name]))
    assert sorted(os.listdir(tmp_path / "frames")) == [f"frame_{i:04d}.png" for i in range(6)]
    for i in range(6):
        frame = read(tmp_path / "frames" / f"frame_{i:04d}.png")
        np.testing.assert_array_equal(frame, renderer.render(i / FPS))
        if i in (0, 5):
            single = tmp_path / f"single_{i}.png"
            result = run_cli("render", scenes[name], "--time", repr(i / FPS), "-o", single)
            assert result.exit_code == 0, result.output
            # Byte-identical files, not only pixels: both commands encode alike.
            assert single.read_bytes() == (tmp_path / "frames" / f"frame_{i:04d}.png").read_bytes()
    assert not np.array_equal(read(tmp_path / "frames" / "frame_0000.png"),
                              read(tmp_path / "frames" / "frame_0005.png"))


def test_overrides_and_patterns(scenes, tmp_path):
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.1", "--fps", "20",
                     "--mode", "diffuse", "--no-normal-map", "--size", "40x30",
                     "-o", f"{tmp_path}/renders/car.{{frame:03d}}.png")
    assert result.exit_code == 0, result.output
    scene = override(load_scene(scenes["vehicle"]), mode="diffuse", normal_map=False,
                     size=(40, 30))
    names = sorted(os.listdir(tmp_path / "renders"))
    assert names == ["car.000.png", "car.001.png"]
    np.testing.assert_array_equal(read(tmp_path / "renders" / names[1]),
                                  Renderer(scene).render(1 / 20))


def test_ranges_partition_a_sequence(scenes, twelve_frames, tmp_path):
    out = tmp_path / "frames"
    out.mkdir()
    # A killed run's temporary of a frame in range goes; one of another machine's range stays.
    mine, fd = temporary_file(out / "frame_0003.png")[::-1]
    os.close(fd)
    theirs, fd = temporary_file(out / "frame_0011.png")[::-1]
    os.close(fd)
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "--frames", "0:5",
                     "-o", out)
    assert result.exit_code == 0, result.output
    assert not mine.exists() and theirs.exists()
    theirs.unlink()
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "--frames", "5:12",
                     "-o", out)
    assert result.exit_code == 0, result.output
    assert files_of(out) == files_of(twelve_frames)
    # Interleaved steps make the same files too.
    stepped = tmp_path / "stepped"
    for frames in ("0:12:2", "1:12:2"):
        result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "--frames", frames,
                         "-o", f"{stepped}/")
        assert result.exit_code == 0, result.output
    assert files_of(stepped) == files_of(twelve_frames)


def test_resume_keeps_good_frames_and_redoes_the_rest(scenes, twelve_frames, tmp_path):
    out = tmp_path / "frames"
    out.mkdir()
    for name, data in files_of(twelve_frames).items():
        (out / name).write_bytes(data)
    good = out / "frame_0000.png"
    good_inode = good.stat().st_ino
    (out / "frame_0002.png").write_bytes((twelve_frames / "frame_0002.png").read_bytes()[:300])
    Image.new("RGB", (10, 10)).save(out / "frame_0003.png")
    (out / "frame_0004.png").unlink()
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "--resume", "-o", out)
    assert result.exit_code == 0, result.output
    assert "(12 frames, 9 kept from before" in result.stdout
    assert files_of(out) == files_of(twelve_frames)
    assert good.stat().st_ino == good_inode  # kept, not written again



@pytest.mark.parametrize("how", ["SIGINT", "SIGKILL"])
def test_a_killed_run_resumes_to_the_same_files(long_run, tmp_path, how):
    args, reference = long_run
    out = tmp_path / "frames"
    process = start_and_pause_midway([*args, f"{out}/"], out, 240)
    if how == "SIGINT":
        process.send_signal(signal.SIGINT)
        process.send_signal(signal.SIGCONT)
        _, stderr = process.communicate(timeout=60)
        assert process.returncode == 130, stderr
        names = os.listdir(out)
        assert all(name.startswith("frame_") for name in names), names  # no temporaries
        # The frames being written when Ctrl-C came are finished, and counted.
        assert f"interrupted: {len(names)} of 240 frames are in {out}/frame_####.png; run " \
               f"again with --resume to finish" in stderr
        for name in names:
            assert (out / name).read_bytes() == (reference / name).read_bytes()
    else:
        process.kill()
        process.communicate(timeout=60)
        # What a kill in the middle of a write leaves behind.
        fd, _ = temporary_file(out / "frame_0239.png")
        os.write(fd, b"\x89PNG half")
        os.close(fd)
    partial = len(list(out.glob("frame_*.png")))
    result = subprocess.run([BIN / "rastercli", "animate", *args, f"{out}/", "--resume"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    assert f"{partial} kept from before" in result.stdout
    assert result.stderr == ""  # no progress bar without a terminal
    assert files_of(out) == files_of(reference)



@pytest.mark.parametrize("deflater", ["isal", "zlib"])
def test_fast_png_holds_the_same_pixels(tmp_path, monkeypatch, deflater):
    """The same pixels, RGB and RGBA, whether ISA-L or zlib (where ISA-L is missing) deflates."""
    import zlib

    from rastercli import output

    if deflater == "zlib":
        monkeypatch.setattr(output, "_deflate", zlib)
    rng = np.random.default_rng(3)
    for height, width, channels in [(1, 1, 3), (2, 3, 4), (49, 65, 3), (480, 640, 4)]:
        image = rng.integers(0, 256, (height, width, channels), dtype=np.uint8)
        image[height // 2:] = image[0]  # rows equal to those above: Up-filtered zeros
        path = tmp_path / f"{width}x{height}x{channels}.png"
        path.write_bytes(output.encode_png_fast(image, {"Comment": "frame 1"}))
        with Image.open(path) as decoded:
            assert decoded.text == {"Comment": "frame 1"}
            np.testing.assert_array_equal(np.asarray(decoded), image)


def test_frames_are_deflated_by_isal():
    """ISA-L is a dependency: its absence must not go unnoticed as slower frames."""
    from rastercli import output

    assert output._deflate.__name__ == "isal.isal_zlib"


def test_frame_files_get_the_usual_permissions(scenes, tmp_path):
    result = run_cli("animate", scenes["box"], "--seconds", "0.1", "-o", f"{tmp_path}/f/")
    assert result.exit_code == 0, result.output
    umask = os.umask(0o022)
    os.umask(umask)
    for path in (tmp_path / "f").iterdir():
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask
