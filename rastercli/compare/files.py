"""Golden images on disk: one file against its golden, or a folder of goldens against a folder of
renders, with heat maps of what differs and `update` to accept renders as the new goldens.

Nothing is written over a golden unless `update` is asked for, and then only the goldens whose
render differs (or is new): a passing golden is left as it is, byte for byte.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from rastercli.compare.maps import heat_map
from rastercli.compare.metrics import Comparison, Thresholds, compare_images
from rastercli.errors import AssetError, RastercliError
from rastercli.output import PNG_SUFFIX, atomic_write_bytes, check_writable, write_png
from rastercli.textures import decode_texture

# Statuses of a file; the first two judge images, the others say why there was nothing to judge.
PASS, FAIL, MISSING, NEW, UPDATED, ERROR = "PASS", "FAIL", "MISSING", "NEW", "UPDATED", "ERROR"
# rastercli compare's exit status for a file's status or a folder's verdict.
EXIT_STATUS = {PASS: 0, UPDATED: 0, FAIL: 1, MISSING: 1, NEW: 1, ERROR: 2}


class CannotCompare(RastercliError):
    """The images could not be judged: a file missing or unreadable, images of different sizes,
    or an output that cannot be written (rastercli compare exits 2, never 1, for these)."""


def read_image(path: Path) -> np.ndarray:
    """An image file as (H, W, 3) uint8 RGB, or (H, W, 4) RGBA when it has alpha (an alpha
    channel or a transparent colour); other modes as textures are read. Raises CannotCompare."""
    try:
        data = Path(path).read_bytes()
        with Image.open(io.BytesIO(data)) as image:
            frames = getattr(image, "n_frames", 1)
            if frames > 1:
                raise CannotCompare(f"{str(path)!r} is an animated image of {frames} frames: "
                                    f"compare takes one frame (save the frame to compare as a "
                                    f"PNG)")
            image.load()
            if image.mode in ("RGBA", "LA", "PA", "La", "RGBa") or "transparency" in image.info:
                return np.ascontiguousarray(np.asarray(image.convert("RGBA"), dtype=np.uint8))
        return decode_texture(data, path)
    except FileNotFoundError:
        raise CannotCompare(f"{str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise CannotCompare(f"{str(path)!r} is a folder, and the other path is a file") from None
    except OSError as exc:
        if isinstance(exc, UnidentifiedImageError):
            raise CannotCompare(f"cannot read {str(path)!r}: not an image Pillow can read") \
                from None
        raise CannotCompare(f"cannot read {str(path)!r}: {exc.strerror or exc}") from None
    except (AssetError, ValueError, SyntaxError, Image.DecompressionBombError) as exc:
        raise CannotCompare(str(exc) if isinstance(exc, AssetError)
                            else f"cannot read {str(path)!r}: {exc}") from None


def with_alpha(image: np.ndarray) -> np.ndarray:
    """An (H, W, 3) image as (H, W, 4) with alpha 255; an RGBA image as it is."""
    if image.shape[2] == 4:
        return image
    return np.concatenate([image, np.full(image.shape[:2] + (1,), 255, np.uint8)], axis=-1)


@dataclass(eq=False)
class FileResult:
    """One golden and its render: the status (PASS, FAIL, MISSING: no render, NEW: no golden,
    UPDATED: the render accepted as the golden, ERROR: not judged) and what was found."""

    name: str
    expected: Path
    actual: Path
    status: str
    comparison: Comparison | None = None
    size: tuple[int, int] | None = None  # (width, height)
    diff: Path | None = None
    flip_map: Path | None = None
    reason: str | None = None  # MISSING, NEW, UPDATED and ERROR: why, in words

    def line(self) -> str:
        """One line for a person: the verdict, both paths and what differs."""
        if self.status in (PASS, FAIL):
            diff = "" if self.diff is None else f"; diff {self.diff}"
            flip = "" if self.flip_map is None else f", FLIP map {self.flip_map}"
            return (f"{self.actual}: {self.status} against {self.expected}: "
                    f"{self.comparison.summary()}{diff}{flip}")
        subject = self.expected if self.status in (MISSING, UPDATED) else self.actual
        return f"{subject}: {self.status}: {self.reason}"

    def as_dict(self) -> dict:
        """Plain JSON values: the paths, the status and, where images were judged, the metrics,
        thresholds and failed thresholds of Comparison.as_dict."""
        report = {"name": self.name, "expected": str(self.expected), "actual": str(self.actual),
                  "status": self.status, "reason": self.reason,
                  "width": None if self.size is None else self.size[0],
                  "height": None if self.size is None else self.size[1]}
        if self.comparison is not None:
            report.update(self.comparison.as_dict())
        report["verdict"] = self.status
        report["diff"] = None if self.diff is None else str(self.diff)
        report["flip_map"] = None if self.flip_map is None else str(self.flip_map)
        return report


def _flip_path(diff: Path) -> Path:
    return diff.with_suffix(f".flip{PNG_SUFFIX}")


def check_diff_path(diff: Path) -> None:
    """Raise CannotCompare unless a heat map (and its FLIP map beside) can be written there."""
    if diff.suffix.lower() != PNG_SUFFIX:
        raise CannotCompare(f"the diff must be a {PNG_SUFFIX} file, got {str(diff)!r}")
    try:
        for path in (diff, _flip_path(diff)):
            check_writable(path)
    except RastercliError as exc:
        raise CannotCompare(str(exc)) from None


def _accept(actual: Path, expected: Path) -> None:
    """The render's bytes as the golden, whole or not at all."""
    try:
        atomic_write_bytes(expected, actual.read_bytes())
    except OSError as exc:
        raise CannotCompare(f"cannot write {str(expected)!r}: {exc.strerror or exc}") from None


