"""`rastercli animate` and `encode`: frames equal to single renders, ranges that partition a
sequence, resumable after SIGINT and SIGKILL, whole MP4s, usage errors, and Dask workers."""

import json
import os
import pty
import re
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.animate import FrameFiles, VideoFile, animate, parse_output, plan_frames
from rastercli.cli import main
from rastercli.output import temporary_file
from rastercli.scene import override
from tests.conftest import REPO, write_obj

FPS = 30
SMALL = "64x48"
BIN = Path(sys.executable).parent


def run_cli(*args, cwd: Path | None = None):
    old = Path.cwd()
    if cwd is not None:
        os.chdir(cwd)
    try:
        return CliRunner().invoke(main, [str(a) for a in args])
    finally:
        os.chdir(old)


def read(path):
    return np.asarray(Image.open(path).convert("RGB"))


def files_of(folder: Path) -> dict[str, bytes]:
    """Every entry of a folder, hidden ones included, with its bytes."""
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def video_frames(path: Path) -> tuple[dict, list[np.ndarray]]:
    reader = imageio_ffmpeg.read_frames(str(path))
    meta = next(reader)
    width, height = meta["size"]
    return meta, [np.frombuffer(f, np.uint8).reshape(height, width, 3) for f in reader]


def box_scene(folder: Path) -> Path:
    """A turning box seen from above, as a scene file (no textures: observed-area shading)."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    positions, normals, triangles = [], [], []
    for face in faces:
        quad = corners[list(face)]
        normal = quad.mean(axis=0)
        base = len(positions)
        positions += quad.tolist()
        normals += [normal.tolist()] * 4
        triangles += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    write_obj(folder / "box.obj", positions, triangles, normals=normals)
    scene = folder / "box.toml"
    scene.write_text("""version = 1
