"""rastercli bench: what it measures and reports (never how fast: benchmarks are not tests)."""

import json
import sys

import numpy as np
import pytest
from click.testing import CliRunner

import rastercli.bench
from rastercli import Renderer, load_scene
from rastercli.bench import (accepts, configurations_for, error_times, pareto_front, run_bench,
                             subdivide, temporal_rmse)
from rastercli.cli import main
from rastercli.scene import override
from tests.helpers import write_obj


@pytest.fixture(scope="module")
def small_result():
    scene = override(load_scene(), size=(96, 72))
    return run_bench(scene, frames=3, error_frames=2)


def test_the_result_carries_every_measurement(small_result):
    result = small_result
    names = [row["name"] for row in result["configurations"]]
    assert names == [c.name for c in configurations_for(load_scene())]
    assert names[:6] == ["1spp-nearest", "4spp-nearest", "16spp-nearest",
                         "1spp-bilinear", "4spp-bilinear", "16spp-bilinear"]
    for row in result["configurations"]:
        assert row["frames"] == 3 and 0 < row["min_ms"] <= row["median_ms"]
        assert row["rmse"] >= 0 and row["psnr_db"] > 0 and row["temporal_rmse"] > 0
    truth = result["ground_truth"]
    assert truth["samples"] == 64 and truth["filter"] == "bilinear" and truth["frames"] == 4
    assert set(result["stages_ms"]) == {"vertex", "setup", "raster", "shade"}
    assert set(result["modes"]) == {"observed-area", "diffuse", "specular", "combined", "depth"}
    machine = result["machine"]
    assert machine["threads"] >= 1 and machine["numba"] and machine["rastercli"]
    assert result["scene"] == {"name": "default", "width": 96, "height": 72,
                               "triangles": Renderer(load_scene()).mesh.triangle_count}


def test_more_samples_and_bilinear_come_closer_to_the_ground_truth(small_result):
    rmse = {row["name"]: row["rmse"] for row in small_result["configurations"]}
    assert rmse["16spp-bilinear"] < rmse["4spp-bilinear"] < rmse["1spp-bilinear"]
    assert rmse["16spp-nearest"] < rmse["1spp-nearest"]
    assert rmse["16spp-bilinear"] < rmse["16spp-nearest"]


def test_configurations_follow_what_the_scene_accepts():
    scene = load_scene()
    names = [c.name for c in configurations_for(scene)]
    for count in (2, 4, 8):
        assert accepts(scene, msaa=count) and f"msaa{count}-nearest" in names
    assert accepts(scene, filter="trilinear") and "1spp-trilinear" in names
    anisotropic = [n for n in names if "anisotropic" in n and "centroid" not in n]
    assert anisotropic == [f"{coverage}-anisotropic{probes}{aa}" for aa in ("", "-toksvig")
                           for coverage in ("1spp", "msaa4") for probes in (4, 8, 16)]
    assert [n for n in names if "lod" in n] == ["1spp-trilinear-lod-1", "msaa4-trilinear-lod-1"]
    assert [n for n in names if "centroid" in n] == [
        "msaa2-bilinear-centroid", "msaa4-bilinear-centroid", "msaa8-bilinear-centroid",
        "msaa4-anisotropic16-centroid"]
    centroid = next(c for c in configurations_for(scene) if c.name == "msaa4-bilinear-centroid")
    assert centroid.settings() == {"samples": 1, "filter": "bilinear", "msaa": 4,
                                   "centroid": True}
    configuration = next(c for c in configurations_for(scene) if c.name == anisotropic[-1])
    assert configuration.settings() == {"samples": 1, "filter": "anisotropic", "msaa": 4,
                                        "max_anisotropy": 16, "specular_aa": "toksvig"}
    assert not accepts(scene, msaa=3) and not accepts(scene, filter="cubic")
    assert accepts(scene, filter="bilinear", samples=16)


def test_error_frames_come_in_pairs_one_frame_apart():
    assert error_times(60, 2) == pytest.approx([0.0, 1 / 30, 1.0, 1.0 + 1 / 30])


