"""The ordinary OpenGL program of the speed comparison (tests/gl_ordinary.py) draws the picture
rastercli draws, within tests/bars.py's GL_ORDINARY bars: run as a program of its own (its EGL
context stays apart from the oracle's), one PNG per case.

Skips, with the reason, where no EGL context can be made; under CI (CI set) that is a failure.
"""

import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.scene import override
from tests.bars import GL_ORDINARY, GL_ORDINARY_FILTERED
from tests.helpers import REPO, TEXTURED, require_gl
CASES = {  # the scene, its render settings (command-line overrides of both), the bar
    "default": ("default", {}, GL_ORDINARY),
    "textured": (str(TEXTURED), {}, GL_ORDINARY),
    "textured-trilinear-msaa4": (str(TEXTURED), {"filter": "trilinear", "msaa": 4},
                                 GL_ORDINARY_FILTERED),
}


@pytest.fixture(scope="module")
def gl_available():
    require_gl("the ordinary OpenGL program")


def ordinary_frame(tmp_path, scene: str, settings: dict, t: float) -> np.ndarray:
    path = tmp_path / "ordinary.png"
    command = [sys.executable, "-m", "tests.gl_ordinary", scene, "--size", "640x480",
               "--time", str(t), "-o", str(path)]
    for key, value in settings.items():
        command += [f"--{key}", str(value)]
    done = subprocess.run(command, capture_output=True, text=True, cwd=REPO)
    assert done.returncode == 0, done.stderr
    return np.asarray(Image.open(path).convert("RGB"))


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_ordinary_program_draws_what_rastercli_draws(gl_available, tmp_path, name):
    scene_name, settings, bar = CASES[name]
    scene = override(load_scene(None if scene_name == "default" else scene_name),
                     size=(640, 480), **settings)
    bar.check(ordinary_frame(tmp_path, scene_name, settings, 0.5), Renderer(scene).render(0.5))
