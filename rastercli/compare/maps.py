"""Pictures of a difference: where an image is brighter or darker than its reference."""

from __future__ import annotations

import numpy as np

# The heat map's colours (8-bit RGB): actual brighter runs red → yellow, darker blue → cyan,
# from the first step up to FULL_SCALE; a ring of MARKER surrounds every differing pixel.
BRIGHTER = ((96, 0, 0), (255, 255, 0))
DARKER = ((0, 0, 128), (0, 255, 255))
MARKER = (0, 255, 0)
FULL_SCALE = 64  # 1/255: the difference shown at full colour
MARKER_RADIUS = 3  # pixels from a differing pixel to its ring
BACKDROP = 0.25  # the expected image's luminance, scaled, behind the differences


def _dilate(mask: np.ndarray, radius: int) -> np.ndarray:
    """mask grown by `radius` pixels in x and y (a square), (H, W) bool."""
    grown = mask.copy()
    for axis in (0, 1):
        spread = grown.copy()
        for step in range(1, radius + 1):
            shifted = np.zeros_like(grown)
            ahead = [slice(None)] * 2
            behind = [slice(None)] * 2
            ahead[axis], behind[axis] = slice(step, None), slice(None, -step)
            shifted[tuple(ahead)] |= grown[tuple(behind)]
            shifted[tuple(behind)] |= grown[tuple(ahead)]
            spread |= shifted
        grown = spread
    return grown


def heat_map(expected: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """A signed (H, W, 3) uint8 picture of where two (H, W, C) uint8 images differ.

    Each differing pixel takes the sign of its largest channel difference (actual − expected,
    alpha included): brighter in dark red through yellow, darker in dark blue through cyan, at
    full colour from FULL_SCALE/255. Every other pixel is the expected image's luminance at a
    quarter, for context, and a green ring MARKER_RADIUS pixels out marks each differing pixel,
    so that a single one stays visible in a large frame."""
    signed = actual.astype(np.int16) - expected.astype(np.int16)
    if signed.ndim == 2:
        signed = signed[..., None]
    strongest = np.take_along_axis(signed, np.abs(signed).argmax(axis=-1)[..., None], -1)[..., 0]
    differing = strongest != 0
    rgb = expected[..., :3] if expected.ndim == 3 else expected[..., None].repeat(3, -1)
    luminance = rgb.astype(np.float64) @ np.array([0.2126, 0.7152, 0.0722])
    picture = np.repeat((luminance * BACKDROP)[..., None], 3, axis=-1)
    level = np.clip((np.abs(strongest) - 1) / (FULL_SCALE - 1), 0.0, 1.0)[..., None]
    for colours, where in ((BRIGHTER, strongest > 0), (DARKER, strongest < 0)):
        low, high = (np.array(colour, np.float64) for colour in colours)
        picture[where] = (low + (high - low) * level)[where]
    ring = _dilate(differing, MARKER_RADIUS) & ~_dilate(differing, MARKER_RADIUS - 1)
    picture[ring] = MARKER
    return np.rint(picture).astype(np.uint8)
