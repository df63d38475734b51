"""Golden images of the default scene (tests/golden/cases.toml), compared with a tight tolerance.

On failure the actual image and a heat map of the difference are written to test-output/golden/
(or $RASTERCLI_TEST_OUTPUT/golden/), and the failure names them.
"""

import numpy as np
import pytest
from PIL import Image

from rastercli.compare import heat_map
from tests.golden_cases import FAILURE_DIR, GOLDEN_DIR, MAX_SHARE_OVER, TOLERANCE, cases, \
    judge, render_case

CASES = cases()


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden(name):
    golden_path = GOLDEN_DIR / f"{name}.png"
    assert golden_path.exists(), f"no golden for {name}: review one with `make golden`"
    expected = np.asarray(Image.open(golden_path).convert("RGB"))
    actual = render_case(CASES[name])
    ok, result = judge(expected, actual)
    if not ok:
        FAILURE_DIR.mkdir(parents=True, exist_ok=True)
        Image.fromarray(actual).save(FAILURE_DIR / f"{name}.actual.png")
        if expected.shape == actual.shape:
            Image.fromarray(heat_map(expected, actual)).save(FAILURE_DIR / f"{name}.diff.png")
        pytest.fail(f"{name}: {result.summary()}; allowed {100 * MAX_SHARE_OVER:.1f} % over "
                    f"{TOLERANCE}/255. Actual and diff: {FAILURE_DIR}/{name}.actual.png, "
                    f"{name}.diff.png")


def test_every_golden_file_has_a_case():
    assert sorted(p.stem for p in GOLDEN_DIR.glob("*.png")) == sorted(CASES)
