"""The golden cases of tests/golden/cases.toml: how each is rendered and judged.

Shared by tests/test_golden.py and tools/golden.py (`make golden`, `make golden-accept`).
"""

from __future__ import annotations

import dataclasses
import os
import tomllib
from pathlib import Path

import numpy as np

from rastercli import Renderer, load_scene
from rastercli.scene import override
from tests.bars import GOLDEN

GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
REPO = GOLDEN_DIR.parent.parent
# Where a failing golden test leaves the actual image and the diff.
FAILURE_DIR = Path(os.environ.get("RASTERCLI_TEST_OUTPUT", REPO / "test-output")) / "golden"
REVIEW_DIR = REPO / "golden-review"

_KEYS = {"scene", "mode", "normal_map", "rotate", "size", "time", "samples", "sample_grid",
         "filter", "max_anisotropy", "specular_aa", "lod_bias", "msaa", "centroid"}


def cases() -> dict[str, dict]:
    table = tomllib.loads((GOLDEN_DIR / "cases.toml").read_text())
    for name, case in table.items():
        unknown = set(case) - _KEYS
        if unknown:
            raise ValueError(f"cases.toml: [{name}]: unknown keys {sorted(unknown)}")
    return table


def render_case(case: dict) -> np.ndarray:
    scene_path = case.get("scene")
    scene = load_scene(GOLDEN_DIR / scene_path if scene_path else None)
    size = tuple(case["size"]) if "size" in case else None
    scene = override(scene, mode=case.get("mode"), normal_map=case.get("normal_map"),
                     rotate=case.get("rotate"), size=size, samples=case.get("samples"),
                     filter=case.get("filter"), msaa=case.get("msaa"),
                     max_anisotropy=case.get("max_anisotropy"),
                     specular_aa=case.get("specular_aa"), lod_bias=case.get("lod_bias"),
                     centroid=case.get("centroid"))
    if "sample_grid" in case:
        scene = dataclasses.replace(scene, render=dataclasses.replace(
            scene.render, sample_grid=case["sample_grid"]))
    return Renderer(scene).render(case.get("time", 0.0))


def judge(expected: np.ndarray, actual: np.ndarray) -> tuple[bool, str]:
    """Whether `actual` holds the golden bar (tests/bars.py) against the golden `expected`, and
    one line with every metric and what fails. The renderer is deterministic; the bar leaves
    room for another CPU's libm in the last bit of a few channels."""
    return GOLDEN.judge(expected, actual)
