"""Speed against error: `rastercli bench`.

Times are steady state: the renderer is built and its kernels compiled before the clock runs, and
every timed frame is at a distinct time (the vehicle turns), so no two frames are the same work.
Errors are against a ground truth of the same scene at the same times: 64 samples per pixel
(8×8), bilinear filtering, the whole pipeline in float64. The per-frame error compares each frame
with the truth; the temporal error compares what changes from one frame to the next (1/30 s
later) with what changes in the truth, RMSE of `(frame[i+1] - frame[i]) - (truth[i+1] -
truth[i])`: shimmering textures and crawling edges show there even when each frame alone is close.

Configurations are listed as the scene accepts them: multisampling (`render.msaa`), trilinear
and anisotropic filtering, specular anti-aliasing and a `render.precision` setting only where
this rastercli has them. Anisotropic filtering (at most 4, 8 and 16 probes) is listed at one
sample and with msaa 4, each with and without Toksvig's specular anti-aliasing, and trilinear
one level sharper (`render.lod_bias` = -1) at one sample and msaa 4: the configurations that
shade once per pixel.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from rastercli.compare import difference
from rastercli.errors import RastercliError, SceneError
from rastercli.mesh import Mesh
from rastercli.pipeline import STAGES, Renderer
from rastercli.scene import MODES, Scene, override
from rastercli.threads import THREADING, thread_count

TRUTH_SAMPLES = 64
TRUTH_FILTER = "bilinear"
FRAME_STEP_S = 1.0 / 30.0  # timed frames are 1/30 s apart: a turntable at 30 fps
# The configurations' timed frames are taken in this many rounds, each configuration in turn
# in every round: on a shared machine, a slow minute then slows every configuration alike
# instead of the one that happened to run in it.
TIMING_ROUNDS = 6


MSAA_COUNTS = (2, 4, 8)
FILTERS = ("nearest", "bilinear", "trilinear")
ANISOTROPY = (4, 8, 16)  # max_anisotropy of the anisotropic configurations
ANISOTROPIC_MSAA = (1, 4)
SPECULAR_AA = (None, "toksvig")  # None: the renderer's default, no specular anti-aliasing
LOD_BIAS = -1.0  # of the biased trilinear configurations, at one sample and with msaa 4
# Centroid shading: with bilinear filtering at each msaa count, and with anisotropic filtering
# (16 probes) at msaa 4.
CENTROID = tuple(("bilinear", msaa, None) for msaa in MSAA_COUNTS) + (("anisotropic", 4, 16),)
PRECISIONS = ("float32", "float64")


@dataclass(frozen=True)
class Configuration:
    """A point on the speed-against-error front. msaa 1 is no multisampling; precision None is
    the renderer's one precision (float64) where it has no setting."""

    samples: int = 1
    filter: str = "nearest"
    msaa: int = 1
    precision: str | None = None
    max_anisotropy: int | None = None  # anisotropic only
    specular_aa: str | None = None
    lod_bias: float | None = None
    centroid: bool = False

    @property
    def name(self) -> str:
        coverage = f"msaa{self.msaa}" if self.msaa > 1 else f"{self.samples}spp"
        probes = str(self.max_anisotropy) if self.max_anisotropy is not None else ""
        return (f"{coverage}-{self.filter}{probes}"
                + (f"-lod{self.lod_bias:g}" if self.lod_bias is not None else "")
                + (f"-{self.specular_aa}" if self.specular_aa else "")
                + ("-centroid" if self.centroid else "")
                + (f"-{self.precision}" if self.precision else ""))

    def settings(self) -> dict:
        """The render settings this configuration sets (the ones a renderer may lack left out
        when at their default)."""
        settings = {"samples": self.samples, "filter": self.filter}
        if self.msaa > 1:
            settings["msaa"] = self.msaa
        if self.precision is not None:
            settings["precision"] = self.precision
        if self.max_anisotropy is not None:
            settings["max_anisotropy"] = self.max_anisotropy
        if self.specular_aa is not None:
            settings["specular_aa"] = self.specular_aa
        if self.lod_bias is not None:
            settings["lod_bias"] = self.lod_bias
        if self.centroid:
            settings["centroid"] = True
        return settings


DEFAULT_CONFIGURATION = Configuration()


