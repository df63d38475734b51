"""Writing images: whole files or nothing (a temporary name in the same folder, then a rename)."""

from __future__ import annotations

import os
import struct
import tempfile
import zlib
from pathlib import Path
from typing import Callable

import numpy as np
from PIL import Image, ImageDraw, ImageFont

try:  # ISA-L's deflate: a sixth of zlib's time for a frame (see encode_png_fast)
    from isal import isal_zlib as _deflate
except ImportError:  # a platform without its wheels: zlib, the same pixels in larger time
    _deflate = zlib

from rastercli.errors import RastercliError
from rastercli.provenance import has_making_record

PNG_SUFFIX = ".png"
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PNG_COLOR_TYPES = {3: 2, 4: 6}  # channels → PNG colour type: RGB, RGBA (PNG spec, 11.2.2)
_PNG_FILTER_UP = 2
_TEMPORARY_SUFFIX = ".tmp"
# The process's umask, for the permissions of new files; os.umask can only read it by setting it.
_UMASK = os.umask(0o022)
os.umask(_UMASK)


def check_writable(path: Path) -> None:
    """Raise RastercliError unless a file can be created at path (checked before any work).

    The rule of every output: missing folders are created when the file is written, so the
    nearest folder on the way that exists must be a writable folder, and path must not be one.
    """
    if path.is_dir():
        raise RastercliError(f"cannot write {str(path)!r}: it is a folder")
    ancestor = path.parent if str(path.parent) else Path(".")
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise RastercliError(f"cannot write {str(path)!r}: {str(ancestor)!r} is a file, "
                             f"not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise RastercliError(f"cannot write {str(path)!r}: folder {str(ancestor)!r} is not "
                             f"writable")


def _same_file(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:  # one of them does not exist: only the same name is the same file
        return os.path.abspath(a) == os.path.abspath(b)


def other_name(path: Path) -> Path:
    """A name to suggest instead of path: <stem>_render<suffix> beside it."""
    return path.with_name(f"{path.stem}_render{path.suffix}")


def check_not_an_input(outputs: list[Path], inputs: list[tuple[Path, str]],
                       flag: str = "-o") -> None:
    """Raise RastercliError when an output is a file the command reads (inputs: each file with
    what it is, as assets.input_files gives them), naming both: a render never replaces its
    own scene, mesh, .mtl or map."""
    for path, what in inputs:
        for output in outputs:
            if _same_file(output, path):
                instead = f" such as {flag} {other_name(output)}" if len(outputs) == 1 else ""
                raise RastercliError(f"{str(output)!r} is {what}, which this command reads: "
                                     f"write elsewhere with {flag}{instead}")


def check_default_replaceable(path: Path,
                               made_by_rastercli: Callable[[Path], bool] = has_making_record
                               ) -> None:
    """Raise RastercliError when a default output name would replace a file that rastercli did
    not make (one without a making record, as `made_by_rastercli` reads it: an image's by
    default): an explicit -o may, a default never does."""
    if path.exists() and not made_by_rastercli(path):
        raise RastercliError(f"{str(path)!r} exists, and rastercli did not make it: pass "
                             f"-o {other_name(path)} to write elsewhere, or -o {path} to "
                             f"replace it")


def temporary_file(path: Path) -> tuple[int, Path]:
    """A new empty file beside path to write it under, and its open descriptor.

    Named .<name>.<random>.tmp: hidden, and recognised by `temporary_target` when a killed process
    leaves it behind. Missing folders on the way are created.
    """
    folder = path.parent if str(path.parent) else Path(".")
    folder.mkdir(parents=True, exist_ok=True)
    fd, temporary = tempfile.mkstemp(dir=folder, prefix=f".{path.name}.", suffix=_TEMPORARY_SUFFIX)
    os.fchmod(fd, 0o666 & ~_UMASK)  # mkstemp's 0600 would make the finished file private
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


def encode_png_fast(image: np.ndarray, text: dict[str, str] | None = None) -> bytes:
    """PNG bytes of an (H, W, 3) RGB or (H, W, 4) RGBA uint8 image, for sequences: every row
    Up-filtered, deflated by ISA-L at level 1 (zlib at level 1 where ISA-L is not installed).
    `text`: tEXt chunks (Latin-1 keyword → text), before the pixels.

    Pillow tries five filters on every row; one filter is enough for rendered frames (files a few
    per cent larger). ISA-L deflates a 640×480 frame of the textured turntable in 0.9 ms of CPU
    where zlib takes 5.2, for a file 9 % larger: in a turntable the encoder shares the two cores
    with the renderer, so its CPU is the user's wait. numpy and both deflaters run without the
    GIL, so encoding overlaps with rendering. Every PNG decoder reads these (PNG spec, 9.2
    "Filter types for filter method 0").
    """
    height, width, channels = image.shape
    rows = np.ascontiguousarray(image, dtype=np.uint8).reshape(height, width * channels)
    filtered = np.empty((height, width * channels + 1), np.uint8)
    filtered[:, 0] = _PNG_FILTER_UP
    filtered[0, 1:] = rows[0]  # the row above the first is zeros
    np.subtract(rows[1:], rows[:-1], out=filtered[1:, 1:])  # modulo 256
    header = struct.pack(">IIBBBBB", width, height, 8, _PNG_COLOR_TYPES[channels], 0, 0, 0)
    texts = [_png_chunk(b"tEXt", key.encode("latin-1") + b"\0" + value.encode("latin-1"))
             for key, value in (text or {}).items()]
    return b"".join((_PNG_SIGNATURE, _png_chunk(b"IHDR", header), *texts,
                     _png_chunk(b"IDAT", _deflate.compress(filtered, 1)), _png_chunk(b"IEND", b"")))


def _png_chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


def write_png(path: Path, image: np.ndarray, text: dict[str, str] | None = None) -> None:
    """Write an (H, W, 3 or 4) uint8 image whole or not at all, encoded as animation frames are,
    so that `rastercli render --time t` and the frame at t of `rastercli animate` are one file."""
    try:
        atomic_write_bytes(path, encode_png_fast(image, text))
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
