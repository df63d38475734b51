"""Writers: where rendered frames go, each file whole or not at all.

A writer takes frames in order through `add_image(frame, image)` (or `add_png(frame, data)` for
frames already encoded, as Dask workers send them) and is used as a context manager: closed
(finished) when the block ends normally, aborted (nothing left under a final name) when it raises.
"""

from __future__ import annotations

import os
import sys
import threading

import numpy as np

# Encoder threads and ffmpeg run at this niceness (Linux, where it is per thread): they take the
# time the renderer leaves a core idle (its serial passes, the Python between kernels) instead of
# stretching its parallel kernels, whose static split waits for the slowest thread. A full queue
# makes the renderer wait, and then they have the cores to themselves.
HELPER_NICENESS = 10


def lower_priority(thread_id: int | None = None) -> None:
    """Give a thread (default: the calling one) or a new process HELPER_NICENESS, on Linux."""
    if sys.platform.startswith("linux"):
        try:
            os.setpriority(os.PRIO_PROCESS, thread_id or threading.get_native_id(),
                           HELPER_NICENESS)
        except OSError:
            pass


def changed_box(previous: np.ndarray, image: np.ndarray) -> tuple[int, int, int, int] | None:
    """(top, left, bottom, right) of the smallest rectangle holding every pixel in which image
    differs from previous (both (H, W, C)), or None where nothing differs: what an animated
    format's frame after the first needs to hold."""
    height, width, channels = image.shape
    differs = previous.reshape(height, width * channels) != image.reshape(height, -1)
    rows = np.flatnonzero(differs.any(axis=1))  # reductions along rows: numpy's fast ones
    if not len(rows):
        return None
    values = np.flatnonzero(differs[rows[0]:rows[-1] + 1].any(axis=0))
    return (int(rows[0]), int(values[0]) // channels, int(rows[-1]) + 1,
            int(values[-1]) // channels + 1)


class Writer:
    """The context-manager protocol every writer follows (see the module's docstring)."""

    def close(self) -> None:
        raise NotImplementedError

    def abort(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self.abort()


