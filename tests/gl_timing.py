"""rastercli against OpenGL on Mesa's llvmpipe, frame for frame: the anchor of rastercli's speed.

    .venv/bin/python tests/gl_timing.py [--frames 60] [--sizes 640x480,1920x1080] [--json OUT]

For each size, both renderers are built and warmed up, then frames at distinct times are rendered
alternately back to back in this one process (GL, rastercli, GL, rastercli, ...; the order flips
every frame), so that the noise of a shared machine falls on both alike. Printed: the median and
minimum ms per frame of each and the ratio rastercli / GL.

Two GL figures: `gl-float` is the cross-check oracle (RGBA32F target, quantized in numpy, as
tests/gl_oracle.py documents); `gl-unorm8` is what an ordinary GL application does (an RGBA8
target converted by GL itself, read back and sliced to RGB). Both include everything a frame
needs: uniforms, clear, draw, the read-back into numpy (which waits for llvmpipe to finish).

llvmpipe runs LP_NUM_THREADS rasterizer threads (default: one per core); this script sets it to 2
unless told otherwise, as numba uses 2 threads here: a like-for-like comparison on this 2-core
machine. It must be set before the GL context is made, so it is set at import.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import statistics
import sys
import time
from pathlib import Path

if __name__ == "__main__":
    os.environ.setdefault("LP_NUM_THREADS", "2")
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numba  # noqa: E402

import rastercli  # noqa: E402
from rastercli.scene import Scene  # noqa: E402
from tests.gl_oracle import GLRenderer, llvmpipe_threads  # noqa: E402


def _sized(scene: Scene, width: int, height: int) -> Scene:
    render = dataclasses.replace(scene.render, width=width, height=height)
    return dataclasses.replace(scene, render=render)


def _cpu_jiffies() -> tuple[int, int]:
    """(busy, total) clock ticks of all CPUs since boot, from /proc/stat; (0, 0) elsewhere."""
    try:
        with open("/proc/stat") as stat:
            values = [int(v) for v in stat.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return sum(values) - values[3] - values[4], sum(values)  # less idle and iowait


class _OthersLoad:
    """The share of the machine's CPU time that other processes used over a stretch: the noise
    of a shared machine, put on record beside the timings."""

    def __enter__(self):
        self._busy, self._total = _cpu_jiffies()
        self._own = sum(os.times()[:2])
        return self

    def __exit__(self, *exc):
        busy, total = _cpu_jiffies()
        own_ticks = (sum(os.times()[:2]) - self._own) * os.sysconf("SC_CLK_TCK")
        span = total - self._total
        self.share = max(0.0, (busy - self._busy - own_ticks) / span) if span > 0 else float("nan")
        return False


def time_against_gl(scene: Scene, frames: int = 60, warmup: int = 5,
                    gl_outputs: tuple[str, ...] = ("unorm8", "float")) -> dict:
    """Median and minimum ms per frame of rastercli's Renderer.render and of each GL output,
    alternated frame by frame at distinct times t = 0.0137·i (after `warmup` frames each), and
    the share of CPU time other processes took meanwhile (0 on a quiet machine).

    llvmpipe reads LP_NUM_THREADS when the process's first GL context is made: a caller other
    than this script's main sets it before then (unset, llvmpipe uses one thread per CPU, which
    is 2 here as well)."""
    renderers = {"rastercli": rastercli.Renderer(scene).render}
    gl = {}
    for output in gl_outputs:
        gl[output] = GLRenderer(scene, output=output)
        renderers[f"gl-{output}"] = gl[output].render
    names = list(renderers)
    for i in range(warmup):
        for name in names:
            renderers[name](-1.0 - 0.1 * i)
    samples: dict[str, list[float]] = {name: [] for name in names}
    clock = time.perf_counter
    with _OthersLoad() as others:
        for i in range(frames):
            t = 0.0137 * i
            order = names if i % 2 == 0 else names[::-1]
            for name in order:
                start = clock()
                renderers[name](t)
                samples[name].append((clock() - start) * 1e3)
    for renderer in gl.values():
        renderer.release()
    result = {
        "size": [scene.render.width, scene.render.height],
        "frames": frames,
        "median_ms": {name: statistics.median(v) for name, v in samples.items()},
        "min_ms": {name: min(v) for name, v in samples.items()},
        "other_processes_cpu_share": others.share,
    }
    result["ratio_rastercli_over_gl"] = {
        name: result["median_ms"]["rastercli"] / result["median_ms"][name]
        for name in names if name != "rastercli"}
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--sizes", default="640x480,1920x1080")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    scene = rastercli.load_scene()
    probe = GLRenderer(_sized(scene, 8, 8))
    machine = {
        "gl": probe.description,
        "LP_NUM_THREADS": llvmpipe_threads(),
        "numba_threads": numba.get_num_threads(),
        "cpus": os.cpu_count(),
        "triangles": probe.mesh.triangle_count,
    }
    probe.release()
    print(f"{machine['gl']}; LP_NUM_THREADS={machine['LP_NUM_THREADS']}, numba threads "
          f"{machine['numba_threads']}, {machine['cpus']} CPUs; default scene "
          f"({machine['triangles']} triangles), {args.frames} frames per renderer and size")
    runs = []
    for size in args.sizes.split(","):
        width, height = (int(v) for v in size.lower().split("x"))
        run = time_against_gl(_sized(scene, width, height), frames=args.frames)
        runs.append(run)
        med, low = run["median_ms"], run["min_ms"]
        print(f"{width}x{height} (other processes used {100 * run['other_processes_cpu_share']:.0f} % "
              f"of the CPUs meanwhile):")
        for name in med:
            ratio = run["ratio_rastercli_over_gl"].get(name)
            extra = f"   rastercli / {name} = {ratio:.2f}" if ratio else ""
            print(f"  {name:10s} median {med[name]:7.2f} ms   min {low[name]:7.2f} ms{extra}")
    if args.json:
        args.json.write_text(json.dumps({"machine": machine, "runs": runs}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
