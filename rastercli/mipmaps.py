"""Mipmap levels of a map (render spec, "Mipmaps").

Level k+1 is max(1, floor(size/2)) texels per axis; each of its texels is the overlap-weighted
mean of the level-k texels under its footprint, rounded to 8 bits. Per axis the weights are small
integers: an even size 2m takes texels 2i and 2i+1 with weights 1, 1 (out of 2); an odd size
2m+1, whose footprints are (2m+1)/m texels wide, takes texels 2i, 2i+1, 2i+2 with weights m - i,
m, i + 1 (out of 2m+1); a size of 1 stays. So a texel is an exact fraction S/D of integers, and
rounding it is exact: to nearest, ties to even (the spec's "Ties" rule; glGenerateMipmap leaves
the rounding to the implementation).
"""

from __future__ import annotations

import numpy as np


def _weighted_halves(values: np.ndarray, axis: int) -> tuple[np.ndarray, int]:
    """The weighted sums of `values` (integers) along `axis` for the next level's texels, and
    the common denominator of their weights."""
    n = values.shape[axis]
    if n == 1:
        return values, 1
    m = n // 2

    def every_other(start: int) -> np.ndarray:
        index = [slice(None)] * values.ndim
        index[axis] = slice(start, start + 2 * m, 2)
        return values[tuple(index)]

    if n % 2 == 0:
        return every_other(0) + every_other(1), 2
    shape = [1] * values.ndim
    shape[axis] = m
    i = np.arange(m, dtype=np.int64).reshape(shape)
    return (m - i) * every_other(0) + m * every_other(1) + (i + 1) * every_other(2), n


def _round_half_even(numerator: np.ndarray, denominator: int) -> np.ndarray:
    """numerator / denominator rounded to the nearest integer, ties to even, exactly."""
    if denominator == 1:
        return numerator
    if denominator & (denominator - 1) == 0:  # by shifts: S + D/2 - 1 + (the quotient's parity)
        shift = denominator.bit_length() - 1
        return (numerator + (denominator // 2 - 1) + ((numerator >> shift) & 1)) >> shift
    # Exact in float64 for numerators below 2^40: a tie k + ½ is representable and the division
    # correctly rounded, so it stays a tie for rint; any other quotient lies at least
    # 1/(2·denominator) from a tie, far beyond the division's error (below 2^-44 up to 255).
    return np.rint(numerator / denominator)


def next_level(level: np.ndarray) -> np.ndarray:
    """The level after `level`, (h, w, 3) uint8 -> (max(1, h//2), max(1, w//2), 3) uint8."""
    # Sums of up to 2×2 bytes fit 16 bits (the common case: every level of a power-of-two map);
    # odd sizes weigh up to 3 × 3 texels by factors up to size/2.
    even = all(n % 2 == 0 or n == 1 for n in level.shape[:2])
    sums, rows_denominator = _weighted_halves(level.astype(np.uint16 if even else np.int64), 0)
    sums, cols_denominator = _weighted_halves(sums, 1)
    return _round_half_even(sums, rows_denominator * cols_denominator).astype(np.uint8)


def mipmap_levels(image: np.ndarray) -> list[np.ndarray]:
    """Every level of an (h, w, 3) uint8 image, level 0 (the image itself) first and a 1×1
    level last: 1 + floor(log2(max(h, w))) levels."""
    levels = [image]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        levels.append(next_level(levels[-1]))
    return levels
