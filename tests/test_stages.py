"""What a command shows while it runs and the time its summary gives (rastercli.stages, cli)."""

import os
import re
import subprocess
import time

import pytest

from rastercli import stages
from rastercli.cli import COMPILING
from rastercli.stages import CommandClock
from tests.animate.support import BIN, box_scene, run_on_a_terminal
from tests.helpers import write_obj

SUMMARY_PARTS = re.compile(r" in (\d+\.\d\d) s.* \(((?:[a-z -]+ \d+\.\d\d(?:, )?)+)\)")


def parts_of(summary: str) -> tuple[float, dict[str, float]]:
    """The total seconds of a summary line and the seconds of each stage it names."""
    match = SUMMARY_PARTS.search(summary.strip())
    assert match, summary
    parts = {}
    for part in match.group(2).split(", "):
        name, _, seconds = part.rpartition(" ")
        parts[name] = float(seconds)
    return float(match.group(1)), parts


def test_the_clock_splits_the_wall_time_into_stages(monkeypatch):
    now = iter([10.0, 10.5, 12.0, 12.25, 13.0, 13.0])
    monkeypatch.setattr(stages.time, "perf_counter", lambda: next(now))
    clock = CommandClock(started=9.5)
    clock.begin("load")  # 10.0
    clock.begin("render")  # 10.5
    clock.begin("load")  # 12.0
    assert clock.stage_seconds("load") == 0.25 + 0.5  # the second load ends at 12.25
    assert clock.breakdown() == "start-up 0.50, load 0.50, render 1.50, load 1.00"
    assert clock.seconds() == 3.5


def test_the_process_start_is_before_now():
    started = stages.process_started()
    assert started <= time.perf_counter()


@pytest.fixture
def grid(tmp_path):
    """A bare model big enough to be loaded and rendered, small enough for a test."""
    n = 40
    positions = [(i / n, j / n, 0.0) for j in range(n + 1) for i in range(n + 1)]
    triangles = []
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i
            triangles += [(a, a + 1, a + n + 2), (a, a + n + 2, a + n + 1)]
    return write_obj(tmp_path / "grid.obj", positions, triangles)


def test_a_terminal_shows_each_stage_of_render_and_the_summary_adds_up(grid, tmp_path):
    started = time.perf_counter()
    result, terminal = run_on_a_terminal(["render", grid, "--size", "64x48", "-o", "g.png"],
                                         tmp_path)
    outside = time.perf_counter() - started
    assert result.returncode == 0, terminal
    shown = [terminal.index(text) for text in
             (f"loading {grid}…", "rendering (kernels compile on first use)…", "writing g.png…")]
    assert shown == sorted(shown)
    assert terminal.endswith("\r\x1b[K")  # the last stage's line is erased
    total, parts = parts_of(result.stdout)
    assert list(parts) == ["start-up", "load", "render", "write"]
    assert abs(sum(parts.values()) - total) <= 0.03  # each part rounded to 0.01
    assert 0 < total <= outside  # from the process start, within what the test waited


def test_a_pipe_shows_nothing(tmp_path):
    scene = box_scene(tmp_path)
    done = subprocess.run([BIN / "rastercli", "render", scene, "--size", "32x24", "-o",
                           tmp_path / "b.png"], capture_output=True, text=True)
    assert done.returncode == 0 and done.stderr == ""
    assert parts_of(done.stdout)[1].keys() == {"start-up", "load", "render", "write"}


def test_animate_shows_loading_then_frames_then_what_it_finishes(tmp_path):
    scene = box_scene(tmp_path)
    result, terminal = run_on_a_terminal(["animate", scene, "--seconds", "0.4", "--size",
                                          "32x24", "-o", "turn.gif"], tmp_path)
    assert result.returncode == 0, terminal
    lines = terminal.removesuffix("\r\n").split("\r")
    assert lines[0].startswith(f"loading {scene}…")
    assert "0/12 frames" in lines[1]
    assert re.search(r"\] 12/12 frames .*, finishing turn\.gif…", lines[-1])
    total, parts = parts_of(result.stdout)
    assert list(parts) == ["start-up", "load", "render", "finish", "view check"]
    assert abs(sum(parts.values()) - total) <= 0.05


def test_a_terminal_says_when_the_kernels_compile_and_not_when_they_load(grid, tmp_path):
    """The first run with an empty kernel cache compiles, and a terminal is told; the next run
    loads the kernels, and is not. (On a pipe nothing is said either way: the kernel cache
    tests check a cold render's stderr is empty.)"""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "kernels"))
    args = ["render", grid, "--size", "32x24", "-o", "g.png"]
    cold, cold_terminal = run_on_a_terminal(args, tmp_path, env)
    warm, warm_terminal = run_on_a_terminal(args, tmp_path, env)
    assert cold.returncode == warm.returncode == 0
    assert COMPILING in cold_terminal
    assert COMPILING not in warm_terminal


def test_kernels_compiling_during_the_frames_bar_replace_its_line(monkeypatch):
    """A GIF's kernel compiles while frames render: the notice replaces the bar's line (from its
    start) instead of running on after it, and the next frame draws the bar again."""
    import io

    import click

    from rastercli.cli import CommandClock, _Progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    terminal = Terminal()
    monkeypatch.setattr("sys.stderr", terminal)
    with click.Context(click.Command("animate")):
        progress = _Progress(quiet=False, clock=CommandClock(time.perf_counter()))
        progress.start(0, 4)
        progress.frame(0)
        before = terminal.getvalue()
        progress.compiling()
        assert terminal.getvalue()[len(before):] == "\r" + COMPILING + "\x1b[K"
        progress.frame(1)
        assert "2/4 frames" in terminal.getvalue().rsplit("\r", 1)[-1]
        progress.close()