def test_configurations_are_timed_in_rounds_each_in_turn(monkeypatch):
    """A slow stretch of a shared machine must slow every configuration alike: each round
    times every configuration, and over the rounds each renders every timed frame once."""
    calls = []

    class Recording:
        def __init__(self, scene):
            self.name = scene.render.msaa

        def render(self, t):
            calls.append((self.name, round(t * 30)))
            return np.zeros((2, 2, 3), np.uint8)

    configurations = [c for c in configurations_for(load_scene()) if c.name in
                      ("msaa2-nearest", "msaa4-nearest")]
    monkeypatch.setattr(rastercli.bench, "configurations_for", lambda scene: configurations)
    monkeypatch.setattr(rastercli.bench, "Renderer", Recording)
    monkeypatch.setattr(rastercli.bench, "TIMING_ROUNDS", 3)
    rows, _ = rastercli.bench.measure_configurations(load_scene(), 6, 1, lambda _: None)
    assert [row["frames"] for row in rows] == [6, 6]
    truth_and_warm_up = 2 + 2  # the truth's pair (its msaa is the scene's), one each to warm up
    timed = calls[truth_and_warm_up:truth_and_warm_up + 3 * 2 * 3]
    # Round k: an untimed first frame, then frames k and k + 3, for msaa 2 and then msaa 4.
    assert timed == [(msaa, frame) for k in range(3) for msaa in (2, 4)
                     for frame in (k, k, k + 3)]


def test_temporal_error_is_the_change_against_the_truths_change():
    truth = [np.full((2, 4, 3), 100, np.uint8), np.full((2, 4, 3), 110, np.uint8)]
    assert temporal_rmse([t.copy() for t in truth], truth) == 0.0
    # A constant bias in every frame changes nothing from frame to frame.
    assert temporal_rmse([t + 2 for t in truth], truth) == 0.0
    # A frame that does not move while the truth brightens by 10: the whole change is missed.
    assert temporal_rmse([truth[0], truth[0]], truth) == pytest.approx(10.0)
    # One channel of one pixel flickers by 6 of 24 values: sqrt(36 / 24).
    flicker = truth[1].copy()
    flicker[1, 2, 0] += 6
    assert temporal_rmse([truth[0], flicker], truth) == pytest.approx(np.sqrt(36 / 24))
    # Pairs are (0, 1) and (2, 3): the jump from frame 1 to 2 is not a step of the run.
    assert temporal_rmse([truth[0], truth[1], truth[0], truth[1]], truth * 2) == 0.0


def test_pareto_front():
    rows = [{"name": "a", "median_ms": 1, "rmse": 5}, {"name": "b", "median_ms": 2, "rmse": 6},
            {"name": "c", "median_ms": 3, "rmse": 1}, {"name": "d", "median_ms": 3, "rmse": 2}]
    assert pareto_front(rows, "rmse") == ["a", "c"]


def test_subdivision_quadruples_and_stays_watertight():
    mesh = Renderer(load_scene()).mesh
    finer = subdivide(mesh)
    assert finer.triangle_count == 4 * mesh.triangle_count
    # Every edge of a closed-up region is shared: subdividing adds one vertex per unique edge.
    edges = np.sort(np.concatenate([mesh.triangles[:, [0, 1]], mesh.triangles[:, [1, 2]],
                                    mesh.triangles[:, [2, 0]]]), axis=1)
    assert finer.vertex_count == mesh.vertex_count + len(np.unique(edges, axis=0))
    scene = override(load_scene(), size=(64, 48), mode="observed-area")
    coarse = Renderer(scene).render(0.3)
    fine = Renderer(scene, mesh=finer).render(0.3)
    # The same surface: silhouettes agree but for pixels whose centre lies within the snap of
    # an edge, and normals interpolate alike.
    assert np.mean(np.abs(coarse.astype(int) - fine.astype(int)).max(axis=-1) > 8) < 0.02


