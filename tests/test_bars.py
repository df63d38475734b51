"""Each bar of tests/bars.py rejects a deliberately broken render, and passes the real one.

The broken renders are rastercli's own frame of the default scene (combined, t = 0), broken after
the fact: every channel +2/255 or +1/255 (what the old bars let through: 42 dB and no pixel over
2/255), the picture moved down by one row, one row moved one pixel sideways, and a render with a
perturbed shininess. Each is held against what the bar compares with: the golden image, the
independent reference, OpenGL. How small a shininess change each bar sees is measured: the
golden bar ×1.002 (25.05 fails at 83.7 dB), the reference bar ×1.01 (76.5 dB, bias -0.0019/255),
the OpenGL bar ×1.1 (bias -0.014/255, 99.981 % within 2/255; ×1.04 passes it, inside the
noise of GL's own texel-boundary pixels).
"""

import dataclasses

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, load_scene
from tests.bars import GL_DEFAULT, GOLDEN, REFERENCE
from tests.golden_cases import GOLDEN_DIR
from tests.helpers import reference_of, require_gl


def plus(image: np.ndarray, steps: int) -> np.ndarray:
    return np.clip(image.astype(np.int16) + steps, 0, 255).astype(np.uint8)


def moved_down(image: np.ndarray) -> np.ndarray:
    moved = image.copy()
    moved[1:] = image[:-1]
    return moved


def one_row_sideways(image: np.ndarray) -> np.ndarray:
    """The row through the middle of the vehicle, one pixel to the right."""
    moved = image.copy()
    row = image.shape[0] // 2
    moved[row, 1:] = image[row, :-1]
    return moved


BREAKAGES = {"plus-2": lambda im: plus(im, 2), "plus-1": lambda im: plus(im, 1),
             "minus-1": lambda im: plus(im, -1), "moved-down": moved_down,
             "one-row-sideways": one_row_sideways}


@pytest.fixture(scope="module")
def scene():
    return load_scene()


@pytest.fixture(scope="module")
def rendered(scene):
    return Renderer(scene).render(0.0)


SHININESS_FACTORS = {"golden": 1.002, "reference": 1.01, "gl": 1.1}


def with_shininess(scene, factor):
    shading = dataclasses.replace(scene.shading, shininess=scene.shading.shininess * factor)
    return dataclasses.replace(scene, shading=shading)


@pytest.fixture(scope="module")
def golden():
    return np.asarray(Image.open(GOLDEN_DIR / "combined-t0.png").convert("RGB"))


@pytest.fixture(scope="module")
def reference(scene):
    return reference_of(scene, 0.0)


@pytest.fixture(scope="module")
def gl_image(scene):
    from tests import gl_oracle

    require_gl("the OpenGL bar")
    renderer = gl_oracle.GLRenderer(scene)
    yield renderer.render(0.0)
    renderer.release()


@pytest.fixture(params=["golden", "reference", "gl"])
def bar_and_expected(request):
    bar = {"golden": GOLDEN, "reference": REFERENCE, "gl": GL_DEFAULT}[request.param]
    fixture = {"golden": "golden", "reference": "reference", "gl": "gl_image"}[request.param]
    return bar, request.getfixturevalue(fixture), SHININESS_FACTORS[request.param]


def test_the_real_render_passes(bar_and_expected, rendered):
    bar, expected, _ = bar_and_expected
    bar.check(expected, rendered)


@pytest.mark.parametrize("breakage", sorted(BREAKAGES))
def test_a_broken_render_fails(bar_and_expected, rendered, breakage):
    bar, expected, _ = bar_and_expected
    failures = bar.failures(expected, BREAKAGES[breakage](rendered))
    assert failures, f"the {bar.name} bar lets {breakage} through"


def test_a_perturbed_shininess_fails(bar_and_expected, scene):
    bar, expected, factor = bar_and_expected
    perturbed = Renderer(with_shininess(scene, factor)).render(0.0)
    assert bar.failures(expected, perturbed), f"the {bar.name} bar lets shininess × {factor} through"


def test_a_uniform_bias_fails_on_the_bias_alone_where_psnr_cannot_see_it():
    # +1/255 on 3 % of the pixels, all in one direction: PSNR 63 dB, within 1/255 everywhere,
    # but a mean signed difference of 0.03/255.
    expected = np.full((100, 100, 3), 128, np.uint8)
    actual = expected.copy()
    actual[:3] += 1
    loose = dataclasses.replace(REFERENCE, min_share_within=0.9, min_psnr_db=60.0)
    assert loose.failures(expected, actual) == [
        "bias (+0.03000, +0.03000, +0.03000)/255 beyond ±0.001/255"]