[render]
width = 64
height = 48
cull = "none"
[camera]
position = [0.0, 2.5, 0.0]
target = [0.0, 0.0, 5.0]
fov = 50.0
[vehicle]
mesh = "box.obj"
position = [0.0, 0.0, 5.0]
yaw = 0.4
rotation_speed = 1.3
[shading]
mode = "observed-area"
""")
    return scene


@pytest.fixture(scope="module")
def scenes(tmp_path_factory):
    """Scene files by name: the default vehicle at 64×48 and a box, both compiled for once."""
    folder = tmp_path_factory.mktemp("scenes")
    default = folder / "default.toml"
    text = (REPO / "rastercli" / "data" / "default.toml").read_text()
    data_dir = (REPO / "rastercli" / "data").as_posix()
    text = text.replace('mesh = "vehicle.obj"', f'mesh = "{data_dir}/vehicle.obj"')
    for kind in ("diffuse", "normal", "specular", "gloss"):
        text = text.replace(f'"vehicle_{kind}.png"', f'"{data_dir}/vehicle_{kind}.png"')
    default.write_text(text.replace("width = 640", "width = 64").replace("height = 480",
                                                                        "height = 48"))
    paths = {"vehicle": default, "box": box_scene(folder)}
    for path in paths.values():
        Renderer(load_scene(path)).render(0.0)  # one compile, cached on disk for subprocesses
    return paths


@pytest.fixture(scope="module")
def twelve_frames(scenes, tmp_path_factory):
    """The reference: 12 frames (0.4 s) of the small vehicle in one uninterrupted run."""
    folder = tmp_path_factory.mktemp("twelve") / "frames"
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "-o", f"{folder}/")
    assert result.exit_code == 0, result.output
    return folder


# --- Frame plans and output names -----------------------------------------------------------------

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


# --- PNG frames ---------------------------------------------------------------------------------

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


# --- Interrupted runs ---------------------------------------------------------------------------

def start_and_pause_midway(args: list, folder: Path, total: int) -> subprocess.Popen:
    """Start `rastercli animate` and freeze it (SIGSTOP) once a few of its frames exist."""
    process = subprocess.Popen([BIN / "rastercli", "animate", *map(str, args)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if folder.is_dir() and len(list(folder.glob("frame_*.png"))) >= 3:
            process.send_signal(signal.SIGSTOP)
            break
        time.sleep(0.002)
    done = len(list(folder.glob("frame_*.png")))
    assert process.poll() is None and done < total, f"the run ended first ({done} frames)"
    return process


@pytest.fixture(scope="module")
def long_run(scenes, tmp_path_factory):
    """An uninterrupted run of 240 frames at 96×72, long enough to be interrupted."""
    folder = tmp_path_factory.mktemp("long") / "frames"
    args = [scenes["vehicle"], "--seconds", "8", "--size", "96x72", "-o", f"{folder}/"]
    result = run_cli("animate", *args)
    assert result.exit_code == 0, result.output
    return args[:-1], folder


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
        assert "interrupted: " in stderr and "run again with --resume" in stderr
        names = os.listdir(out)
        assert all(name.startswith("frame_") for name in names), names  # no temporaries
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


# --- MP4 ----------------------------------------------------------------------------------------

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


def test_a_failed_run_keeps_the_earlier_video(scenes, tmp_path):
    video = tmp_path / "turn.mp4"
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
    assert os.listdir(tmp_path) == ["turn.mp4"] and video.read_bytes() == before
    assert not stale.exists()


# --- Usage errors -------------------------------------------------------------------------------

@pytest.mark.parametrize("args, message", [
    (["--seconds", "-1"], "Invalid value for '--seconds': must be a number > 0, got -1"),
    (["--seconds", "0"], "Invalid value for '--seconds'"),
    (["--seconds", "nan"], "Invalid value for '--seconds'"),
    (["--seconds", "1", "--fps", "0"], "Invalid value for '--fps': must be a number > 0"),
    ([], "Missing option '--seconds'"),
    (["--seconds", "1", "--frames", "20:40"], "'--frames': END must be ≤ 30"),
    (["--seconds", "1", "--frames", "9:2"], "'--frames': START must be < END"),
    (["--seconds", "1", "-o", "out.avi"], "unknown extension '.avi'"),
    (["--seconds", "1", "-o", "a_file/out.mp4"], "folder 'a_file' does not exist"),
    (["--seconds", "1", "-o", "a_file/frames/"], "'a_file' is not a folder"),
    (["--seconds", "1", "-o", "a_file"], "without an extension"),
    (["--seconds", "1", "--resume"], "'--resume': needs PNG frames"),
    (["--seconds", "1", "-o", "f/", "--crf", "20"], "'--crf': applies to MP4 output only"),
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
    (["frames/", "-o", "x.avi"], "must end in .mp4"),
    (["frames/", "--fps", "0"], "Invalid value for '--fps'"),
])
def test_encode_usage_errors(tmp_path, args, message):
    (tmp_path / "frames").mkdir()
    result = run_cli("encode", *args, cwd=tmp_path)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert os.listdir(tmp_path) == ["frames"]


# --- On a terminal ------------------------------------------------------------------------------

def run_on_a_terminal(args: list, cwd: Path) -> tuple[subprocess.CompletedProcess, str]:
    """Run rastercli with stderr on a pseudo-terminal: its result, and what the terminal got."""
    leader, follower = pty.openpty()
    process = subprocess.Popen([BIN / "rastercli", *map(str, args)], cwd=cwd,
                               stdout=subprocess.PIPE, stderr=follower, text=True)
    os.close(follower)
    terminal = b""
    while True:
        ready, _, _ = select.select([leader], [], [], 120)
        try:
            chunk = os.read(leader, 4096) if ready else b""
        except OSError:  # EIO: the other end is closed
            chunk = b""
        if not chunk:
            break
        terminal += chunk
    os.close(leader)
    stdout = process.communicate(timeout=60)[0]
    return subprocess.CompletedProcess(args, process.returncode, stdout), terminal.decode()


def test_the_default_turntable_with_a_progress_bar(scenes, tmp_path):
    """The issue's first case: 6 s of the default scene, a 180-frame 640×480 H.264 MP4."""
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


