"""PNG frame files, encoded in a small thread pool while the next frame renders."""

from __future__ import annotations

import collections
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Callable

import numpy as np

from rastercli.animate.targets import FrameFiles
from rastercli.animate.writers import Writer, lower_priority
from rastercli.errors import RastercliError
from rastercli.output import atomic_write_bytes, encode_png_fast

_PNG_THREADS = 2


class FrameFileWriter(Writer):
    """Writes frames as PNG files in a small thread pool of low priority, so that the caller
    renders the next frame meanwhile, each with the PNG text chunks `text_of(frame)` (its
    provenance); frames given as PNG bytes are written as they are. `on_frame(frame)` is called
    in the caller's thread once a file is complete. Files are only ever written by the pool: a
    Ctrl-C in the caller's thread cannot stop one half-way.

    As a context manager: on an exception (Ctrl-C included) the frames not yet started are
    dropped and those being written are finished, so only whole files remain.
    """

    def __init__(self, files: FrameFiles, text_of: Callable[[int], dict[str, str]],
                 on_frame: Callable[[int], None] | None = None):
        self.files = files
        self._text_of = text_of
        self._on_frame = on_frame
        self._pool = ThreadPoolExecutor(_PNG_THREADS, thread_name_prefix="png-writer",
                                        initializer=lower_priority)
        self._pending: collections.deque[tuple[int, Future]] = collections.deque()

    def add_image(self, frame: int, image: np.ndarray) -> None:
        self._add(frame, self._pool.submit(self._encode_and_write, frame, image))

    def add_png(self, frame: int, data: bytes) -> None:
        self._add(frame, self._pool.submit(self._write, frame, data))

    def _encode_and_write(self, frame: int, image: np.ndarray) -> None:
        self._write(frame, encode_png_fast(image, self._text_of(frame)))

    def _write(self, frame: int, data: bytes) -> None:
        path = self.files.path_of(frame)
        try:
            atomic_write_bytes(path, data)
        except OSError as exc:
            raise RastercliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None

    def _add(self, frame: int, future: Future) -> None:
        self._pending.append((frame, future))
        # Keep a few frames in flight: enough to overlap, few enough to bound memory.
        while self._pending and (self._pending[0][1].done()
                                 or len(self._pending) > 2 * _PNG_THREADS):
            self._finish_oldest()

    def _finish_oldest(self) -> None:
        frame, future = self._pending.popleft()
        future.result()
        if self._on_frame is not None:
            self._on_frame(frame)

    def close(self) -> None:
        """Wait until every frame is written."""
        while self._pending:
            self._finish_oldest()
        self._pool.shutdown()

    def abort(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pending.clear()

