"""Animated WebP, each frame encoded while the next renders and appended to the file as it comes.

The file is the container of the WebP spec ("Extended File Format"): a VP8X chunk with the
animation flag, an ANIM chunk (background, loop count), then one ANMF chunk per frame holding
the part of the frame that changed since the previous one, as a WebP image of its own that
Pillow (libwebp) encodes. ffmpeg's libwebp_anim encoder (libwebp's WebPAnimEncoder) encodes every
frame twice, to try both ways of disposing of the previous frame, and cannot be told not to: on
the textured turntable at 640×480, 20 ms of CPU per frame at compression level 4 (13 at level 2)
against 8 ms here for a file of the same size (6.9 MB for 180 frames), and its frames are only
mixed into the file at the end.
"""

from __future__ import annotations

import collections
import io
import os
import struct
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Callable

import numpy as np
from PIL import Image, features

from rastercli.animate.writers import Writer, changed_box, lower_priority
from rastercli.errors import RastercliError
from rastercli.output import temporary_file

# Lossy colour at quality 90, alpha kept exactly (libwebp's alpha is lossless). Method 2 of
# libwebp's 0 (fastest) … 6: on the textured turntable the file is 2 % larger than with the
# default 4, for half the CPU; method 0 is 15 % faster again but 20 % larger.
WEBP_QUALITY = 90
WEBP_METHOD = 2
_ANIMATION_FLAG, _ALPHA_FLAG = 0x02, 0x10  # VP8X flags (spec: "Extended File Format")
_DO_NOT_BLEND = 0x02  # ANMF: the frame's rectangle replaces the canvas there; dispose: none
_IN_FLIGHT = 4  # frames being encoded at once: enough to overlap, few enough to bound memory


def _chunk(kind: bytes, payload: bytes) -> bytes:
    """A RIFF chunk: kind, little-endian size, payload, padded to an even length."""
    return kind + struct.pack("<I", len(payload)) + payload + b"\0" * (len(payload) % 2)


def _uint24(value: int) -> bytes:
    return struct.pack("<I", value)[:3]


def changed_rectangle(previous: np.ndarray | None, image: np.ndarray) -> tuple[int, int, int, int]:
    """(x, y, width, height) of the smallest rectangle holding every pixel in which image
    differs from previous (all of image when there is no previous), with x and y even as ANMF
    offsets must be; a 2×2 one in the corner when nothing changed (a frame holds ≥ 1 pixel)."""
    height, width = image.shape[:2]
    if previous is None:
        return 0, 0, width, height
    box = changed_box(previous, image)
    if box is None:
        return 0, 0, min(2, width), min(2, height)
    top, left, bottom, right = box
    x, y = left & ~1, top & ~1
    return x, y, right - x, bottom - y


