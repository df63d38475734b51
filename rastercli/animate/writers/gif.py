"""A GIF's frames mapped to its palette here, as they come, so that ffmpeg only compresses them.

ffmpeg's paletteuse searches its palette for the colour of every pixel that error diffusion
makes, nearly all of them new to its cache, on cores the renderer keeps busy. kernels.dither
maps a frame with one table look-up per pixel, and ffmpeg is given the palette indices (its
pal8 raw video: each frame's indices followed by the 256 entries of the palette), which it
only compresses: 55–65 % of paletteuse's CPU, for a file of the same size and error (the
commit that made this module has the measurements).
"""

from __future__ import annotations

import numpy as np

from rastercli.animate.writers import changed_box
from rastercli.kernels.dither import CELLS_PER_SIDE, UNKNOWN, dither_rectangle

PALETTE_ENTRIES = 256  # a pal8 frame is followed by 256 entries, 0xAARRGGBB in native order


class PaletteFrames:
    """Maps frames, in order, to palette indices (kernels.dither): the first whole, each later
    one inside the rectangle of pixels that changed since the one before it, the rest kept from
    the previous frame's indices, so that a still background does not shimmer with the error
    diffused from a moving model.

    The palette's opaque entries come first, in their order, then (with alpha) one transparent
    entry for every pixel under half opacity."""

    def __init__(self, entries: np.ndarray, channels: int):
        opaque = entries[entries[:, 3] > 0, :3]
        if not 1 <= len(opaque) <= PALETTE_ENTRIES - (channels == 4):
            raise ValueError(f"a GIF palette of {len(opaque)} opaque colours")
        self._palette = np.ascontiguousarray(opaque, dtype=np.int64)
        self._transparent = len(opaque)
        argb = np.full(PALETTE_ENTRIES, 0xFF000000, np.uint32)
        argb[:len(opaque)] |= ((opaque[:, 0].astype(np.uint32) << 16)
                               | (opaque[:, 1].astype(np.uint32) << 8) | opaque[:, 2])
        if channels == 4:
            argb[self._transparent] = 0
        self._argb = argb.tobytes()
        self._table = np.full(CELLS_PER_SIDE ** 3, UNKNOWN, np.int16)
        self._previous: np.ndarray | None = None
        self._indices: np.ndarray | None = None

    def frame(self, image: np.ndarray) -> bytes:
        """A pal8 frame: the (H, W) uint8 indices of the (H, W, 3 or 4) uint8 image, row by
        row, then the palette. The image is kept to compare the next one with: the caller
        must not change it afterwards (VideoWriter gives a copy of its own)."""
        image = np.ascontiguousarray(image, dtype=np.uint8)
        if self._previous is None:
            box = (0, 0, image.shape[0], image.shape[1])
            self._indices = np.zeros(image.shape[:2], np.uint8)
        else:
            box = changed_box(self._previous, image)
        if box is not None:
            dither_rectangle(image, self._indices, *box, self._palette, self._table,
                             self._transparent)
        self._previous = image
        return self._indices.tobytes() + self._argb
