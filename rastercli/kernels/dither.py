"""GIF frames: every pixel of a frame mapped to an entry of a fixed palette, with Floyd–Steinberg
error diffusion, inside the rectangle of pixels that changed since the previous frame.

A pixel's entry comes from one table look-up: the RGB cube is cut into cells of 2 × 2 × 2
values, and each cell holds the entry nearest to its centre, found the first time a pixel falls
in it (a turntable's colours visit a small part of the 128³ cells). The entry taken is then
at most a cell's diagonal (1.7 values) farther from the colour than the nearest entry, and the
error diffusion passes on the difference to the entry taken, so an area keeps its mean colour
all the same.
"""

from __future__ import annotations

import numpy as np
from numba import njit

CELL_BITS = 1  # cells of 2 × 2 × 2 values
CELLS_PER_SIDE = 256 >> CELL_BITS
UNKNOWN = -1  # the table's value for a cell whose entry is not found yet
ALPHA_THRESHOLD = 128  # a pixel of lower alpha is the palette's transparent entry


@njit(cache=True, nogil=True)
def _nearest_to_centre(palette, cell):
    """The palette (n, 3) int64 entry nearest to the centre of cell, in RGB (the lowest index
    of equals); in doubled coordinates, where the centre is a whole number."""
    side = 1 << CELL_BITS
    r = cell // (CELLS_PER_SIDE * CELLS_PER_SIDE)
    g = cell // CELLS_PER_SIDE % CELLS_PER_SIDE
    b = cell % CELLS_PER_SIDE
    centre_r = (2 * r + 1) * side - 1
    centre_g = (2 * g + 1) * side - 1
    centre_b = (2 * b + 1) * side - 1
    best = 0
    best_distance = np.int64(1) << 62
    for p in range(palette.shape[0]):
        dr = centre_r - 2 * palette[p, 0]
        dg = centre_g - 2 * palette[p, 1]
        db = centre_b - 2 * palette[p, 2]
        distance = dr * dr + dg * dg + db * db
        if distance < best_distance:
            best, best_distance = p, distance
    return best


@njit(inline="always")
def _entry(palette, table, r, g, b):
    """The table's entry for the colour (r, g, b), found on the first look-up of its cell."""
    cell = (((r >> CELL_BITS) * CELLS_PER_SIDE + (g >> CELL_BITS)) * CELLS_PER_SIDE
            + (b >> CELL_BITS))
    entry = table[cell]
    if entry == UNKNOWN:
        entry = _nearest_to_centre(palette, cell)
        table[cell] = entry
    return np.int64(entry)


@njit(inline="always")
def _sixteenths(x):
    """x / 16 truncated toward zero, without a branch (x >> 63 is -1 for a negative x)."""
    return (x + ((x >> 63) & 15)) >> 4


@njit(inline="always")
def _diffuse(here, below, i, c, difference):
    """Floyd–Steinberg's weights of a pixel's difference to the pixels not done, each truncated
    toward zero: a difference under 16/7 is not passed on (as ffmpeg's paletteuse does), so
    that colours near a palette entry stay flat instead of turning to noise."""
    here[i + 1, c] += _sixteenths(7 * difference)
    below[i - 1, c] += _sixteenths(3 * difference)
    below[i, c] += _sixteenths(5 * difference)
    below[i + 1, c] += _sixteenths(difference)


@njit(cache=True, nogil=True)
def dither_rectangle(image, indices, top, left, bottom, right, palette, table, transparent):
    """Floyd–Steinberg over image[top:bottom, left:right] ((H, W, 3 or 4) uint8) into indices
    ((H, W) uint8, palette entries), in raster order: each pixel plus the error carried to it
    (clamped to 0…255) takes its cell's entry, and the difference goes 7/16 to the right, 3/16
    down-left, 5/16 down and 1/16 down-right (_diffuse), inside the rectangle only. With alpha,
    a pixel under ALPHA_THRESHOLD takes the index `transparent`, takes no error and passes none
    on. Indices outside the rectangle are left as they are. table: (CELLS_PER_SIDE³,) int16,
    UNKNOWN where a cell's entry is not found yet, kept from frame to frame."""
    width = right - left
    alpha = image.shape[2] == 4
    here = np.zeros((width + 2, 3), np.int64)  # error of this row, one pixel of margin each side
    below = np.zeros((width + 2, 3), np.int64)
    for y in range(top, bottom):
        for x in range(left, right):
            i = x - left + 1
            if alpha and image[y, x, 3] < ALPHA_THRESHOLD:
                indices[y, x] = transparent
                continue
            r = min(max(np.int64(image[y, x, 0]) + here[i, 0], 0), 255)
            g = min(max(np.int64(image[y, x, 1]) + here[i, 1], 0), 255)
            b = min(max(np.int64(image[y, x, 2]) + here[i, 2], 0), 255)
            p = _entry(palette, table, r, g, b)
            _diffuse(here, below, i, 0, r - palette[p, 0])
            _diffuse(here, below, i, 1, g - palette[p, 1])
            _diffuse(here, below, i, 2, b - palette[p, 2])
            indices[y, x] = p
        here, below = below, here
        below[:] = 0