def compare_files(expected: Path, actual: Path, thresholds: Thresholds | None = None,
                  diff: Path | None = None, update: bool = False,
                  name: str | None = None, diff_on_failure: bool = False) -> FileResult:
    """Judge the image `actual` against the golden `expected` (RGBA where either has alpha).

    diff: write the signed heat map there (maps.heat_map), and the FLIP map beside it as
    DIFF.flip.png where flip-evaluator is installed (with diff_on_failure, only when the
    comparison fails). update: when the images differ in any way
    that fails, or the golden does not exist, or the sizes differ, copy actual over expected
    (status UPDATED). Raises CannotCompare when the images cannot be judged (with update, a
    missing golden or a size mismatch is accepted instead)."""
    expected, actual = Path(expected), Path(actual)
    name = actual.name if name is None else name
    if diff is not None:
        check_diff_path(diff)
    actual_image = read_image(actual)
    height, width = actual_image.shape[:2]
    if update and not expected.exists():
        _accept(actual, expected)
        return FileResult(name, expected, actual, UPDATED, size=(width, height),
                          reason=f"new golden, from {actual}")
    expected_image = read_image(expected)
    if expected_image.shape[:2] != actual_image.shape[:2]:
        (expected_height, expected_width) = expected_image.shape[:2]
        sizes = (f"{str(expected)!r} is {expected_width}×{expected_height}, {str(actual)!r} is "
                 f"{width}×{height}")
        if not update:
            raise CannotCompare(f"the images differ in size: {sizes}")
        _accept(actual, expected)
        return FileResult(name, expected, actual, UPDATED, size=(width, height),
                          reason=f"from {actual}, which differed in size: {sizes}")
    if 4 in (expected_image.shape[2], actual_image.shape[2]):
        expected_image, actual_image = with_alpha(expected_image), with_alpha(actual_image)
    comparison = compare_images(expected_image, actual_image, thresholds)
    if update and not comparison.passed:
        _accept(actual, expected)
        return FileResult(name, expected, actual, UPDATED, comparison, (width, height),
                          reason=f"from {actual}, which failed: {comparison.summary()}")
    flip_map = None
    if diff is not None and not (diff_on_failure and comparison.passed):
        try:
            write_png(diff, heat_map(expected_image, actual_image))
            if comparison.flip_map is not None:
                flip_map = _flip_path(diff)
                write_png(flip_map, comparison.flip_map)
        except RastercliError as exc:
            raise CannotCompare(str(exc)) from None
    return FileResult(name, expected, actual, PASS if comparison.passed else FAIL, comparison,
                      (width, height), diff, flip_map)


