"""How far an image is from a reference, and when that is too far.

Differences are in 1/255 steps of the 8-bit channels, alpha included where either image has it.
PSNR is over all channels of all pixels; identical images have PSNR = inf. The mean FLIP error
(NVIDIA's perceptual metric, through the optional `flip-evaluator` package, imported only when
asked for) is 0 for identical images and grows towards 1 with how visible the difference is.
Without that package every other metric is still computed, and FLIP is reported as not computed
(None) rather than as a failure.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, replace

import numpy as np

from rastercli.errors import RastercliError


@dataclass(frozen=True)
class ImageDifference:
    """How `actual` differs from `expected` (both (H, W, C) uint8, C = 3 or 4).

    A pixel differs when any channel does; positions are (x, y), x to the right, y down.
    """

    max_difference: int  # the worst channel difference, in 1/255
    share_over_tolerance: float  # the share of pixels with any channel differing by > tolerance
    tolerance: int
    rmse: float  # in 1/255
    psnr_db: float
    pixels: int  # W·H
    pixels_differing: int  # pixels with any channel differing at all
    pixels_over: int  # pixels with any channel differing by more than the tolerance
    bias: float  # the signed mean of actual − expected over every channel of every pixel, 1/255
    box: tuple[int, int, int, int] | None  # (x0, y0, x1, y1), inclusive, of the differing pixels
    worst: tuple[int, int] | None  # (x, y) of the first pixel with the worst difference
    worst_expected: tuple[int, ...] | None  # that pixel's channels in expected
    worst_actual: tuple[int, ...] | None  # and in actual

    def summary(self) -> str:
        """The difference in words: how many pixels, where, the worst one, the bias and the
        summary metrics."""
        metrics = f"RMSE {self.rmse:.3f}/255, PSNR {self.psnr_db:.2f} dB"
        if self.box is None:
            return f"identical, {metrics}"
        x0, y0, x1, y1 = self.box
        (x, y), expected, actual = self.worst, self.worst_expected, self.worst_actual
        return (f"{self.pixels_differing} pixel{'s' if self.pixels_differing != 1 else ''} "
                f"differ{'s' if self.pixels_differing == 1 else ''} "
                f"({100 * self.pixels_differing / self.pixels:.3f} %), {self.pixels_over} by more "
                f"than {self.tolerance}/255, in x {x0}…{x1}, y {y0}…{y1}; worst "
                f"{self.max_difference}/255 at ({x}, {y}): expected {expected}, actual {actual}; "
                f"bias {self.bias:+.3f}/255, {metrics}")


def difference(expected: np.ndarray, actual: np.ndarray, tolerance: int = 2) -> ImageDifference:
    """Compare two (H, W, C) uint8 images of the same shape; raises ValueError when the shapes
    differ."""
    if expected.shape != actual.shape:
        raise ValueError(f"the images differ in size: {expected.shape[1]}×{expected.shape[0]} "
                         f"against {actual.shape[1]}×{actual.shape[0]}")
    signed = actual.astype(np.int16) - expected.astype(np.int16)
    delta = np.abs(signed)
    per_pixel = delta.max(axis=-1) if delta.ndim == 3 else delta
    mse = float(np.mean(delta.astype(np.float64) ** 2))
    psnr = math.inf if mse == 0.0 else 10.0 * math.log10(255.0 ** 2 / mse)
    differing = per_pixel > 0
    box = worst = worst_expected = worst_actual = None
    if differing.any():
        rows, columns = np.flatnonzero(differing.any(axis=1)), np.flatnonzero(differing.any(axis=0))
        box = (int(columns[0]), int(rows[0]), int(columns[-1]), int(rows[-1]))
        y, x = np.unravel_index(int(per_pixel.argmax()), per_pixel.shape)
        worst = (int(x), int(y))
        worst_expected = tuple(int(v) for v in np.atleast_1d(expected[y, x]))
        worst_actual = tuple(int(v) for v in np.atleast_1d(actual[y, x]))
    return ImageDifference(
        max_difference=int(delta.max(initial=0)),
        share_over_tolerance=float(np.mean(per_pixel > tolerance)),
        tolerance=tolerance,
        rmse=math.sqrt(mse),
        psnr_db=psnr,
        pixels=int(per_pixel.size),
        pixels_differing=int(differing.sum()),
        pixels_over=int((per_pixel > tolerance).sum()),
        bias=float(signed.mean(dtype=np.float64)) if signed.size else 0.0,
        box=box, worst=worst, worst_expected=worst_expected, worst_actual=worst_actual,
    )


@dataclass(frozen=True)
class Thresholds:
    """When a comparison passes; each is named as `rastercli compare`'s option, and None leaves
    it unchecked. The defaults are the "same-renderer" preset (PRESETS)."""

    tolerance: int = 0  # in 1/255: a pixel is over it when any channel differs by more
    max_over: float = 0.0005  # the largest share of pixels over the tolerance
    max_difference: int | None = 1  # the largest channel difference, in 1/255
    min_psnr: float | None = None  # dB
    max_flip: float | None = None  # the largest mean FLIP error

    @classmethod
    def preset(cls, name: str, **overrides) -> Thresholds:
        """The thresholds of PRESETS[name], with the given fields replaced (None values are
        ignored). Raises ValueError for an unknown name."""
        if name not in PRESETS:
            raise ValueError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
        return replace(PRESETS[name], **{k: v for k, v in overrides.items() if v is not None})


# What each preset is for, and the measurements behind its numbers: docs/render-spec.md,
# "Golden images".
PRESETS = {
    "exact": Thresholds(tolerance=0, max_over=0.0, max_difference=0),
    "same-renderer": Thresholds(),
    "cross-renderer": Thresholds(tolerance=2, max_over=0.001, max_difference=None,
                                 min_psnr=36.0, max_flip=0.02),
}


@dataclass(frozen=True, eq=False)
class Comparison:
    """Every metric of `actual` against `expected`, and which thresholds they break."""

    difference: ImageDifference
    mean_flip: float | None  # None: flip-evaluator is not installed
    # (H, W, 3) uint8: the per-pixel FLIP error in magma colours; left out of repr, so that a
    # failed `assert comparison.passed` does not print the whole array.
    flip_map: np.ndarray | None = field(repr=False)
    thresholds: Thresholds

    def failed(self) -> list[str]:
        """The names of the thresholds that fail (fields of Thresholds)."""
        limits, difference = self.thresholds, self.difference
        failing = {
            "max_difference": (limits.max_difference is not None
                               and difference.max_difference > limits.max_difference),
            "max_over": difference.share_over_tolerance > limits.max_over,
            "min_psnr": limits.min_psnr is not None and difference.psnr_db < limits.min_psnr,
            "max_flip": (limits.max_flip is not None and self.mean_flip is not None
                         and self.mean_flip > limits.max_flip)}
        return [name for name, fails in failing.items() if fails]

    @property
    def passed(self) -> bool:
        return not self.failed()

    def crossed(self) -> str:
        """The thresholds that fail, in words ("" when none does)."""
        limits = self.thresholds
        words = {"max_difference": lambda: f"max-difference {limits.max_difference}",
                 "max_over": lambda: f"max-over {limits.max_over:g} at tolerance "
                                     f"{limits.tolerance}",
                 "min_psnr": lambda: f"min-psnr {limits.min_psnr:g} dB",
                 "max_flip": lambda: f"max-flip {limits.max_flip:g}"}
        return ", ".join(words[name]() for name in self.failed())

    def summary(self) -> str:
        """The difference, the mean FLIP error and, on failure, the thresholds crossed."""
        flip = ("mean FLIP not computed (no flip-evaluator)" if self.mean_flip is None
                else f"mean FLIP {self.mean_flip:.4f}")
        crossed = f"; fails {self.crossed()}" if not self.passed else ""
        return f"{self.difference.summary()}, {flip}{crossed}"

    def as_dict(self) -> dict:
        """The metrics, thresholds and verdict as plain JSON values (infinite PSNR is None, and
        so are the mean FLIP and its threshold when FLIP was not computed)."""
        difference = self.difference
        return {
            "metrics": {
                "max_difference": difference.max_difference,
                "share_over_tolerance": difference.share_over_tolerance,
                "pixels_differing": difference.pixels_differing,
                "pixels_over": difference.pixels_over,
                "bias": difference.bias,
                "box": None if difference.box is None else list(difference.box),
                "worst": None if difference.worst is None else {
                    "x": difference.worst[0], "y": difference.worst[1],
                    "expected": list(difference.worst_expected),
                    "actual": list(difference.worst_actual)},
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

    Both are (H, W, 3) uint8 sRGB images of one size (an alpha channel is ignored: FLIP judges
    colour). LDR-FLIP as its authors define it (`flip-evaluator`, default viewing conditions of
    67 pixels per degree): it takes sRGB values in [0, 1] and linearises them itself. Raises
    RastercliError when the package is not installed.
    """
    try:
        import flip_evaluator
    except ImportError:
        raise RastercliError(FLIP_MISSING) from None
    error_map, mean, _parameters = flip_evaluator.evaluate(
        np.ascontiguousarray(expected[..., :3], dtype=np.float32) / 255.0,
        np.ascontiguousarray(actual[..., :3], dtype=np.float32) / 255.0, "LDR",
        inputsRGB=True, applyMagma=True)
    picture = np.rint(np.clip(error_map, 0.0, 1.0) * 255.0).astype(np.uint8)
    return float(mean), picture


def mean_flip(expected: np.ndarray, actual: np.ndarray) -> float:
    """The mean FLIP error alone (see `flip_error`)."""
    return flip_error(expected, actual)[0]


def compare_images(expected: np.ndarray, actual: np.ndarray,
                   thresholds: Thresholds | None = None) -> Comparison:
    """Every metric of two (H, W, C) uint8 images of one shape, judged against `thresholds`
    (default: the same-renderer preset); FLIP only where flip-evaluator is installed (else
    mean_flip and flip_map are None)."""
    thresholds = Thresholds() if thresholds is None else thresholds
    mean, flip_map = flip_error(expected, actual) if flip_available() else (None, None)
    return Comparison(difference(expected, actual, thresholds.tolerance), mean, flip_map,
                      thresholds)
