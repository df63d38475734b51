"""Review and accept golden images: `python tools/golden.py review|accept`.

review: render every case of tests/golden/cases.toml into golden-review/ and say how each differs
from its golden. accept: copy the reviewed candidates over the goldens. Accepting is a separate,
deliberate step: look at the candidates (and their .diff.png) first.
"""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

import numpy as np
from PIL import Image

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from rastercli.compare import heat_map  # noqa: E402
from tests.golden_cases import GOLDEN_DIR, REVIEW_DIR, cases, judge, render_case  # noqa: E402


def review() -> int:
    REVIEW_DIR.mkdir(exist_ok=True)
    for stale in REVIEW_DIR.glob("*.png"):
        stale.unlink()
    changed = 0
    for name, case in sorted(cases().items()):
        actual = render_case(case)
        Image.fromarray(actual).save(REVIEW_DIR / f"{name}.png")
        golden = GOLDEN_DIR / f"{name}.png"
        if not golden.exists():
            print(f"{name}: new")
            changed += 1
            continue
        expected = np.asarray(Image.open(golden).convert("RGB"))
        if expected.shape != actual.shape:
            print(f"{name}: size changed")
            changed += 1
            continue
        ok, line = judge(expected, actual)
        if not np.array_equal(expected, actual):
            Image.fromarray(heat_map(expected, actual)).save(REVIEW_DIR / f"{name}.diff.png")
            changed += 1
        print(f"{name}: {'within tolerance' if ok else 'FAILS'}: {line}")
    print(f"{changed} candidate(s) differ; they are in {REVIEW_DIR}. Look at them, then "
          f"`make golden-accept` to replace the goldens.")
    return 0


def accept() -> int:
    names = sorted(cases())
    missing = [n for n in names if not (REVIEW_DIR / f"{n}.png").exists()]
    if missing:
        print(f"no reviewed candidate for {', '.join(missing)}: run `make golden` first")
        return 1
    for name in names:
        shutil.copyfile(REVIEW_DIR / f"{name}.png", GOLDEN_DIR / f"{name}.png")
    print(f"replaced {len(names)} goldens in {GOLDEN_DIR}; commit them with a message that says why")
    return 0


if __name__ == "__main__":
    command = sys.argv[1] if len(sys.argv) > 1 else ""
    if command not in ("review", "accept"):
        print(__doc__)
        sys.exit(2)
    sys.exit(review() if command == "review" else accept())