def accepts(scene: Scene, **settings) -> bool:
    """Whether the scene's render settings take these values (a key the renderer does not have
    yet, or a value it does not offer, is False)."""
    try:
        dataclasses.replace(scene.render, **settings)
    except (TypeError, SceneError):
        return False
    return True


def configurations_for(scene: Scene) -> list[Configuration]:
    """Every configuration the scene accepts: 1, 4 and 16 samples and msaa 2, 4 and 8, with each
    texture filter but anisotropic; anisotropic with each of ANISOTROPY at one sample and msaa
    4, with and without specular anti-aliasing; trilinear at LOD_BIAS at one sample and msaa 4;
    the CENTROID ones; at each precision when there is a choice."""
    filters = [f for f in FILTERS if accepts(scene, filter=f)]
    shapes = [Configuration(samples, f) for f in filters for samples in (1, 4, 16)]
    shapes += [Configuration(1, f, msaa) for f in filters for msaa in MSAA_COUNTS
               if accepts(scene, msaa=msaa)]
    shapes += [Configuration(1, "anisotropic", msaa, max_anisotropy=probes, specular_aa=aa)
               for aa in SPECULAR_AA for msaa in ANISOTROPIC_MSAA for probes in ANISOTROPY
               if accepts(scene, filter="anisotropic", max_anisotropy=probes, msaa=msaa,
                          **({"specular_aa": aa} if aa else {}))]
    shapes += [Configuration(1, "trilinear", msaa, lod_bias=LOD_BIAS) for msaa in ANISOTROPIC_MSAA
               if accepts(scene, filter="trilinear", msaa=msaa, lod_bias=LOD_BIAS)]
    shapes += [Configuration(1, f, msaa, max_anisotropy=probes, centroid=True)
               for f, msaa, probes in CENTROID
               if accepts(scene, filter=f, msaa=msaa, centroid=True,
                          **({"max_anisotropy": probes} if probes else {}))]
    precisions = [p for p in PRECISIONS if accepts(scene, precision=p)]
    if not precisions:
        return shapes
    return [dataclasses.replace(c, precision=p) for p in precisions for c in shapes]


def _times(frames: int) -> list[float]:
    return [i * FRAME_STEP_S for i in range(frames)]


def time_frames(render: Callable[[float], object], times: list[float]) -> list[float]:
    """Milliseconds per frame for each time, after one untimed warm-up frame."""
    render(times[0])
    spent = []
    for t in times:
        start = time.perf_counter()
        render(t)
        spent.append((time.perf_counter() - start) * 1e3)
    return spent


def _summary(ms: list[float]) -> dict:
    return {"median_ms": statistics.median(ms), "min_ms": min(ms), "frames": len(ms)}


def _mean_flip(expected: np.ndarray, actual: np.ndarray) -> float | None:
    try:
        from rastercli.compare import mean_flip
    except ImportError:
        return None
    try:
        return float(mean_flip(expected, actual))
    except Exception:  # FLIP is optional: its absence must not stop a benchmark
        return None


def configured(scene: Scene, configuration: Configuration) -> Scene:
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render,
                                                                 **configuration.settings()))


def temporal_rmse(frames: list[np.ndarray], truths: list[np.ndarray]) -> float:
    """RMSE (in 1/255) of (frame[i+1] - frame[i]) - (truth[i+1] - truth[i]) over the pairs
    (frames[2k], frames[2k+1]): how much more (or less) a frame changes than the truth does."""
    squares = []
    for k in range(0, len(frames) - 1, 2):
        change = frames[k + 1].astype(np.float64) - frames[k]
        truth_change = truths[k + 1].astype(np.float64) - truths[k]
        squares.append(np.mean((change - truth_change) ** 2))
    return math.sqrt(statistics.fmean(squares))


