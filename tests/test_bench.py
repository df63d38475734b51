"""rastercli bench: what it measures and reports (never how fast: benchmarks are not tests)."""

import json

import numpy as np
import pytest
from click.testing import CliRunner

from rastercli import Renderer, load_scene
from rastercli.bench import pareto_front, run_bench, subdivide
from rastercli.cli import main
from rastercli.scene import override


@pytest.fixture(scope="module")
def small_result():
    scene = override(load_scene(), size=(96, 72))
    return run_bench(scene, frames=3, error_frames=2)


def test_the_result_carries_every_measurement(small_result):
    result = small_result
    names = [row["name"] for row in result["configurations"]]
    assert names == ["1spp-nearest", "4spp-nearest", "16spp-nearest",
                     "1spp-bilinear", "4spp-bilinear", "16spp-bilinear"]
    for row in result["configurations"]:
        assert row["frames"] == 3 and 0 < row["min_ms"] <= row["median_ms"]
        assert row["rmse"] >= 0 and row["psnr_db"] > 0
    assert result["ground_truth"]["samples"] == 64 and result["ground_truth"]["filter"] == "bilinear"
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
    assert len(document["configurations"]) == 6


def test_the_llvmpipe_comparison_is_carried_into_the_json(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    gl = {"machine": {"gl": "llvmpipe"}, "runs": [
        {"size": [640, 480], "frames": 60, "median_ms": {"rastercli": 4.0, "gl-unorm8": 8.0},
         "min_ms": {"rastercli": 3.5, "gl-unorm8": 7.0},
         "ratio_rastercli_over_gl": {"gl-unorm8": 0.5}}]}
    (tmp_path / "gl.json").write_text(json.dumps(gl))
    result = CliRunner().invoke(main, ["bench", "--frames", "2", "--error-frames", "1",
                                       "--size", "32x24", "--llvmpipe", "gl.json",
                                       "--json", "out.json"])
    assert result.exit_code == 0, result.output
    assert "llvmpipe at 640×480 (alternated frame by frame): rastercli 4.00 ms, GL 8.00 ms: " \
           "ratio 0.50" in result.output
    assert json.loads((tmp_path / "out.json").read_text())["llvmpipe"] == gl
    (tmp_path / "bad.json").write_text("{}")
    result = CliRunner().invoke(main, ["bench", "--frames", "2", "--llvmpipe", "bad.json"])
    assert result.exit_code == 1 and "not the JSON of tests/gl_timing.py --json" in result.output