def test_the_command_writes_its_json(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(main, ["bench", "--frames", "2", "--error-frames", "1",
                                       "--size", "48x36", "--json", "out.json"])
    assert result.exit_code == 0, result.output
    assert "1spp-nearest" in result.output and "wrote out.json" in result.output
    document = json.loads((tmp_path / "out.json").read_text())
    names = [row["name"] for row in document["configurations"]]
    assert len(names) == 36 and names[:6] == ["1spp-nearest", "4spp-nearest", "16spp-nearest",
                                              "1spp-bilinear", "4spp-bilinear", "16spp-bilinear"]
    assert {"1spp-trilinear", "msaa2-nearest", "msaa4-trilinear", "msaa8-bilinear",
            "1spp-anisotropic4", "msaa4-anisotropic16-toksvig", "1spp-trilinear-lod-1",
            "msaa4-trilinear-lod-1"} <= set(names)
    row = next(r for r in document["configurations"] if r["name"] == "msaa4-anisotropic8-toksvig")
    assert (row["filter"], row["msaa"], row["max_anisotropy"], row["specular_aa"]) == (
        "anisotropic", 4, 8, "toksvig")
    row = next(r for r in document["configurations"] if r["name"] == "msaa4-bilinear-centroid")
    assert (row["filter"], row["msaa"], row["centroid"]) == ("bilinear", 4, True)


def _round(rastercli_ms, gl_ms):
    return {"rastercli": {"median_ms": rastercli_ms, "min_ms": rastercli_ms,
                          "other_processes_cpu_share": 0.0},
            "llvmpipe": {"median_ms": gl_ms, "min_ms": gl_ms, "other_processes_cpu_share": 0.0}}


def test_the_llvmpipe_comparison_is_carried_into_the_json(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    gl = {"method": "own process per renderer per round, rounds alternated",
          "command": "python tests/gl_timing.py --sizes 640x480",
          "machine": {"cpu": "Some CPU", "cores": 2, "threads": 2, "NUMBA_NUM_THREADS": 2,
                      "LP_NUM_THREADS": 2},
          "runs": [{"scene": "default", "size": [640, 480], "options": {"msaa": None,
                                                                          "filter": None},
                    "triangles": 23952, "frames": 60, "warmup": 5,
                    "rounds": [_round(4.0, 3.0), _round(4.5, 3.3), _round(4.2, 3.1)],
                    "median_ms": {"rastercli": 4.2, "llvmpipe": 3.1},
                    "ratio_rastercli_over_llvmpipe": 4.2 / 3.1,
                    "round_ratios": [4.0 / 3.0, 4.5 / 3.3, 4.2 / 3.1], "gl": "llvmpipe"}]}
    (tmp_path / "gl.json").write_text(json.dumps(gl))
    result = CliRunner().invoke(main, ["bench", "--frames", "2", "--error-frames", "1",
                                       "--size", "32x24", "--llvmpipe", "gl.json",
                                       "--json", "out.json"])
    assert result.exit_code == 0, result.output
    assert "llvmpipe, each renderer in its own process with 2 thread(s), rounds alternated " \
           "(python tests/gl_timing.py --sizes 640x480):" in result.output
    assert "  default 640×480, 3 rounds: rastercli 4.20 ms (4.00–4.50), llvmpipe 3.10 ms " \
           "(3.00–3.30): ratio 1.35" in result.output
    assert json.loads((tmp_path / "out.json").read_text())["llvmpipe"] == gl
    # The one-process format of before is refused, as is anything else.
    old = {"machine": {"gl": "llvmpipe"}, "runs": [
        {"size": [640, 480], "median_ms": {"rastercli": 4.0, "gl-unorm8": 8.0}}]}
    for name, document in (("bad.json", {}), ("old.json", old)):
        (tmp_path / name).write_text(json.dumps(document))
        result = CliRunner().invoke(main, ["bench", "--frames", "2", "--llvmpipe", name])
        assert result.exit_code == 1 and "not the JSON of tests/gl_timing.py --json" \
            in result.output


@pytest.fixture
def no_work(monkeypatch):
    """Makes any measurement fail the test: what is checked before work must fail first."""
    def measured(*args, **kwargs):
        pytest.fail("the bench started measuring before its checks failed")

    monkeypatch.setattr(rastercli.bench, "measure_configurations", measured)


def test_a_map_a_mode_needs_that_cannot_be_read_fails_before_any_work(tmp_path, monkeypatch,
                                                                    no_work):
    # Observed area with the normal map off reads no map: the bench's own runs would pass, and
    # its diffuse mode row needs the diffuse map, which is no image.
    monkeypatch.chdir(tmp_path)
    write_obj(tmp_path / "tri.obj", [(-1, -1, 4), (1, -1, 4), (0, 1, 4)], [[0, 2, 1]])
    (tmp_path / "fake.png").write_text("not a png")
    (tmp_path / "s.toml").write_text('version = 1\n[vehicle]\nmesh = "tri.obj"\n'
                                     '[vehicle.textures]\ndiffuse = "fake.png"\n'
                                     '[shading]\nmode = "observed-area"\nnormal_map = false\n')
    result = CliRunner().invoke(main, ["bench", "s.toml", "--frames", "2", "--size", "16x16"])
    assert result.exit_code == 1, result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "vehicle.textures.diffuse" in lines[0] \
        and "fake.png" in lines[0], result.output


def test_plot_without_matplotlib_fails_before_any_work(tmp_path, monkeypatch, no_work):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib raises ImportError
    result = CliRunner().invoke(main, ["bench", "--frames", "2", "--size", "16x16",
                                       "--plot", "p.png"])
    assert result.exit_code == 1, result.output
    assert result.output.strip() == "Error: --plot needs matplotlib: pip install " \
                                    "'rastercli[bench]'"
    assert not (tmp_path / "p.png").exists()
