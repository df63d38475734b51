"""Writing images: whole files or nothing (a temporary name in the same folder, then a rename)."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from rastercli.errors import RastercliError

PNG_SUFFIX = ".png"
_TEMPORARY_SUFFIX = ".tmp"


def check_writable(path: Path) -> None:
    """Raise RastercliError unless a file can be created at path (checked before any work)."""
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise RastercliError(f"cannot write {str(path)!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise RastercliError(f"cannot write {str(path)!r}: folder {str(folder)!r} is not writable")
    if path.is_dir():
        raise RastercliError(f"cannot write {str(path)!r}: it is a folder")


def temporary_file(path: Path) -> tuple[int, Path]:
    """A new empty file beside path to write it under, and its open descriptor.

    Named .<name>.<random>.tmp: hidden, and recognised by `temporary_target` when a killed process
    leaves it behind.
    """
    folder = path.parent if str(path.parent) else Path(".")
    fd, temporary = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=_TEMPORARY_SUFFIX)
    return fd, Path(temporary)


def temporary_target(name: str) -> str | None:
    """The file name that a `temporary_file` of this name stands in for; None for other names."""
    if not (name.startswith(".") and name.endswith(_TEMPORARY_SUFFIX)):
        return None
    target, dot, _random = name[1:-len(_TEMPORARY_SUFFIX)].rpartition(".")
    return target if dot and target else None


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write data to path so that readers see the old file or the whole new one, never a part."""
    fd, temporary = temporary_file(path)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def encode_png(image: np.ndarray, compress_level: int = 6) -> bytes:
    """PNG bytes of an (H, W, 3) uint8 image."""
    import io

    buffer = io.BytesIO()
    Image.fromarray(image, "RGB").save(buffer, format="PNG", compress_level=compress_level)
    return buffer.getvalue()


def write_png(path: Path, image: np.ndarray, compress_level: int = 6) -> None:
    try:
        atomic_write_bytes(path, encode_png(image, compress_level))
    except OSError as exc:
        raise RastercliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None


def contact_sheet(images: list[np.ndarray], labels: list[str], columns: int = 2) -> np.ndarray:
    """Tile equally sized images row by row, each labelled in its top-left corner."""
    height, width = images[0].shape[:2]
    rows = (len(images) + columns - 1) // columns
    sheet = Image.new("RGB", (columns * width, rows * height))
    draw = ImageDraw.Draw(sheet)
    try:
        font = ImageFont.load_default(size=max(10, height // 24))
    except TypeError:  # Pillow without FreeType sizes
        font = ImageFont.load_default()
    margin = max(3, height // 80)
    for index, (image, label) in enumerate(zip(images, labels)):
        x, y = (index % columns) * width, (index // columns) * height
        sheet.paste(Image.fromarray(image, "RGB"), (x, y))
        box = draw.textbbox((x + margin, y + margin), label, font=font)
        draw.rectangle((box[0] - margin, box[1] - margin, box[2] + margin, box[3] + margin),
                       fill=(0, 0, 0))
        draw.text((x + margin, y + margin), label, fill=(255, 255, 255), font=font)
    return np.asarray(sheet)
