"""A cold kernel cache compiled on two cores: the shading kernel in a helper process while this
process compiles the stages before it.

numba compiles one function at a time in a process, and with an empty cache compiling is
nearly all of a first render: the shading kernel (kernels.shade.shade, with the passes it
calls) the larger part, the vertex, setup and raster kernels most of the rest, one after the
other (the README's "Start-up" gives the times). The kernels of one signature compile to the
same code in any process, and the kernel cache (rastercli.kernel_cache) takes saves from
several processes at once. So when a Renderer's first frame finds the shading kernel neither
compiled in this process nor in the cache, it starts `python -m rastercli.compiling` with the
kernel's signature (numba's types of stand-ins of the arguments every frame passes), which
compiles it into the cache and exits, while the frame goes on compiling the other stages. The
frame waits for the helper before it shades, and then loads the kernel from the cache.

The helper can cost time, never a result: if it fails, is killed or cannot save (a cache
folder that cannot be written), the frame compiles what it does not find, as it would without
one. It is not started with one thread (set_thread_count(1) or NUMBA_NUM_THREADS=1: the user
asked for one core) nor when RASTERCLI_COMPILE_HELPER is "0"; it says nothing and leaves
nothing behind but cache entries, and is stopped when this process exits first.
"""

from __future__ import annotations

import atexit
import importlib
import os
import pickle
import subprocess
import sys
from collections.abc import Callable

from numba.core.dispatcher import Dispatcher

from rastercli import kernel_cache
from rastercli.threads import thread_count

DISABLE = "RASTERCLI_COMPILE_HELPER"  # "0": compile everything in this process


class Helper:
    """A helper process compiling kernels into the cache; wait() before calling them."""

    def __init__(self, process: subprocess.Popen):
        self._process = process
        atexit.register(self._stop)

    def wait(self) -> None:
        """Until the helper is done (whatever its outcome: what it did not save compiles here)."""
        try:
            self._process.wait()
        except BaseException:  # Ctrl-C while waiting: the helper goes with this process
            self._stop()
            raise

    def _stop(self) -> None:
        if self._process.poll() is None:
            self._process.kill()
            self._process.wait()


def compile_beside(there: list[tuple[Dispatcher, tuple]],
                   here: Callable[[], list[tuple[Dispatcher, tuple]]] = list) -> Helper | None:
    """Start a helper that compiles each (kernel, arguments) of `there` for the types of those
    arguments, when some of them are neither compiled in this process nor in the cache, and
    then compile those `here()` lists in this process (kernels that the helper's kernels call
    late, so that it finds them in the cache: the two processes' shares of the work come out
    closer); else None, compiling nothing and not calling here."""
    if os.environ.get(DISABLE) == "0" or thread_count() < 2:
        return None
    wanted = [(kernel, signature) for kernel, signature in map(_signature_of, there)
              if _missing(kernel, signature)]
    if not wanted:
        return None
    package_parent = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    environment = dict(os.environ)
    environment["PYTHONPATH"] = os.pathsep.join(
        [package_parent] + [p for p in environment.get("PYTHONPATH", "").split(os.pathsep) if p])
    try:
        work = pickle.dumps([(kernel.py_func.__module__, kernel.py_func.__qualname__, signature)
                             for kernel, signature in wanted])
        process = subprocess.Popen([sys.executable, "-m", "rastercli.compiling"],
                                   stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                   stderr=subprocess.DEVNULL, env=environment)
    except (OSError, pickle.PicklingError):
        return None
    helper = Helper(process)
    try:
        process.stdin.write(work)
        process.stdin.close()
    except OSError:  # it is gone already (a broken pipe): it compiles nothing
        helper.wait()
        return None
    kernel_cache.compiling_elsewhere()  # the terminal's notice, even if nothing compiles here
    for kernel, signature in map(_signature_of, here()):
        if _missing(kernel, signature):
            kernel.compile(signature)
    return helper


def _signature_of(job: tuple[Dispatcher, tuple]) -> tuple[Dispatcher, tuple]:
    kernel, arguments = job
    return kernel, tuple(kernel.typeof_pyval(argument) for argument in arguments)


def _missing(kernel: Dispatcher, signature: tuple) -> bool:
    """Whether kernel is to compile for signature: not in this process, not in a cache that
    takes what another process saves."""
    return (signature not in kernel.overloads and kernel_cache.can_save(kernel)
            and not kernel_cache.has_entry(kernel, signature))


def _compile_from(stream) -> None:
    """The helper: compile every (module, name, signature) read from stream (a pickled list)."""
    for module, name, signature in pickle.load(stream):
        kernel = getattr(importlib.import_module(module), name)
        kernel.compile(signature)


if __name__ == "__main__":
    _compile_from(sys.stdin.buffer)
