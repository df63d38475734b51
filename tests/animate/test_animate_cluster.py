"""Dask workers: the same frames as a local run, none lost with a worker."""

import os
import re
import signal

import pytest

from rastercli import Renderer, RastercliError, load_scene
from rastercli.animate import FrameFiles, animate, plan_frames
from rastercli.scene import override
from tests.animate.support import FPS, files_of, run_cli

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


@pytest.fixture(scope="module")
def local_cluster():
    """A LocalCluster of one single-threaded worker process."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster:
        yield cluster.scheduler_address


@pytest.mark.parametrize("broken", ["mesh", "map"])
def test_a_worker_that_meets_a_bad_file_reports_it_in_one_line(scenes, local_cluster, tmp_path,
                                                                monkeypatch, broken):
    """The worker is the first to read the file (as when workers see other files than the
    client at the same paths): its error reaches the user as one line, exit 1."""
    text = scenes["vehicle"].read_text()
    if broken == "mesh":
        (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nf 1 2 3\n")
        text = re.sub(r'mesh = ".*"', f'mesh = "{tmp_path}/bad.obj"', text)
    else:
        (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n not a picture")
        text = re.sub(r'diffuse = ".*"', f'diffuse = "{tmp_path}/bad.png"', text)
    scene = tmp_path / "scene.toml"
    scene.write_text(text)
    with pytest.raises(RastercliError) as on_the_client:
        Renderer(load_scene(scene))
    monkeypatch.setattr("rastercli.animate.run.Renderer", lambda scene: None)
    result = run_cli("animate", scene, "--seconds", "0.1", "--scheduler", local_cluster,
                     "-o", f"{tmp_path}/frames/")
    assert result.exit_code == 1, result.output
    assert result.output == f"Error: {on_the_client.value}\n"
    assert type(on_the_client.value).__name__ == {"mesh": "MeshError", "map": "SceneError"}[broken]
    assert list((tmp_path / "frames").iterdir()) == []