def _images(folder: Path) -> dict[str, Path]:
    """The PNG files under folder, by their path relative to it (with / between folders)."""
    return {path.relative_to(folder).as_posix(): path
            for path in sorted(folder.rglob("*")) if path.suffix.lower() == PNG_SUFFIX
            and path.is_file() and not path.name.startswith(".")}


@dataclass(eq=False)
class FolderResult:
    """Every golden of a folder against the render of the same name in another."""

    golden: Path
    actual: Path
    files: list[FileResult] = field(default_factory=list)

    def counts(self) -> dict[str, int]:
        return {status: sum(f.status == status for f in self.files)
                for status in (PASS, FAIL, MISSING, NEW, UPDATED, ERROR)}

    def summary(self) -> str:
        """One line: how many files of each status, and what to do about new ones."""
        counts = self.counts()
        parts = [f"{counts[PASS]} passed", f"{counts[FAIL]} failed"]
        words = {MISSING: f"missing from {self.actual}", NEW: "without a golden",
                 UPDATED: "updated", ERROR: "not judged"}
        parts += [f"{counts[status]} {word}" for status, word in words.items() if counts[status]]
        hint = (" (accept renders as goldens with --update)"
                if counts[FAIL] or counts[NEW] else "")
        return f"{len(self.files)} files: {', '.join(parts)}{hint}"

    def as_dict(self) -> dict:
        return {"golden": str(self.golden), "actual": str(self.actual),
                "files": [f.as_dict() for f in self.files], "counts": self.counts(),
                "verdict": verdict(self.files)}


def compare_folders(golden: Path, actual: Path, thresholds: Thresholds | None = None,
                    diff: Path | None = None, update: bool = False) -> FolderResult:
    """Every PNG under `golden` against the file of the same relative path under `actual`, and
    every PNG under `actual` that has no golden (NEW; with update, accepted as one). diff: a
    folder for the heat maps of the files that fail, at the same relative paths. A file that
    cannot be judged is an ERROR line, not the end of the run."""
    golden, actual = Path(golden), Path(actual)
    goldens, renders = _images(golden), _images(actual)
    result = FolderResult(golden, actual)
    for name in sorted(goldens.keys() | renders.keys()):
        expected_path, actual_path = golden / name, actual / name
        if name not in renders:
            result.files.append(FileResult(name, expected_path, actual_path, MISSING,
                                           reason=f"no {actual_path} (delete the golden by "
                                                  f"hand if it is gone for good)"))
            continue
        if name not in goldens and not update:
            result.files.append(FileResult(name, expected_path, actual_path, NEW,
                                           reason=f"no golden {expected_path}"))
            continue
        try:
            outcome = compare_files(expected_path, actual_path, thresholds,
                                    None if diff is None else diff / name, update, name,
                                    diff_on_failure=True)
        except CannotCompare as exc:
            outcome = FileResult(name, expected_path, actual_path, ERROR, reason=str(exc))
        result.files.append(outcome)
    return result


def verdict(files: list[FileResult]) -> str:
    """ERROR when any file could not be judged, else FAIL when any fails, is missing or is
    new, else PASS."""
    statuses = {f.status for f in files}
    if ERROR in statuses:
        return ERROR
    return FAIL if statuses & {FAIL, MISSING, NEW} else PASS
