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
from typing import TypeVar

import numba
import numpy as np

Part = TypeVar("Part")
# How the threads are made, as `rastercli bench` reports it.
THREADING = "python threads over GIL-free serial kernels"

_lock = threading.Lock()
_count: int | None = None
_idle: list[_Worker] = []  # the workers not running a part now
_started = 0  # workers made in this process: at most NUMBA_NUM_THREADS - 1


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


class _Worker:
    """A thread that runs one part at a time, handed to it by releasing a lock it waits on and
    handed back by releasing another: no queue and no future in between, each of which costs a
    wake-up and Python of its own. A stage's parts are a few milliseconds, and at five stages a
    frame the handoff is counted in every frame (ThreadPoolExecutor's took 31 µs for two empty
    parts on a 2-core host, these 19)."""

    def __init__(self, name: str):
        self._go = threading.Lock()
        self._go.acquire()
        self._done = threading.Lock()
        self._done.acquire()
        self._job: tuple[Callable, object] | None = None
        self._error: BaseException | None = None
        # A daemon: it holds nothing between parts, and run_parts waits for every part it gave.
        threading.Thread(target=self._serve, name=name, daemon=True).start()

    def _serve(self) -> None:
        while True:
            self._go.acquire()
            work, part = self._job
            self._job = None
            try:
                work(part)
            except BaseException as error:  # raised on the calling thread, as its own
                self._error = error
            del work, part  # an idle worker keeps no frame's arrays alive
            self._done.release()

    def start(self, work: Callable[[Part], object], part: Part) -> None:
        self._error = None
        self._job = (work, part)
        self._go.release()

    def wait(self) -> tuple[BaseException | None, bool]:
        """The part's error (None for success) once it is done, and whether a Ctrl-C came while
        waiting: it is held until then (the part's kernel writes into this frame's arrays, and
        leaving before it ends would free the arrays under it: a crash, not an exit)."""
        interrupted = False
        while True:
            try:
                self._done.acquire()
                error, self._error = self._error, None
                return error, interrupted
            except KeyboardInterrupt:
                interrupted = True


def _take_workers(count: int) -> list[_Worker]:
    """Up to count idle workers, made when there are fewer than NUMBA_NUM_THREADS - 1."""
    global _started
    with _lock:
        taken = [_idle.pop() for _ in range(min(count, len(_idle)))]
        while len(taken) < count and _started < int(numba.config.NUMBA_NUM_THREADS) - 1:
            _started += 1
            taken.append(_Worker(f"rastercli-{_started}"))
        return taken


def _forget_workers() -> None:
    """In a forked child the workers' threads are gone: make new ones when they are needed."""
    global _lock, _started
    _lock = threading.Lock()
    _idle.clear()
    _started = 0


os.register_at_fork(after_in_child=_forget_workers)


def run_parts(work: Callable[[Part], object], parts: Sequence[Part]) -> None:
    """work(part) for every part at once, the first on this thread and the others on workers'
    (those beyond the workers there are on this thread too, after the first); returns when all
    are done, raising the error of the first part that failed, if any, and then a Ctrl-C that
    came while waiting."""
    if len(parts) <= 1:
        for part in parts:
            work(part)
        return
    workers = _take_workers(len(parts) - 1)
    errors: dict[int, BaseException] = {}
    interrupted = False
    try:
        for index, worker in enumerate(workers, 1):
            worker.start(work, parts[index])
        for index in [0, *range(1 + len(workers), len(parts))]:
            try:
                work(parts[index])
            except BaseException as error:
                errors[index] = error
    finally:
        for index, worker in enumerate(workers, 1):
            error, held = worker.wait()
            if error is not None:
                errors[index] = error
            interrupted |= held
        with _lock:
            _idle.extend(workers)
    if errors:
        raise errors[min(errors)]
    if interrupted:
        raise KeyboardInterrupt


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
