"""rastercli against OpenGL on Mesa's llvmpipe, each in its own process: the speed comparison.

    .venv/bin/python tests/gl_timing.py [SCENE ...] [--sizes 640x480,1920x1080] [--frames 60]
        [--rounds 5] [--threads 2] [--msaa K] [--filter F] [--with-oracle] [--json OUT]

SCENE is a scene file or `default` (the embedded scene, also what no SCENE means); each scene is
timed at each size. The README's comparison is
`tests/gl_timing.py default scenes/textured/textured.toml --json gl.json`.

The other side is the program a user would write instead (tests/gl_ordinary.py: GL's own texture
filtering and mipmaps, a default depth buffer, the mode a uniform, no exactness fallbacks), not
the spec oracle tests/gl_oracle.py, whose exactness devices llvmpipe pays for on every fragment.
`--with-oracle` times the oracle as well (its unorm8 output, the same read-back), on record as
"oracle" beside "llvmpipe" and never in the ratio.

Measured as a user compares two programs. For each size, each renderer runs in a process of its
own, once per round, the renderers alternated (rastercli, llvmpipe, rastercli, llvmpipe, ...), so
that none runs while another's threads are still on the cores, and a slow stretch of a shared
machine shows as one slow round rather than as a bias. All get the same thread count:
NUMBA_NUM_THREADS and LP_NUM_THREADS are both set to --threads (default 2) in the child's
environment, before either library starts. In a process: the renderer is built, `--warmup`
frames are rendered untimed, then `--frames` frames at distinct times 1/30 s apart (the vehicle
turns, so no two frames are the same work); the process reports ms per frame. Per round, the
median of each renderer's frames and their ratio (rastercli over llvmpipe); the ratio on record
is the median of those per-round ratios, with their range; the medians over every frame of every
round are on record too.

What a frame costs: for rastercli, `Renderer.render(t)` (the (H, W, 3) uint8 image); for GL, what
the program does to get the same bytes into numpy: uniforms, clear, draw, the msaa resolve, the
read-back of the RGBA8 target (glReadPixels, which waits for llvmpipe to finish), turned right
way up and sliced to RGB. `--msaa` and `--filter` set the scene's render.msaa and render.filter
for all of them (rastercli must take them: the comparison would not be like for like).

Also on record: the machine (CPU model, cores), the command line, and per round the share of the
machine's CPU time that other processes used while the child ran (0 on a quiet machine).
Never run this for figures while other heavy work shares the machine: they would be the
other work's, not the renderers'.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

FRAME_STEP_S = 1.0 / 30.0
RENDERERS = ("rastercli", "llvmpipe")  # timed against each other
ORACLE = "oracle"  # --with-oracle: the spec oracle's time beside them, labelled


def _cpu_jiffies() -> tuple[int, int]:
    """(busy, total) clock ticks of all CPUs since boot, from /proc/stat; (0, 0) elsewhere."""
    try:
        with open("/proc/stat") as stat:
            values = [int(v) for v in stat.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return sum(values) - values[3] - values[4], sum(values)  # less idle and iowait


def cpu_model() -> str:
    from rastercli.bench import machine

    return machine()["cpu"]


def _configured_scene(scene_path: str | None, size: tuple[int, int], msaa: int | None,
                      texture_filter: str | None):
    """The scene at this size with the options rastercli accepts (an option it does not know
    is an error: the comparison would not be like for like)."""
    import dataclasses

    from rastercli import load_scene
    from rastercli.bench import accepts
    from rastercli.scene import override

    scene = override(load_scene(None if scene_path == "default" else scene_path), size=size)
    options = {"msaa": msaa, "filter": texture_filter}
    for key, value in options.items():
        if value is not None and not accepts(scene, **{key: value}):
            raise SystemExit(f"--{key} {value}: this rastercli's render.{key} does not take it")
    chosen = {k: v for k, v in options.items() if v is not None}
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **chosen))


def _child(args: argparse.Namespace) -> int:
    """Build one renderer, warm it up, print one JSON line: ms per timed frame and facts."""
    size = _size(args.size)
    scene = _configured_scene(args.scenes[0], size, args.msaa, args.filter)
    if args.child == "rastercli":
        import numba

        from rastercli import Renderer

        renderer = Renderer(scene)
        render = renderer.render
        facts = {"threads": numba.get_num_threads(), "triangles": renderer.mesh.triangle_count}
    elif args.child == "llvmpipe":
        from tests.gl_ordinary import GLProgram

        program = GLProgram(scene)
        render = program.render
        facts = {"gl": f"tests/gl_ordinary.py on {program.description}",
                 "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS"),
                 "triangles": program.mesh.triangle_count}
    else:
        from tests.gl_oracle import GLRenderer

        oracle = GLRenderer(scene, output="unorm8", samples=scene.render.msaa)
        render = oracle.render
        facts = {"gl": f"tests/gl_oracle.py on {oracle.description}",
                 "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS"),
                 "triangles": oracle.mesh.triangle_count}
    for i in range(args.warmup):
        render(-1.0 - FRAME_STEP_S * i)
    spent = []
    clock = time.perf_counter
    for i in range(args.frames):
        start = clock()
        render(FRAME_STEP_S * i)
        spent.append((clock() - start) * 1e3)
    print(json.dumps({"ms": spent, "pid": os.getpid(), **facts}))
    return 0


def _size(text: str) -> tuple[int, int]:
    width, height = (int(v) for v in text.lower().split("x"))
    return width, height


def run_child(renderer: str, scene: str, size: tuple[int, int], frames: int, warmup: int,
              threads: int, msaa: int | None, texture_filter: str | None) -> dict:
    """Time one renderer in a fresh process; returns its report and the share of CPU time other
    processes used meanwhile."""
    command = [sys.executable, str(Path(__file__).resolve()), "--child", renderer,
               "--size", f"{size[0]}x{size[1]}", "--frames", str(frames), "--warmup", str(warmup)]
    command.append(scene)
    if msaa is not None:
        command += ["--msaa", str(msaa)]
    if texture_filter is not None:
        command += ["--filter", texture_filter]
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads), LP_NUM_THREADS=str(threads))
    busy, total = _cpu_jiffies()
    children = sum(os.times()[2:4])
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=REPO)
    if done.returncode != 0:
        raise SystemExit(f"{renderer} at {size[0]}x{size[1]} failed:\n{done.stderr.strip()}")
    own_ticks = (sum(os.times()[2:4]) - children) * os.sysconf("SC_CLK_TCK")
    busy_after, total_after = _cpu_jiffies()
    span = total_after - total
    report = json.loads(done.stdout.strip().splitlines()[-1])
    report["other_processes_cpu_share"] = (max(0.0, (busy_after - busy - own_ticks) / span)
                                           if span > 0 else None)
    return report


def time_size(scene: str, size: tuple[int, int], frames: int, warmup: int, rounds: int,
              threads: int, msaa: int | None = None, texture_filter: str | None = None,
              with_oracle: bool = False) -> dict:
    """The renderers at one size, `rounds` rounds alternated, each in its own process."""
    names = RENDERERS + ((ORACLE,) if with_oracle else ())
    per_round = []
    every: dict[str, list[float]] = {name: [] for name in names}
    facts: dict[str, dict] = {}
    for _ in range(rounds):
        entry = {}
        for name in names:
            report = run_child(name, scene, size, frames, warmup, threads, msaa, texture_filter)
            every[name] += report["ms"]
            entry[name] = {"median_ms": statistics.median(report["ms"]),
                           "min_ms": min(report["ms"]), "pid": report["pid"],
                           "other_processes_cpu_share": report["other_processes_cpu_share"]}
            facts[name] = {k: v for k, v in report.items()
                           if k not in ("ms", "pid", "other_processes_cpu_share")}
        per_round.append(entry)
    round_ratios = [r["rastercli"]["median_ms"] / r["llvmpipe"]["median_ms"] for r in per_round]
    run = {
        "scene": scene,
        "size": list(size),
        "options": {"msaa": msaa, "filter": texture_filter},
        "triangles": facts["rastercli"]["triangles"],
        "frames": frames,
        "warmup": warmup,
        "rounds": per_round,
        "median_ms": {name: statistics.median(values) for name, values in every.items()},
        "ratio_rastercli_over_llvmpipe": statistics.median(round_ratios),
        "round_ratios": round_ratios,
        "ratio_range": [min(round_ratios), max(round_ratios)],
        "gl": facts["llvmpipe"]["gl"],
        "threads": {"rastercli": facts["rastercli"]["threads"],
                    "llvmpipe": facts["llvmpipe"]["LP_NUM_THREADS"]},
    }
    if with_oracle:
        run["oracle_gl"] = facts[ORACLE]["gl"]
    return run


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("scenes", nargs="*", default=["default"], metavar="SCENE",
                        help="scene files, or 'default' for the embedded scene (the default)")
    parser.add_argument("--sizes", default="640x480,1920x1080")
    parser.add_argument("--frames", type=int, default=60)
    parser.add_argument("--warmup", type=int, default=5)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--msaa", type=int)
    parser.add_argument("--filter")
    parser.add_argument("--with-oracle", action="store_true",
                        help="time the spec oracle (tests/gl_oracle.py) too, labelled apart")
    parser.add_argument("--json", type=Path)
    parser.add_argument("--child", choices=RENDERERS + (ORACLE,), help=argparse.SUPPRESS)
    parser.add_argument("--size", help=argparse.SUPPRESS)
    return parser


def format_run(run: dict) -> str:
    width, height = run["size"]
    shown = ", ".join(f"{k} {v}" for k, v in run["options"].items() if v is not None)
    labels = {"rastercli": "rastercli", "llvmpipe": "llvmpipe (ordinary GL program)",
              ORACLE: "llvmpipe (spec oracle, not in the ratio)"}
    times = []
    for name, label in labels.items():
        if name in run["median_ms"]:
            rounds = [r[name]["median_ms"] for r in run["rounds"]]
            times.append(f"{label} {run['median_ms'][name]:.2f} ms "
                         f"(rounds {min(rounds):.2f}-{max(rounds):.2f})")
    low, high = run["ratio_range"]
    return (f"{run['scene']} ({run['triangles']} triangles{', ' + shown if shown else ''}) "
            f"{width}x{height}: " + ", ".join(times) +
            f": ratio {run['ratio_rastercli_over_llvmpipe']:.2f} "
            f"(median of {len(run['rounds'])} rounds, {low:.2f}-{high:.2f})")


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    if args.child:
        return _child(args)
    command = "python tests/gl_timing.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    machine = {"cpu": cpu_model(), "cores": os.cpu_count(), "threads": args.threads,
               "NUMBA_NUM_THREADS": args.threads, "LP_NUM_THREADS": args.threads}
    print(f"{machine['cpu']}, {machine['cores']} cores; {args.threads} threads each; "
          f"{args.rounds} rounds of {args.frames} frames per renderer and size", flush=True)
    for scene in args.scenes:  # a bad scene or option fails here, before any timing
        _configured_scene(scene, (8, 8), args.msaa, args.filter)
    runs = []
    for scene in args.scenes:
        for size in args.sizes.split(","):
            run = time_size(scene, _size(size), args.frames, args.warmup, args.rounds,
                            args.threads, args.msaa, args.filter, args.with_oracle)
            runs.append(run)
            print(format_run(run), flush=True)
    if args.json:
        document = {"method": "own process per renderer per round, rounds alternated; "
                              "llvmpipe is tests/gl_ordinary.py, the ratio the median of the "
                              "per-round ratios",
                    "command": command, "machine": machine, "runs": runs}
        args.json.write_text(json.dumps(document, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
