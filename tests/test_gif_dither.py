"""A GIF's frames mapped to its palette (rastercli.kernels.dither, animate.writers.gif): the
Floyd–Steinberg of the docstrings, pixel for pixel, against a plain Python one; the changed
rectangle; transparency; and a failure while mapping that stops ffmpeg instead of hanging."""

import numpy as np
import pytest

from rastercli.animate.writers import changed_box
from rastercli.animate.writers.gif import PALETTE_ENTRIES, PaletteFrames
from rastercli.kernels.dither import (ALPHA_THRESHOLD, CELL_BITS, CELLS_PER_SIDE, UNKNOWN,
                                      _nearest_to_centre, dither_rectangle)
from tests.animate.support import box_scene, run_cli


def reference_entry(palette: np.ndarray, r: int, g: int, b: int) -> int:
    """The palette entry nearest to the centre of the cell of (r, g, b), lowest index of equals."""
    side = 1 << CELL_BITS
    centre = np.array([(v >> CELL_BITS) * side + (side - 1) / 2 for v in (r, g, b)])
    distances = ((palette - centre) ** 2).sum(axis=1)
    return int(np.flatnonzero(distances == distances.min())[0])


def truncated(x: int) -> int:
    return int(x / 16)  # toward zero


def reference_dither(image, indices, box, palette, transparent):
    """Floyd–Steinberg as dither_rectangle's docstring says it, one pixel at a time."""
    top, left, bottom, right = box
    error = {}
    for y in range(top, bottom):
        for x in range(left, right):
            if image.shape[2] == 4 and image[y, x, 3] < ALPHA_THRESHOLD:
                indices[y, x] = transparent
                continue
            carried = error.get((y, x), (0, 0, 0))
            value = [min(max(int(image[y, x, c]) + carried[c], 0), 255) for c in range(3)]
            p = reference_entry(palette, *value)
            indices[y, x] = p
            for dy, dx, weight in ((0, 1, 7), (1, -1, 3), (1, 0, 5), (1, 1, 1)):
                if top <= y + dy < bottom and left <= x + dx < right:
                    old = error.get((y + dy, x + dx), (0, 0, 0))
                    error[y + dy, x + dx] = tuple(
                        old[c] + truncated(weight * (value[c] - int(palette[p, c])))
                        for c in range(3))


def random_palette(rng, count):
    return rng.integers(0, 256, (count, 3)).astype(np.int64)


def palette_of(data: bytes) -> np.ndarray:
    """The RGBA entries (256, 4) uint8 at the end of a pal8 frame, as ffmpeg reads them (one
    0xAARRGGBB uint32 each, in native order)."""
    argb = np.frombuffer(data[-4 * PALETTE_ENTRIES:], np.uint32)
    return np.stack([(argb >> shift) & 0xFF for shift in (16, 8, 0, 24)],
                    axis=-1).astype(np.uint8)


def fresh_table():
    return np.full(CELLS_PER_SIDE ** 3, UNKNOWN, np.int16)


def test_a_cell_takes_the_entry_nearest_its_centre():
    rng = np.random.default_rng(5)
    palette = random_palette(rng, 40)
    palette[7] = palette[3]  # equal entries: the lower index
    for cell in rng.integers(0, CELLS_PER_SIDE ** 3, 300):
        r, g, b = (cell // CELLS_PER_SIDE ** 2, cell // CELLS_PER_SIDE % CELLS_PER_SIDE,
                   cell % CELLS_PER_SIDE)
        side = 1 << CELL_BITS
        assert _nearest_to_centre(palette, cell) == reference_entry(palette, r * side,
                                                                    g * side, b * side)


@pytest.mark.parametrize("channels", [3, 4])
def test_the_dithering_is_the_one_the_docstring_defines(channels):
    rng = np.random.default_rng(11)
    palette = random_palette(rng, 23)
    height, width = 19, 27
    image = rng.integers(0, 256, (height, width, channels), dtype=np.uint8)
    image[4:9, 3:20, :3] = (250, 250, 5)  # a flat area far from most entries: errors travel
    if channels == 4:
        image[..., 3] = np.where(rng.random((height, width)) < 0.2, 40, 255)
        image[2, 5, 3] = ALPHA_THRESHOLD - 1
        image[2, 6, 3] = ALPHA_THRESHOLD
    box = (2, 3, 17, 25)
    expected = np.full((height, width), 200, np.uint8)
    reference_dither(image, expected, box, palette, transparent=23)
    indices = np.full((height, width), 200, np.uint8)
    dither_rectangle(image, indices, *box, palette, fresh_table(), 23)
    np.testing.assert_array_equal(indices, expected)
    assert (indices[:2] == 200).all() and (indices[:, :3] == 200).all()  # outside: untouched
    if channels == 4:
        assert indices[2, 5] == 23 and indices[2, 6] != 23


