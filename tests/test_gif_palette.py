"""A GIF's palette comes from a sample of its frames, made before the first frame is encoded."""

import tempfile
from pathlib import Path

from rastercli.animate.writers.video import PALETTE_SAMPLE, palette_sample
from tests.animate.support import box_scene, run_cli


def test_the_sample_spreads_over_the_sequence_and_is_every_frame_of_a_short_one():
    assert palette_sample(list(range(5))) == [0, 1, 2, 3, 4]
    frames = list(range(0, 360, 2))  # 180 frames, numbered as --frames 0:360:2 numbers them
    sample = palette_sample(frames)
    assert len(sample) == PALETTE_SAMPLE == 16
    assert sample[0] == 0 and sample[-1] == 358 and sample == sorted(set(sample))
    gaps = {b - a for a, b in zip(sample, sample[1:])}
    assert gaps <= {22, 24}  # 179 steps of 2 frames in 15 gaps: 11.9 frames each


def test_a_gif_of_more_frames_than_the_sample_leaves_no_palette_behind(tmp_path):
    before = set(Path(tempfile.gettempdir()).glob("rastercli-palette-*"))
    scene = box_scene(tmp_path)
    result = run_cli("animate", scene, "--seconds", "0.7", "--size", "32x24", "-o",
                     tmp_path / "turn.gif")
    assert result.exit_code == 0, result.output
    assert "(21 frames," in result.stdout
    assert set(Path(tempfile.gettempdir()).glob("rastercli-palette-*")) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box.obj", "box.toml", "turn.gif"]
