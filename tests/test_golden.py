"""Golden images of the default scene (tests/golden/cases.toml), held to the golden bar of
tests/bars.py: every pixel within 1/255, PSNR ≥ 90 dB, no bias.

On failure the actual image and a heat map of the difference are written to test-output/golden/
(or $RASTERCLI_TEST_OUTPUT/golden/), and the failure names them.
"""

import numpy as np
import pytest
from PIL import Image

from rastercli.compare import heat_map
from tests.golden_cases import FAILURE_DIR, GOLDEN_DIR, cases, judge, render_case

CASES = cases()


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden(name):
    golden_path = GOLDEN_DIR / f"{name}.png"
    assert golden_path.exists(), f"no golden for {name}: review one with `make golden`"
    expected = np.asarray(Image.open(golden_path).convert("RGB"))
    actual = render_case(CASES[name])
    ok, line = judge(expected, actual)
    if not ok:
        FAILURE_DIR.mkdir(parents=True, exist_ok=True)
        Image.fromarray(actual).save(FAILURE_DIR / f"{name}.actual.png")
        if expected.shape == actual.shape:
            Image.fromarray(heat_map(expected, actual)).save(FAILURE_DIR / f"{name}.diff.png")
        pytest.fail(f"{name}: {line}. Actual and diff: {FAILURE_DIR}/{name}.actual.png, "
                    f"{name}.diff.png")


def test_every_golden_file_has_a_case():
    assert sorted(p.stem for p in GOLDEN_DIR.glob("*.png")) == sorted(CASES)
