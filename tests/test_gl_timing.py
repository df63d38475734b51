"""tests/gl_timing.py end to end on a tiny frame: what it records, never how fast anything is."""

import json
import os
import statistics

import pytest
from click.testing import CliRunner

from rastercli.cli import main as rastercli_main
from tests import gl_timing
from tests.helpers import TEXTURED, require_gl


@pytest.fixture(scope="module")
def document(tmp_path_factory):
    require_gl("the OpenGL timing check")
    path = tmp_path_factory.mktemp("timing") / "gl.json"
    assert gl_timing.main(["default", str(TEXTURED), "--sizes", "16x12", "--frames", "3",
                           "--warmup", "1", "--rounds", "2", "--threads", "1", "--with-oracle",
                           "--json", str(path)]) == 0
    return path


def test_each_renderer_runs_in_its_own_process_per_round_with_the_same_threads(document):
    data = json.loads(document.read_text())
    assert data["machine"]["cores"] == os.cpu_count() and data["machine"]["cpu"]
    assert data["machine"]["NUMBA_NUM_THREADS"] == data["machine"]["LP_NUM_THREADS"] == 1
    assert data["command"].startswith(f"python tests/gl_timing.py default {TEXTURED}")
    assert [(run["scene"], run["size"]) for run in data["runs"]] == [
        ("default", [16, 12]), (str(TEXTURED), [16, 12])]
    assert [run["triangles"] for run in data["runs"]][1] == 12096
    pids = [r[name]["pid"] for run in data["runs"] for r in run["rounds"]
            for name in ("rastercli", "llvmpipe", "oracle")]
    assert len(set(pids)) == len(pids) == 12 and os.getpid() not in pids
    for run in data["runs"]:
        assert run["threads"] == {"rastercli": 1, "llvmpipe": "1"}
        assert run["gl"].startswith("tests/gl_ordinary.py on ")
        assert run["oracle_gl"].startswith("tests/gl_oracle.py on ")
        assert len(run["rounds"]) == 2 and run["frames"] == 3
        medians = run["median_ms"]
        ratios = [r["rastercli"]["median_ms"] / r["llvmpipe"]["median_ms"] for r in run["rounds"]]
        assert run["round_ratios"] == ratios and run["ratio_range"] == [min(ratios), max(ratios)]
        assert run["ratio_rastercli_over_llvmpipe"] == statistics.median(ratios)
        for name in ("rastercli", "llvmpipe", "oracle"):
            rounds = [r[name]["median_ms"] for r in run["rounds"]]
            assert min(rounds) <= medians[name] <= max(rounds)
            assert all(0 < r[name]["min_ms"] <= r[name]["median_ms"] for r in run["rounds"])


def test_bench_carries_it_into_its_table(document, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    result = CliRunner().invoke(rastercli_main, ["bench", "--frames", "2", "--error-frames", "1",
                                                 "--size", "16x12", "--llvmpipe", str(document)])
    assert result.exit_code == 0, result.output
    assert "llvmpipe, each renderer in its own process with 1 thread(s), rounds alternated" \
        in result.output
    assert "default 16×12, 2 rounds: rastercli" in result.output


def test_an_option_rastercli_does_not_take_is_refused_before_any_timing():
    with pytest.raises(SystemExit, match="--filter cubic"):
        gl_timing.main(["--sizes", "16x12", "--filter", "cubic"])