# --- Dask ---------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster(scenes, tmp_path_factory):
    """A scheduler and two single-threaded `dask worker` processes on 127.0.0.1."""
    distributed = pytest.importorskip("distributed")
    folder = tmp_path_factory.mktemp("dask")
    info = folder / "scheduler.json"
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    log = open(folder / "dask.log", "w")
    common = dict(cwd=folder, env=env, stdout=subprocess.DEVNULL, stderr=log,
                  start_new_session=True)
    processes = [subprocess.Popen([BIN / "dask", "scheduler", "--host", "127.0.0.1",
                                   "--port", "0", "--no-dashboard", "--scheduler-file", info],
                                  **common)]
    workers = {}
    for name in ("w0", "w1"):
        workers[name] = subprocess.Popen(
            [BIN / "dask", "worker", "--scheduler-file", info, "--name", name, "--nthreads", "1",
             "--host", "127.0.0.1", "--no-dashboard", "--local-directory", folder], **common)
        processes.append(workers[name])
    try:
        deadline = time.monotonic() + 60
        while not info.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        address = json.loads(info.read_text())["address"]
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for process in processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        log.close()


def test_dask_workers_make_the_same_frames(scenes, cluster, twelve_frames, tmp_path):
    address, _ = cluster
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "--scheduler", address,
                     "-o", f"{tmp_path}/frames/")
    assert result.exit_code == 0, result.output
    assert result.stdout.rstrip().endswith(f"on {address}")
    assert files_of(tmp_path / "frames") == files_of(twelve_frames)


def test_a_lost_worker_loses_no_frames(scenes, cluster, long_run, tmp_path):
    """SIGKILL a worker that is rendering, once the first frames are in: all frames arrive."""
    import distributed

    address, workers = cluster
    args, reference = long_run
    scene = override(load_scene(scenes["vehicle"]), size=(96, 72))
    killed = []
    with distributed.Client(address) as observer:

        def kill_a_busy_worker(frame):
            if killed:
                return
            busy = [observer.scheduler_info()["workers"][worker]["name"]
                    for worker, keys in observer.processing().items() if keys]
            if busy:
                os.killpg(workers[busy[0]].pid, signal.SIGKILL)
                killed.append((busy[0], frame))

        out = FrameFiles(tmp_path, "frame_", 4, ".png")
        result = animate(scene, plan_frames(8, FPS), out, scheduler=address,
                         on_frame=kill_a_busy_worker)
    assert killed and killed[0][1] < 120, killed
    assert workers[killed[0][0]].wait(timeout=10) is not None
    assert result.rendered == 240
    assert files_of(tmp_path) == files_of(reference)


def test_fast_png_holds_the_same_pixels(tmp_path):
    from rastercli.output import encode_png_fast

    rng = np.random.default_rng(3)
    for height, width in [(1, 1), (2, 3), (49, 65)]:
        image = rng.integers(0, 256, (height, width, 3), dtype=np.uint8)
        image[height // 2:] = image[0]  # rows equal to those above: Up-filtered zeros
        path = tmp_path / f"{width}x{height}.png"
        path.write_bytes(encode_png_fast(image))
        np.testing.assert_array_equal(read(path), image)


def test_frame_files_get_the_usual_permissions(scenes, tmp_path):
    result = run_cli("animate", scenes["box"], "--seconds", "0.1", "-o", f"{tmp_path}/f/")
    assert result.exit_code == 0, result.output
    umask = os.umask(0o022)
    os.umask(umask)
    for path in (tmp_path / "f").iterdir():
        assert path.stat().st_mode & 0o777 == 0o666 & ~umask
