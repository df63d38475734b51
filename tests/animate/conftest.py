"""Fixtures of the animation tests, shared by every module here: scenes compiled once, and
reference runs that several modules compare against."""

import json
import os
import signal
import subprocess
import time

import pytest

from rastercli import Renderer, load_scene
from tests.animate.support import BIN, box_scene, run_cli
from tests.helpers import REPO


@pytest.fixture(scope="session")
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


@pytest.fixture(scope="session")
def twelve_frames(scenes, tmp_path_factory):
    """The reference: 12 frames (0.4 s) of the small vehicle in one uninterrupted run."""
    folder = tmp_path_factory.mktemp("twelve") / "frames"
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.4", "-o", f"{folder}/")
    assert result.exit_code == 0, result.output
    return folder



@pytest.fixture(scope="session")
def long_run(scenes, tmp_path_factory):
    """An uninterrupted run of 240 frames at 96×72, long enough to be interrupted."""
    folder = tmp_path_factory.mktemp("long") / "frames"
    args = [scenes["vehicle"], "--seconds", "8", "--size", "96x72", "-o", f"{folder}/"]
    result = run_cli("animate", *args)
    assert result.exit_code == 0, result.output
    return args[:-1], folder



def _scheduler_address(info, deadline: float) -> str:
    """The scheduler's address from its scheduler file, once the file is whole: the scheduler
    creates the file before it writes it, and a read in between found it empty."""
    while True:
        try:
            return json.loads(info.read_text())["address"]
        except (OSError, ValueError, KeyError):
            if time.monotonic() > deadline:
                raise
        time.sleep(0.05)


@pytest.fixture(scope="session")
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
        address = _scheduler_address(info, deadline=time.monotonic() + 60)
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
        yield address, workers
    finally:
        for process in processes:
            if process.poll() is None:
                os.killpg(process.pid, signal.SIGKILL)
            process.wait()
        log.close()

