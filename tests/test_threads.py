"""The render's threads (rastercli.threads): shares, and what a Ctrl-C waits for."""

import gc
import os
import signal
import threading
import time
import weakref

import pytest

from rastercli.threads import run_parts


def test_a_ctrl_c_while_waiting_ends_the_frame_only_once_every_thread_is_done():
    """The other threads' kernels write into the frame's arrays: a KeyboardInterrupt that
    left before they end would free the arrays under them (a crash instead of an exit)."""
    done = []

    def work(part: int) -> None:
        if part == 1:
            time.sleep(0.1)  # the calling thread is waiting for this part by now
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.3)
            done.append(part)

    with pytest.raises(KeyboardInterrupt):
        run_parts(work, [0, 1])
    assert done == [1]


def test_an_error_in_any_part_is_raised_after_all_are_done():
    done = []

    def work(part: int) -> None:
        if part == 0:
            raise ValueError("part 0")
        time.sleep(0.1)
        done.append(part)

    with pytest.raises(ValueError, match="part 0"):
        run_parts(work, [0, 1, 2])
    assert sorted(done) == [1, 2]


def test_a_ctrl_c_during_a_frame_is_raised_when_the_frame_is_done():
    from rastercli.threads import ctrl_c_held

    reached = []
    with pytest.raises(KeyboardInterrupt):
        with ctrl_c_held():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # without the hold, the interrupt is raised here
            reached.append(True)
    assert reached == [True]
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_parts_from_several_threads_at_once_each_run_once():
    """Callers share the workers: a caller that finds none idle runs its parts itself."""
    done = []
    lock = threading.Lock()

    def work(part: tuple[int, int]) -> None:
        time.sleep(0.002)
        with lock:
            done.append(part)

    def caller(c: int) -> None:
        for _ in range(20):
            run_parts(work, [(c, p) for p in range(4)])

    callers = [threading.Thread(target=caller, args=(c,)) for c in range(3)]
    for thread in callers:
        thread.start()
    for thread in callers:
        thread.join()
    assert sorted(done) == sorted([(c, p) for c in range(3) for p in range(4)] * 20)


def test_a_worker_keeps_nothing_of_a_part_once_it_is_done():
    class Arrays:  # stands in for a frame's buffers, held by the part's closure
        pass

    arrays = Arrays()
    gone = weakref.ref(arrays)
    run_parts(lambda part: part, [arrays, arrays])
    del arrays
    gc.collect()
    assert gone() is None
