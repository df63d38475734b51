"""Image metrics: how far an image is from a reference (the golden-image machinery).

Differences are in 1/255 steps of the 8-bit channels. PSNR is over all channels of all pixels;
identical images have PSNR = inf.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ImageDifference:
    """How `actual` differs from `expected` (both (H, W, 3) uint8)."""

    max_difference: int  # the worst channel difference, in 1/255
    share_over_tolerance: float  # the share of pixels with any channel differing by > tolerance
    tolerance: int
    rmse: float  # in 1/255
    psnr_db: float

    def summary(self) -> str:
        return (f"max difference {self.max_difference}/255, "
                f"{100 * self.share_over_tolerance:.3f} % of pixels over {self.tolerance}/255, "
                f"RMSE {self.rmse:.3f}/255, PSNR {self.psnr_db:.2f} dB")


def difference(expected: np.ndarray, actual: np.ndarray, tolerance: int = 2) -> ImageDifference:
    """Compare two images of the same shape; raises ValueError when the shapes differ."""
    if expected.shape != actual.shape:
        raise ValueError(f"the images differ in size: {expected.shape[1]}×{expected.shape[0]} "
                         f"against {actual.shape[1]}×{actual.shape[0]}")
    delta = np.abs(expected.astype(np.int16) - actual.astype(np.int16))
    per_pixel = delta.max(axis=-1) if delta.ndim == 3 else delta
    mse = float(np.mean(delta.astype(np.float64) ** 2))
    psnr = math.inf if mse == 0.0 else 10.0 * math.log10(255.0 ** 2 / mse)
    return ImageDifference(
        max_difference=int(delta.max(initial=0)),
        share_over_tolerance=float(np.mean(per_pixel > tolerance)),
        tolerance=tolerance,
        rmse=math.sqrt(mse),
        psnr_db=psnr,
    )


def heat_map(expected: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """An (H, W, 3) uint8 picture of where two images differ: black where equal, then dark red
    through yellow to white as the worst channel difference grows (white at ≥ 64/255)."""
    delta = np.abs(expected.astype(np.int16) - actual.astype(np.int16)).max(axis=-1)
    level = np.clip(delta / 64.0, 0.0, 1.0)
    heat = np.stack([np.clip(3 * level, 0, 1), np.clip(3 * level - 1, 0, 1),
                     np.clip(3 * level - 2, 0, 1)], axis=-1)
    heat[delta > 0] = np.maximum(heat[delta > 0], (0.25, 0.0, 0.0))  # any difference shows
    return np.rint(heat * 255).astype(np.uint8)