def test_a_flat_colour_between_two_entries_keeps_its_mean():
    palette = np.array([[0, 0, 0], [100, 100, 100], [200, 200, 200]], np.int64)
    image = np.full((40, 60, 3), 130, np.uint8)
    indices = np.zeros((40, 60), np.uint8)
    dither_rectangle(image, indices, 0, 0, 40, 60, palette, fresh_table(), 0)
    assert set(np.unique(indices)) == {1, 2}
    assert abs(palette[indices, 0].mean() - 130) < 1.0


def test_changed_box_is_the_smallest_rectangle_of_changed_pixels():
    rng = np.random.default_rng(2)
    for channels in (3, 4):
        previous = rng.integers(0, 256, (30, 41, channels), dtype=np.uint8)
        assert changed_box(previous, previous.copy()) is None
        image = previous.copy()
        image[7, 33, channels - 1] ^= 1  # one channel of two pixels: the last, then the first
        image[21, 4, 0] ^= 1
        assert changed_box(previous, image) == (7, 4, 22, 34)


def test_later_frames_redo_only_the_rectangle_that_changed():
    rng = np.random.default_rng(8)
    entries = np.zeros((PALETTE_ENTRIES, 4), np.uint8)
    entries[:, :3] = rng.integers(0, 256, (PALETTE_ENTRIES, 3))
    entries[:, 3] = 255  # 256 opaque entries: index 255 is a colour too
    frames = PaletteFrames(entries, 3)
    first = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    size = 24 * 32
    data = frames.frame(first)
    assert len(data) == size + 4 * PALETTE_ENTRIES
    first_indices = np.frombuffer(data[:size], np.uint8).reshape(24, 32)
    np.testing.assert_array_equal(palette_of(data), entries)  # every entry, in order
    second = first.copy()
    second[10:14, 5:9] = 255 - second[10:14, 5:9]
    second_indices = np.frombuffer(frames.frame(second)[:size], np.uint8).reshape(24, 32)
    outside = np.ones((24, 32), bool)
    outside[10:14, 5:9] = False
    np.testing.assert_array_equal(second_indices[outside], first_indices[outside])
    expected = first_indices.copy()
    palette = entries[:, :3].astype(np.int64)
    reference_dither(second, expected, (10, 5, 14, 9), palette, transparent=0)
    np.testing.assert_array_equal(second_indices, expected)
    third = np.frombuffer(frames.frame(second.copy())[:size], np.uint8).reshape(24, 32)
    np.testing.assert_array_equal(third, second_indices)  # nothing changed: nothing redone


def test_with_alpha_the_transparent_entry_follows_the_opaque_ones():
    entries = np.zeros((PALETTE_ENTRIES, 4), np.uint8)
    entries[:5] = [(10, 20, 30, 255), (0, 0, 0, 0), (200, 0, 0, 255), (0, 200, 0, 255),
                   (0, 0, 200, 255)]
    entries[5:] = (0, 0, 0, 255)  # palettegen's filler
    frames = PaletteFrames(entries[:5], 4)
    image = np.zeros((2, 3, 4), np.uint8)
    image[0, 0] = (200, 0, 0, 255)
    image[0, 1] = (0, 0, 200, 200)
    image[1, 2] = (0, 200, 0, 100)  # under half: transparent whatever its colour
    data = frames.frame(image)
    indices = np.frombuffer(data[:6], np.uint8).reshape(2, 3)
    assert indices[0, 0] == 1 and indices[0, 1] == 3 and indices[1, 2] == 4
    colours = palette_of(data)[indices]
    assert tuple(colours[0, 0]) == (200, 0, 0, 255) and tuple(colours[1, 2]) == (0, 0, 0, 0)


def test_a_failure_while_mapping_stops_ffmpeg_and_leaves_no_file(tmp_path, monkeypatch):
    def broken(self, image):
        raise MemoryError("no room for the indices")

    monkeypatch.setattr(PaletteFrames, "frame", broken)
    scene = box_scene(tmp_path)
    out = tmp_path / "turn.gif"
    result = run_cli("animate", scene, "--seconds", "0.5", "--size", "32x24", "-o", out)
    assert result.exit_code != 0
    assert isinstance(result.exception, MemoryError)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["box.obj", "box.toml"]
