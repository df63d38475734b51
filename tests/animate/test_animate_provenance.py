"""Frames carry what made them: --resume keeps only frames made the same way, encode refuses a
folder whose frames were made differently, and nothing ever mixes."""

import numpy as np

from rastercli import Renderer, load_scene
from rastercli.scene import override
from tests.animate.support import FPS, read, run_cli


def test_resume_with_another_mode_renders_every_frame_again(scenes, tmp_path):
    out = tmp_path / "fr"
    args = ["animate", scenes["vehicle"], "--seconds", "0.2", "--size", "160x120"]
    result = run_cli(*args, "-o", f"{out}/")
    assert result.exit_code == 0, result.output
    (out / "frame_0003.png").unlink()
    result = run_cli(*args, "--mode", "observed-area", "--resume", "-o", f"{out}/")
    assert result.exit_code == 0, result.output
    assert "kept from before" not in result.stdout and ", observed-area," in result.stdout
    renderer = Renderer(override(load_scene(scenes["vehicle"]), mode="observed-area",
                                 size=(160, 120)))
    for i in range(6):
        np.testing.assert_array_equal(read(out / f"frame_{i:04d}.png"), renderer.render(i / FPS))
