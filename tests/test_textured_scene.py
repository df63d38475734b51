"""scenes/textured/: the benchmark scene with four 1024² maps (tools/make_textured_scene.py)."""

import math

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.scene import TEXTURE_KINDS, override
from tests.helpers import TEXTURED as SCENE


def test_it_has_four_distinct_1024_maps():
    scene = load_scene(SCENE)
    images = [np.asarray(Image.open(scene.texture_path(kind)).convert("RGB"))
              for kind in TEXTURE_KINDS]
    assert all(image.shape == (1024, 1024, 3) for image in images)
    assert all(len(np.unique(image.reshape(-1, 3), axis=0)) > 1 for image in images)
    assert len({image.tobytes() for image in images}) == 4


@pytest.mark.parametrize("turn", range(4))
def test_the_model_covers_200000_pixels_at_1080p_at_every_yaw(turn):
    # Counted exactly at the full size (depth mode: coverage does not depend on the mode),
    # every eighth of a half turn (the rover is the same turned by 180°); the fewest, 416,759,
    # is at 45°.
    scene = override(load_scene(SCENE), size=(1920, 1080), mode="depth")
    t = turn * (2 * math.pi / 8) / scene.vehicle.rotation_speed
    covered = int((Renderer(scene).render_frame(t).triangle_ids >= 0).sum())
    assert covered >= 200_000, covered


def test_every_mode_renders_with_the_maps():
    scene = override(load_scene(SCENE), size=(96, 54))
    images = {mode: Renderer(override(scene, mode=mode)).render(0.0)
              for mode in ("observed-area", "diffuse", "specular", "combined")}
    assert len({image.tobytes() for image in images.values()}) == 4
    unmapped = Renderer(override(scene, normal_map=False)).render(0.0)
    assert not np.array_equal(unmapped, images["combined"])
