"""Image metrics: how far an image is from a reference (the golden-image machinery).

Differences are in 1/255 steps of the 8-bit channels. PSNR is over all channels of all pixels;
identical images have PSNR = inf. The mean FLIP error (NVIDIA's perceptual metric, through the
optional `flip-evaluator` package, imported only when asked for) is 0 for identical images and
grows towards 1 with how visible the difference is. Without that package every other metric is
still computed, and FLIP is reported as not computed (None) rather than as a failure.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from PIL import Image

from rastercli.errors import AssetError, RastercliError
from rastercli.textures import load_texture


def load_still(path: Path) -> np.ndarray:
    """An image to compare, (H, W, 3) uint8; raises AssetError for an image of several frames
    (an animated GIF, WebP or APNG), whose first frame alone would be compared."""
    image = load_texture(path)
    try:
        with Image.open(path) as opened:
            frames = getattr(opened, "n_frames", 1)
    except (OSError, SyntaxError, ValueError):
        frames = 1
    if frames > 1:
        raise AssetError(f"{str(path)!r} is an animated image of {frames} frames: compare takes "
                         f"one frame (save the frame to compare as a PNG)")
    return image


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


@dataclass(frozen=True)
class Thresholds:
    """When a comparison passes; each is named as `rastercli compare`'s option."""

    tolerance: int  # in 1/255: a pixel is over it when any channel differs by more
    max_over: float  # the largest share of pixels over the tolerance
    min_psnr: float  # dB
    max_flip: float | None  # the largest mean FLIP error; None: FLIP is not checked


@dataclass(frozen=True, eq=False)
class Comparison:
    """Every metric of `actual` against `expected`, and which thresholds they break."""

    difference: ImageDifference
    mean_flip: float | None  # None: flip-evaluator is not installed
    flip_map: np.ndarray | None  # (H, W, 3) uint8: the per-pixel FLIP error in magma colours
    thresholds: Thresholds

    def failed(self) -> list[str]:
        """The names of the thresholds that fail (fields of Thresholds)."""
        limits, difference = self.thresholds, self.difference
        failing = {"max_over": difference.share_over_tolerance > limits.max_over,
                   "min_psnr": difference.psnr_db < limits.min_psnr,
                   "max_flip": (limits.max_flip is not None and self.mean_flip is not None
                                and self.mean_flip > limits.max_flip)}
        return [name for name, fails in failing.items() if fails]

    @property
    def passed(self) -> bool:
        return not self.failed()

    def summary(self) -> str:
        """One line: every metric, then PASS or FAIL and the thresholds crossed."""
        limits = self.thresholds
        crossed = {"max_over": f"above max-over {limits.max_over:g}",
                   "min_psnr": f"below min-psnr {limits.min_psnr:g} dB"}
        if limits.max_flip is not None:
            crossed["max_flip"] = f"above max-flip {limits.max_flip:g}"
        failed = self.failed()
        verdict = "FAIL: " + ", ".join(crossed[name] for name in failed) if failed else "PASS"
        flip = ("mean FLIP not computed (no flip-evaluator)" if self.mean_flip is None
                else f"mean FLIP {self.mean_flip:.4f}")
        return f"{self.difference.summary()}, {flip}: {verdict}"

    def as_dict(self) -> dict:
        """The metrics, thresholds and verdict as plain JSON values (infinite PSNR is None, and
        so are the mean FLIP and its threshold when FLIP was not computed)."""
        difference = self.difference
        return {
            "metrics": {
                "max_difference": difference.max_difference,
                "share_over_tolerance": difference.share_over_tolerance,
                "rmse": difference.rmse,
                "psnr_db": difference.psnr_db if math.isfinite(difference.psnr_db) else None,
                "mean_flip": self.mean_flip,
            },
            "thresholds": asdict(self.thresholds),
            "failed": self.failed(),
            "verdict": "PASS" if self.passed else "FAIL",
        }


FLIP_MISSING = "the FLIP metric needs the flip-evaluator package: pip install 'rastercli[compare]'"


def flip_available() -> bool:
    """Whether the optional flip-evaluator package can be imported here."""
    try:
        import flip_evaluator  # noqa: F401
    except ImportError:
        return False
    return True


def flip_error(expected: np.ndarray, actual: np.ndarray) -> tuple[float, np.ndarray]:
    """The mean FLIP error of `actual` against `expected`, and its map as an (H, W, 3) uint8
    picture in the magma colour map (near black where the images agree).

    Both are (H, W, 3) uint8 sRGB images of one size. LDR-FLIP as its authors define it
    (`flip-evaluator`, default viewing conditions of 67 pixels per degree): it takes sRGB values in
    [0, 1] and linearises them itself. Raises RastercliError when the package is not installed.
    """
    try:
        import flip_evaluator
    except ImportError:
        raise RastercliError(FLIP_MISSING) from None
    error_map, mean, _parameters = flip_evaluator.evaluate(
        expected.astype(np.float32) / 255.0, actual.astype(np.float32) / 255.0, "LDR",
        inputsRGB=True, applyMagma=True)
    picture = np.rint(np.clip(error_map, 0.0, 1.0) * 255.0).astype(np.uint8)
    return float(mean), picture


def mean_flip(expected: np.ndarray, actual: np.ndarray) -> float:
    """The mean FLIP error alone (see `flip_error`)."""
    return flip_error(expected, actual)[0]


def compare_images(expected: np.ndarray, actual: np.ndarray,
                   thresholds: Thresholds) -> Comparison:
    """Every metric of two (H, W, 3) uint8 images of one size, judged against `thresholds`;
    FLIP only where flip-evaluator is installed (else mean_flip and flip_map are None)."""
    mean_flip, flip_map = flip_error(expected, actual) if flip_available() else (None, None)
    return Comparison(difference(expected, actual, thresholds.tolerance), mean_flip, flip_map,
                      thresholds)
