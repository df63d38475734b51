"""Helpers of the animation tests: running the CLI, reading frames and videos, test scenes."""

import os
import pty
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np
from click.testing import CliRunner
from PIL import Image

from rastercli.cli import main
from tests.helpers import write_obj

FPS = 30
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
normal_map = false
""")
    return scene



def run_on_a_terminal(args: list, cwd: Path, env: dict | None = None
                      ) -> tuple[subprocess.CompletedProcess, str]:
    """Run rastercli with stderr on a pseudo-terminal: its result, and what the terminal got.
    A cold compile can keep the terminal quiet for minutes on a busy machine."""
    leader, follower = pty.openpty()
    process = subprocess.Popen([BIN / "rastercli", *map(str, args)], cwd=cwd, env=env,
                               stdout=subprocess.PIPE, stderr=follower, text=True)
    os.close(follower)
    terminal = b""
    while True:
        ready, _, _ = select.select([leader], [], [], 900)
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

