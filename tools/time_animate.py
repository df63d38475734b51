"""Time `rastercli animate` to a PNG folder, .mp4, .gif and .webp against the ideal: one whole
`rastercli render` process plus (frames - 1) frames at Renderer.render's median.

    .venv/bin/python tools/time_animate.py [SCENE] [--seconds 6] [--runs 3]

Runs alternate (render, then each format, then again), so that a change of load on the machine
touches all of them alike; each line gives the median of the runs in wall seconds and in CPU
seconds (the process and its children, such as ffmpeg), and both as ratios to the ideal. CPU
barely depends on other load on the machine; wall time is what the user waits for.
"""

from __future__ import annotations

import argparse
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RASTERCLI = Path(sys.executable).with_name("rastercli")
FORMATS = ["frames/", "out.mp4", "out.gif", "out.webp"]


def children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(command: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of one command (its CPU includes its own children)."""
    cpu = children_cpu()
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - started, children_cpu() - cpu


def frame_seconds(scene: Path, frames: int) -> tuple[float, float]:
    """Median wall and CPU seconds of Renderer.render over `frames` frames, after a warm-up."""
    from rastercli.pipeline import Renderer
    from rastercli.scene import load_scene

    renderer = Renderer(load_scene(scene))
    for t in (0.0, 0.1, 0.2):
        renderer.render(t)
    walls, cpus = [], []
    for frame in range(frames):
        cpu, started = time.process_time(), time.perf_counter()
        renderer.render(frame / 30.0)
        walls.append(time.perf_counter() - started)
        cpus.append(time.process_time() - cpu)
    return statistics.median(walls), statistics.median(cpus)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scene", nargs="?", type=Path,
                        default=ROOT / "scenes" / "textured" / "textured.toml")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--fps", type=float, default=30.0)
    parser.add_argument("--runs", type=int, default=3)
    args = parser.parse_args()
    frames = round(args.seconds * args.fps)
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in ["render", *FORMATS]}
    with tempfile.TemporaryDirectory(prefix="time-animate-") as folder:
        out = Path(folder)
        # The first render compiles what numba's cache lacks; it is not counted.
        run([str(RASTERCLI), "render", str(args.scene), "-o", str(out / "warm.png")])
        per_frame = []
        for repetition in range(args.runs):
            results["render"].append(run([str(RASTERCLI), "render", str(args.scene),
                                          "-o", str(out / "one.png")]))
            per_frame.append(frame_seconds(args.scene, frames))
            for name in FORMATS:
                target = out / f"{repetition}-{name}"
                results[name].append(run([str(RASTERCLI), "animate", str(args.scene),
                                          "--seconds", str(args.seconds), "--fps", str(args.fps),
                                          "-q", "-o", str(target) + ("/" if name.endswith("/")
                                                                     else "")]))
    frame_wall = statistics.median(w for w, _ in per_frame)
    frame_cpu = statistics.median(c for _, c in per_frame)
    render_wall = statistics.median(w for w, _ in results["render"])
    render_cpu = statistics.median(c for _, c in results["render"])
    ideal_wall = render_wall + (frames - 1) * frame_wall
    ideal_cpu = render_cpu + (frames - 1) * frame_cpu
    print(f"{args.scene.name}, {frames} frames, medians of {args.runs} runs")
    print(f"render process {render_wall:.2f} s wall {render_cpu:.2f} s CPU; a frame "
          f"{frame_wall * 1e3:.1f} ms wall {frame_cpu * 1e3:.1f} ms CPU")
    print(f"{'ideal':10} {ideal_wall:6.2f} s wall        {ideal_cpu:6.2f} s CPU")
    for name in FORMATS:
        wall = statistics.median(w for w, _ in results[name])
        cpu = statistics.median(c for _, c in results[name])
        print(f"{name:10} {wall:6.2f} s wall {wall / ideal_wall:4.2f}×  {cpu:6.2f} s CPU "
              f"{cpu / ideal_cpu:4.2f}×")


if __name__ == "__main__":
    main()