def error_times(frames: int, error_frames: int) -> list[float]:
    """`error_frames` pairs of times, each a time of the timed run and the next frame's."""
    starts = _times(frames)[:: max(1, frames // max(1, error_frames))][:error_frames]
    return [t + step for t in starts for step in (0.0, FRAME_STEP_S)]


def measure_configurations(scene: Scene, frames: int, error_frames: int,
                           progress: Callable[[str], None]) -> tuple[list[dict], dict]:
    """Time every configuration over `frames` frames, in TIMING_ROUNDS rounds that take every
    configuration in turn (each round's first frame untimed: the caches of the configuration
    before it), and measure its error on `error_frames` pairs of consecutive frames against the
    ground truth, per frame and from frame to frame. Returns the rows and the ground truth's
    own cost."""
    times = _times(frames)
    pair_times = error_times(frames, error_frames)
    progress(f"ground truth: {TRUTH_SAMPLES} samples, {TRUTH_FILTER}, {len(pair_times)} frames")
    truth_renderer = Renderer(override(scene, samples=TRUTH_SAMPLES, filter=TRUTH_FILTER))
    start = time.perf_counter()
    truths = [truth_renderer.render(t) for t in pair_times]
    truth_ms = (time.perf_counter() - start) * 1e3 / len(pair_times)
    renderers = []
    for configuration in configurations_for(scene):
        progress(f"configuration {configuration.name}")
        renderer = Renderer(configured(scene, configuration))
        renderer.render(times[0])  # compiled and warm before any round
        renderers.append((configuration, renderer))
    spent = [[] for _ in renderers]
    rounds = min(TIMING_ROUNDS, len(times))
    for k in range(rounds):
        progress(f"timing round {k + 1} of {rounds}")
        for (_, renderer), ms in zip(renderers, spent):
            ms += time_frames(renderer.render, times[k::rounds])
    rows = []
    for (configuration, renderer), ms in zip(renderers, spent):
        row = {"name": configuration.name, "samples": configuration.samples,
               "filter": configuration.filter, "msaa": configuration.msaa,
               "precision": configuration.precision or "float64",
               "max_anisotropy": configuration.max_anisotropy,
               "specular_aa": configuration.specular_aa or "none",
               "lod_bias": configuration.lod_bias or 0.0,
               "centroid": configuration.centroid,
               **_summary(ms)}
        images = [renderer.render(t) for t in pair_times]
        errors = [(difference(truth, image), _mean_flip(truth, image))
                  for truth, image in zip(truths, images)]
        row["rmse"] = statistics.fmean(e.rmse for e, _ in errors)
        mse = statistics.fmean(e.rmse ** 2 for e, _ in errors)
        row["psnr_db"] = math.inf if mse == 0 else 10 * math.log10(255.0 ** 2 / mse)
        flips = [f for _, f in errors if f is not None]
        row["mean_flip"] = statistics.fmean(flips) if len(flips) == len(errors) else None
        row["temporal_rmse"] = temporal_rmse(images, truths)
        rows.append(row)
    return rows, {"samples": TRUTH_SAMPLES, "filter": TRUTH_FILTER, "precision": "float64",
                  "ms_per_frame": truth_ms, "frames": len(pair_times),
                  "frame_step_s": FRAME_STEP_S}


def measure_stages_and_modes(scene: Scene, frames: int) -> tuple[dict, dict]:
    """Per-stage medians (default configuration) and per-mode medians of whole frames."""
    times = _times(frames)
    renderer = Renderer(configured(scene, DEFAULT_CONFIGURATION))
    per_stage: dict[str, list[float]] = {stage: [] for stage in STAGES}

    def render_and_record(t: float) -> None:
        renderer.render(t)
        for stage in STAGES:
            per_stage[stage].append(renderer.timings_ms[stage])

    render_and_record(times[0])
    for values in per_stage.values():
        values.clear()
    for t in times:
        render_and_record(t)
    stages = {stage: statistics.median(values) for stage, values in per_stage.items()}
    modes = {}
    for mode in MODES:
        mode_renderer = Renderer(override(configured(scene, DEFAULT_CONFIGURATION), mode=mode))
        modes[mode] = _summary(time_frames(mode_renderer.render, times))
    return stages, modes


def subdivide(mesh: Mesh) -> Mesh:
    """Each triangle into four at its edge midpoints (attributes interpolated, normals
    renormalized); shared edges get one midpoint each, so the surface stays watertight."""
    tri = mesh.triangles.astype(np.int64)
    edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
    keys = np.sort(edges, axis=1)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    mid = mesh.vertex_count + inverse.reshape(3, -1).T  # midpoints of edges 01, 12, 20
    a, b = unique[:, 0], unique[:, 1]

    def extend(values: np.ndarray) -> np.ndarray:
        return np.concatenate([values, (values[a] + values[b]) * 0.5]).astype(np.float32)

    normals = extend(mesh.normals)
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.where(lengths > 0, normals / np.where(lengths > 0, lengths, 1), 0)
    v0, v1, v2 = tri[:, 0], tri[:, 1], tri[:, 2]
    m01, m12, m20 = mid[:, 0], mid[:, 1], mid[:, 2]
    triangles = np.concatenate([np.stack([v0, m01, m20], 1), np.stack([m01, v1, m12], 1),
                                np.stack([m20, m12, v2], 1), np.stack([m01, m12, m20], 1)])
    return Mesh(positions=extend(mesh.positions), uvs=extend(mesh.uvs),
                normals=np.ascontiguousarray(normals, dtype=np.float32),
                triangles=np.ascontiguousarray(triangles, dtype=np.int32), source=mesh.source)


def measure_scaling(scene: Scene, frames: int, progress: Callable[[str], None],
                    max_triangles: int = 1_000_000) -> dict:
    """ms per frame against triangle count (subdividing to about max_triangles) and against
    resolution (640×480 to 3840×2160), default configuration."""
    times = _times(frames)
    base = Renderer(configured(scene, DEFAULT_CONFIGURATION))
    mesh = base.mesh
    by_triangles = []
    while True:
        progress(f"scaling: {mesh.triangle_count} triangles")
        renderer = Renderer(configured(scene, DEFAULT_CONFIGURATION), mesh=mesh)
        by_triangles.append({"triangles": mesh.triangle_count,
                             **_summary(time_frames(renderer.render, times))})
        if mesh.triangle_count * 4 > max_triangles * 1.6:
            break
        mesh = subdivide(mesh)
    by_resolution = []
    for width, height in ((640, 480), (1280, 720), (1920, 1080), (2560, 1440), (3840, 2160)):
        progress(f"scaling: {width}×{height}")
        renderer = Renderer(override(configured(scene, DEFAULT_CONFIGURATION), size=(width, height)))
        by_resolution.append({"width": width, "height": height, "pixels": width * height,
                              **_summary(time_frames(renderer.render, times))})
    return {"by_triangles": by_triangles, "by_resolution": by_resolution}


def _wall(command: list[str], env: dict, cwd: Path) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env=env, cwd=cwd)
    return time.perf_counter() - start


def measure_startup(runs: int = 5) -> dict:
    """Whole-process wall times: a cold `rastercli render` (an empty numba cache), warm ones,
    and the floor of importing numpy, numba and Pillow."""
    with tempfile.TemporaryDirectory() as folder:
        work = Path(folder)
        env = dict(os.environ, NUMBA_CACHE_DIR=str(work / "numba-cache"))
        render = [sys.executable, "-m", "rastercli", "render", "-o", str(work / "frame.png")]
        cold = _wall(render, env, work)
        warm = [_wall(render, env, work) for _ in range(runs)]
        floor = [_wall([sys.executable, "-c", "import numpy, numba, PIL"], env, work)
                 for _ in range(runs)]
    return {"cold_render_s": cold, "warm_render_s": statistics.median(warm),
            "import_floor_s": statistics.median(floor),
            "warm_over_floor": statistics.median(warm) / statistics.median(floor)}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    import llvmlite
    import numba

    import rastercli

    return {"cpu": _cpu_model(), "cores": os.cpu_count(), "threads": thread_count(),
            "threading_layer": THREADING, "platform": platform.platform(),
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "llvmlite": llvmlite.__version__,
            "rastercli": rastercli.__version__}


def read_llvmpipe(path: Path) -> dict:
    """The JSON of `tests/gl_timing.py --json`: rastercli and OpenGL on Mesa's llvmpipe, each
    timed in a process of its own, rounds alternated (a test helper does it: GL is no
    dependency of rastercli)."""
    try:
        document = json.loads(Path(path).read_text())
        document["command"], document["machine"]["cpu"], document["machine"]["threads"]
        for run in document["runs"]:
            (run["median_ms"]["rastercli"], run["median_ms"]["llvmpipe"], run["size"],
             run["scene"], run["ratio_rastercli_over_llvmpipe"], len(run["rounds"]))
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise RastercliError(f"{path}: not the JSON of tests/gl_timing.py --json ({exc})") from None
    return document


def check_before_work(scene: Scene, plot: bool) -> None:
    """Everything a run needs that can be missing, checked before any of it: every map of
    every mode and configuration the run renders (each renderer is built at 1×1, which reads
    and decodes the mesh and maps into the caches the run then uses), and matplotlib for
    --plot. Raises RastercliError (SceneError naming the key)."""
    if plot:
        require_matplotlib()
    tiny = override(scene, size=(1, 1))
    variants = [configured(tiny, c) for c in configurations_for(scene)]
    variants += [override(tiny, mode=mode) for mode in MODES]
    variants.append(override(tiny, samples=TRUTH_SAMPLES, filter=TRUTH_FILTER))
    for variant in variants:
        Renderer(variant)


def require_matplotlib():
    """matplotlib.pyplot on the Agg backend, or RastercliError saying how to install it."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise RastercliError("--plot needs matplotlib: pip install 'rastercli[bench]'") from None
    return plt


def run_bench(scene: Scene, frames: int = 60, error_frames: int = 8, scaling: bool = False,
              startup: bool = False, llvmpipe: Path | None = None,
              progress: Callable[[str], None] = lambda _: None) -> dict:
    """Every measurement of `rastercli bench`, as one JSON-ready dict. Checks what it needs
    before any work (`check_before_work`, but for --plot, which the caller checks)."""
    gl = read_llvmpipe(llvmpipe) if llvmpipe is not None else None
    check_before_work(scene, plot=False)
    configurations, truth = measure_configurations(scene, frames, error_frames, progress)
    progress("stages and modes")
    stages, modes = measure_stages_and_modes(scene, frames)
    result = {
        "scene": {"name": scene.name, "width": scene.render.width, "height": scene.render.height,
                  "triangles": Renderer(scene).mesh.triangle_count},
        "machine": machine(),
        "ground_truth": truth,
        "configurations": configurations,
        "stages_ms": stages,
        "modes": modes,
    }
    if scaling:
        result["scaling"] = measure_scaling(scene, max(5, frames // 3), progress)
    if startup:
        progress("start-up")
        result["startup"] = measure_startup()
    if gl is not None:
        result["llvmpipe"] = gl
    return result


def pareto_front(rows: list[dict], error_key: str) -> list[str]:
    """Names of the configurations no other one beats in both time and error."""
    front = []
    for row in rows:
        dominated = any(other["median_ms"] <= row["median_ms"] and other[error_key] <= row[error_key]
                        and (other["median_ms"], other[error_key]) != (row["median_ms"], row[error_key])
                        for other in rows)
        if not dominated:
            front.append(row["name"])
    return front


def _error_key(rows: list[dict]) -> str:
    return "mean_flip" if all(r.get("mean_flip") is not None for r in rows) else "rmse"


def format_table(result: dict) -> str:
    rows = result["configurations"]
    key = _error_key(rows)
    front = set(pareto_front(rows, key))
    scene = result["scene"]
    lines = [f"{scene['name']}: {scene['width']}×{scene['height']}, {scene['triangles']} "
             f"triangles, {result['machine']['threads']} threads "
             f"({result['machine']['threading_layer']})",
             f"{'configuration':30} {'median ms':>10} {'min ms':>8} {'RMSE/255':>9} "
             f"{'PSNR dB':>8} {'mean FLIP':>10} {'temporal':>9}  Pareto"]
    for row in rows:
        flip = f"{row['mean_flip']:.4f}" if row.get("mean_flip") is not None else "—"
        lines.append(f"{row['name']:30} {row['median_ms']:10.2f} {row['min_ms']:8.2f} "
                     f"{row['rmse']:9.3f} {row['psnr_db']:8.2f} {flip:>10} "
                     f"{row['temporal_rmse']:9.3f}  {'*' if row['name'] in front else ''}")
    truth = result["ground_truth"]
    lines.append(f"ground truth: {truth['samples']} samples, {truth['filter']}, "
                 f"{truth['ms_per_frame']:.1f} ms per frame; temporal = RMSE/255 of the change "
                 f"over {1000 * truth['frame_step_s']:.1f} ms against the truth's change")
    lines.append("stages (ms, median): " + ", ".join(f"{k} {v:.2f}"
                                                      for k, v in result["stages_ms"].items()))
    lines.append("modes (ms, median): " + ", ".join(f"{k} {v['median_ms']:.2f}"
                                                     for k, v in result["modes"].items()))
    gl = result.get("llvmpipe")
    if gl:
        lines.append(f"llvmpipe, each renderer in its own process with "
                     f"{gl['machine']['threads']} thread(s), rounds alternated ({gl['command']}):")
    for run in gl["runs"] if gl else []:
        median = run["median_ms"]
        width, height = run["size"]
        rounds = [(r["rastercli"]["median_ms"], r["llvmpipe"]["median_ms"]) for r in run["rounds"]]
        lines.append(f"  {run['scene']} {width}×{height}, {len(rounds)} rounds: rastercli "
                     f"{median['rastercli']:.2f} ms ({min(r for r, _ in rounds):.2f}–"
                     f"{max(r for r, _ in rounds):.2f}), llvmpipe {median['llvmpipe']:.2f} ms "
                     f"({min(g for _, g in rounds):.2f}–{max(g for _, g in rounds):.2f}): ratio "
                     f"{run['ratio_rastercli_over_llvmpipe']:.2f}")
    scaling = result.get("scaling")
    if scaling:
        lines.append("by triangles: " + ", ".join(f"{r['triangles']}: {r['median_ms']:.1f} ms"
                                                  for r in scaling["by_triangles"]))
        lines.append("by resolution: " + ", ".join(f"{r['width']}×{r['height']}: "
                                                   f"{r['median_ms']:.1f} ms"
                                                   for r in scaling["by_resolution"]))
    startup = result.get("startup")
    if startup:
        lines.append(f"start-up: cold {startup['cold_render_s']:.2f} s, warm "
                     f"{startup['warm_render_s']:.2f} s, import floor "
                     f"{startup['import_floor_s']:.2f} s (warm = "
                     f"{startup['warm_over_floor']:.2f}× floor)")
    return "\n".join(lines)


def write_json(result: dict, path: Path) -> None:
    from rastercli.output import atomic_write_bytes

    atomic_write_bytes(path, (json.dumps(result, indent=2, allow_nan=True) + "\n").encode())


def write_plot(result: dict, path: Path) -> None:
    """Time against error, one point per configuration, the Pareto front joined."""
    import io

    plt = require_matplotlib()

    rows = result["configurations"]
    key = _error_key(rows)
    front = pareto_front(rows, key)
    figure, axes = plt.subplots(figsize=(7, 4.5), dpi=110)
    for row in rows:
        marker = {"nearest": "o", "bilinear": "s", "trilinear": "^",
                  "anisotropic": "D"}[row["filter"]]
        axes.scatter(row["median_ms"], row[key], marker=marker, s=50,
                     color="tab:red" if row["name"] in front else "tab:blue", zorder=3)
        axes.annotate(row["name"], (row["median_ms"], row[key]), textcoords="offset points",
                      xytext=(6, 4), fontsize=8)
    on_front = sorted((r for r in rows if r["name"] in front), key=lambda r: r["median_ms"])
    axes.plot([r["median_ms"] for r in on_front], [r[key] for r in on_front], color="tab:red",
              linewidth=1, label="Pareto front")
    axes.set_xscale("log")
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    times = [r["median_ms"] for r in rows]
    ticks = [m * 10.0 ** e for e in range(-1, 5) for m in (1, 2, 5)
             if min(times) / 1.5 <= m * 10.0 ** e <= max(times) * 1.5]
    axes.set_xticks(ticks)
    axes.xaxis.set_major_formatter(ScalarFormatter())
    axes.xaxis.set_minor_formatter(NullFormatter())
    axes.set_xlabel("median ms per frame (log)")
    axes.set_ylabel("mean FLIP against ground truth" if key == "mean_flip"
                    else "RMSE against ground truth (1/255)")
    scene = result["scene"]
    axes.set_title(f"rastercli: speed against error ({scene['name']}, {scene['width']}×"
                   f"{scene['height']}, {result['machine']['threads']} threads)", fontsize=10)
    axes.grid(True, which="both", alpha=0.3)
    axes.legend()
    figure.tight_layout()
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png")
    plt.close(figure)
    from rastercli.output import atomic_write_bytes

    atomic_write_bytes(path, buffer.getvalue())