def frame_chunk(previous: np.ndarray | None, image: np.ndarray, duration_ms: int) -> bytes:
    """The ANMF chunk of a frame: the changed rectangle as a lossy WebP (with its alpha, losslessly,
    for RGBA), shown for duration_ms."""
    x, y, width, height = changed_rectangle(previous, image)
    part = image[y:y + height, x:x + width]
    encoded = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(part), "RGBA" if image.shape[2] == 4 else "RGB").save(
        encoded, "WEBP", quality=WEBP_QUALITY, method=WEBP_METHOD, alpha_quality=100)
    data = encoded.getvalue()
    # A still WebP is RIFF, size, WEBP, then chunks: a frame keeps its ALPH and VP8 chunks and
    # drops the VP8X that a still image with alpha starts with.
    chunks, offset = [], 12
    while offset < len(data):
        kind, size = data[offset:offset + 4], struct.unpack("<I", data[offset + 4:offset + 8])[0]
        end = offset + 8 + size + size % 2
        if kind != b"VP8X":
            chunks.append(data[offset:end])
        offset = end
    header = (_uint24(x // 2) + _uint24(y // 2) + _uint24(width - 1) + _uint24(height - 1)
              + _uint24(duration_ms) + bytes([_DO_NOT_BLEND]))
    return _chunk(b"ANMF", header + b"".join(chunks))


def frame_duration_ms(index: int, fps: float) -> int:
    """Whole milliseconds that frame `index` shows: frame i starts at round(1000 i / fps), so
    that n frames last round(1000 n / fps) however the durations round."""
    return round(1000 * (index + 1) / fps) - round(1000 * index / fps)


class WebPWriter(Writer):
    """Writes an animated WebP that loops forever, at `fps`, frames encoded in a thread pool of
    low priority while the caller renders the next; the file is written under a temporary name
    beside `path` and renamed to `path` by close(), so an earlier file survives a failed run.
    `on_frame(frame)` is called in the caller's thread once a frame is in the file."""

    def __init__(self, path: Path, width: int, height: int, fps: float, channels: int = 3,
                 on_frame: Callable[[int], None] | None = None):
        if not features.check("webp"):
            raise RastercliError(f"cannot write {str(path)!r}: this Pillow was built without "
                                 f"WebP (libwebp)")
        self.path = path
        self.width, self.height, self.channels = width, height, channels
        self._fps = fps
        self._on_frame = on_frame
        self._count = 0
        self._previous: np.ndarray | None = None
        self._pending: collections.deque[tuple[int, Future]] = collections.deque()
        try:
            fd, self._temporary = temporary_file(path)
        except OSError as exc:
            raise RastercliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
        self._file = os.fdopen(fd, "wb")
        self._pool = ThreadPoolExecutor(2, thread_name_prefix="webp-writer",
                                        initializer=lower_priority)
        flags = _ANIMATION_FLAG | (_ALPHA_FLAG if channels == 4 else 0)
        canvas = bytes([flags, 0, 0, 0]) + _uint24(width - 1) + _uint24(height - 1)
        try:
            # Background transparent black, 0 loops: forever. close() writes the RIFF size.
            self._write(b"RIFF\0\0\0\0WEBP" + _chunk(b"VP8X", canvas)
                        + _chunk(b"ANIM", bytes(4) + struct.pack("<H", 0)))
        except BaseException:
            self.abort()
            raise

    def _write(self, data: bytes) -> None:
        try:
            self._file.write(data)
        except OSError as exc:
            raise RastercliError(f"cannot write {str(self.path)!r}: "
                                 f"{exc.strerror or exc}") from None

    def add_image(self, frame: int, image: np.ndarray) -> None:
        if image.shape != (self.height, self.width, self.channels):
            raise RastercliError(f"frame {frame} is {image.shape[1]}×{image.shape[0]}×"
                                 f"{image.shape[2]}, but the video is {self.width}×{self.height}×"
                                 f"{self.channels}")
        image = np.ascontiguousarray(image, dtype=np.uint8)
        duration = frame_duration_ms(self._count, self._fps)
        self._pending.append((frame, self._pool.submit(frame_chunk, self._previous, image,
                                                       duration)))
        self._previous = image
        self._count += 1
        while self._pending and (self._pending[0][1].done()
                                 or len(self._pending) > _IN_FLIGHT):
            self._finish_oldest()

    def add_png(self, frame: int, data: bytes) -> None:
        from rastercli.animate.writers.video import decode_png

        self.add_image(frame, decode_png(data))

    def _finish_oldest(self) -> None:
        frame, future = self._pending.popleft()
        self._write(future.result())
        if self._on_frame is not None:
            self._on_frame(frame)

    def close(self) -> None:
        """Write the frames still being encoded and move the file into place."""
        try:
            while self._pending:
                self._finish_oldest()
            self._pool.shutdown()
            size = self._file.tell()
            self._file.seek(4)
            self._write(struct.pack("<I", size - 8))
            self._file.close()
            os.replace(self._temporary, self.path)
        except OSError as exc:
            self.abort()
            raise RastercliError(f"cannot write {str(self.path)!r}: "
                                 f"{exc.strerror or exc}") from None
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        """Stop encoding and delete the unfinished file."""
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pending.clear()
        self._file.close()
        self._temporary.unlink(missing_ok=True)
