"""A pytest helper: assert that a render matches its golden image, with a short message."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from rastercli.compare.files import PASS, UPDATED, compare_files
from rastercli.compare.metrics import Thresholds
from rastercli.output import write_png

# Set to 1 to accept every render that differs as its golden (goldens are never written else).
UPDATE_VARIABLE = "RASTERCLI_UPDATE_GOLDEN"


def assert_matches_golden(actual: np.ndarray, golden: str | Path, *,
                          thresholds: Thresholds | None = None, preset: str = "same-renderer",
                          output_dir: str | Path | None = None) -> None:
    """Raise AssertionError, with one short paragraph, unless the (H, W, 3 or 4) uint8 image
    `actual` passes against the golden PNG file (thresholds, else the named preset).

    The render and its heat map are written to output_dir (default: beside the golden, as
    NAME.actual.png and NAME.diff.png) only when it fails. With RASTERCLI_UPDATE_GOLDEN=1 in
    the environment a failing or missing golden is replaced by the render instead."""
    __tracebackhide__ = True  # pytest: show the test's line, not this helper's
    golden = Path(golden)
    folder = Path(output_dir) if output_dir is not None else golden.parent
    rendered = folder / f"{golden.stem}.actual.png"
    write_png(rendered, np.ascontiguousarray(actual, dtype=np.uint8))
    limits = thresholds if thresholds is not None else Thresholds.preset(preset)
    update = os.environ.get(UPDATE_VARIABLE) == "1"
    if not golden.exists() and not update:
        rendered_note = f"the render is in {rendered}"
        raise AssertionError(f"no golden image {golden}: {rendered_note}; run with "
                             f"{UPDATE_VARIABLE}=1 to accept it")
    result = compare_files(golden, rendered, limits, diff=folder / f"{golden.stem}.diff.png",
                           update=update, diff_on_failure=True)
    if result.status in (PASS, UPDATED):
        rendered.unlink()
        return
    raise AssertionError(f"{result.line()}. Accept it as the golden with {UPDATE_VARIABLE}=1.")
