"""The render's threads: every stage is a serial kernel that releases the GIL, run once per
thread on that thread's share of the work (its bands of rows, its vertices, its triangles).

numba's parallel loops would do the same, but numba compiles a threading wrapper and a
parallel lowering for every kernel with a prange, which made parallel kernels take two to three
times as long to compile as the same loops serial: the cold start is mostly compile. Here the
kernels stay serial, and this module hands out the shares. Each share is owned by one thread,
so no two threads write the same pixel and the output does not depend on the thread count.
"""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

import numba
import numpy as np

Part = TypeVar("Part")
# How the threads are made, as `rastercli bench` reports it.
THREADING = "python threads over GIL-free serial kernels"

_lock = threading.Lock()
_count: int | None = None
_pool: ThreadPoolExecutor | None = None


def thread_count() -> int:
    """The threads a render uses: NUMBA_NUM_THREADS (numba's setting, which users of numba
    programs know), else one per CPU; or what set_thread_count chose."""
    return _count if _count is not None else max(1, int(numba.config.NUMBA_NUM_THREADS))


def set_thread_count(count: int) -> None:
    """Use `count` threads from now on (at most NUMBA_NUM_THREADS, as numba's own)."""
    global _count
    limit = max(1, int(numba.config.NUMBA_NUM_THREADS))
    if not 1 <= count <= limit:
        raise ValueError(f"the thread count must be in 1…{limit}, got {count}")
    _count = count


def _executor() -> ThreadPoolExecutor:
    global _pool
    with _lock:
        if _pool is None:
            _pool = ThreadPoolExecutor(max(1, int(numba.config.NUMBA_NUM_THREADS) - 1),
                                       thread_name_prefix="rastercli")
        return _pool


def _forget_pool() -> None:
    """In a forked child the pool's threads are gone: make a new pool when one is needed."""
    global _pool
    _pool = None


os.register_at_fork(after_in_child=_forget_pool)


def run_parts(work: Callable[[Part], object], parts: Sequence[Part]) -> None:
    """work(part) for every part at once, the first on this thread and the others on the
    pool's; returns when all are done, raising the first part's error if any failed."""
    if len(parts) <= 1:
        for part in parts:
            work(part)
        return
    futures = []
    try:
        for part in parts[1:]:
            futures.append(_executor().submit(work, part))
        work(parts[0])
    finally:
        errors = _outcomes(futures)
    for error in errors:
        if error is not None:
            raise error


def _outcomes(futures: list) -> list[BaseException | None]:
    """Each future's exception (None for success), once every one is done. A Ctrl-C while
    waiting is held until then: the other threads' kernels write into this frame's arrays, and
    leaving before they end would free the arrays under them (a crash, not an exit)."""
    interrupted = False
    outcomes = []
    for future in futures:
        while True:
            try:
                outcomes.append(future.exception())
                break
            except KeyboardInterrupt:
                interrupted = True
    if interrupted:
        raise KeyboardInterrupt
    return outcomes


@contextlib.contextmanager
def ctrl_c_held():
    """Hold a Ctrl-C that comes while the block runs (a frame: its kernels write into arrays on
    every thread) and raise KeyboardInterrupt once the block is done. A KeyboardInterrupt raised
    in the middle, in a handoff to a thread or in numba's unboxing of arguments, could leave a
    thread writing into arrays that the unwinding frees. Only in the main thread, and only when
    SIGINT has Python's own handler."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: caught.append(number))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def interleaved(count: int, threads: int) -> list[np.ndarray]:
    """Indices 0…count - 1 dealt out to `threads` shares round-robin (int64 arrays): share r has
    r, r + threads, …. Bands dealt this way keep the load balanced when the model covers only
    part of the frame. Empty shares are left out."""
    return [np.arange(r, count, threads, dtype=np.int64) for r in range(min(threads, count))]


def contiguous(count: int, threads: int) -> list[tuple[int, int]]:
    """0…count - 1 cut into up to `threads` ranges (start, stop) of nearly equal size."""
    threads = max(1, min(threads, count))
    return [(r * count // threads, (r + 1) * count // threads) for r in range(threads)]
