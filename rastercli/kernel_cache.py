"""numba's cache of compiled kernels, kept a cache: whatever state its folder is in costs at most
a compile, never a run.

numba (0.68) lets every fault of its cache end the run: an unreadable index or data file
(truncated, empty, garbage) raises out of the kernel's first call, no writable folder at all
raises when a kernel module is imported, a failed save (a full disk) raises out of the call
that compiled, and two processes that save other signatures of one kernel at once can give
both the same data file, so that the index names one signature's code for the other (numba
writes every file whole, to a temporary name and then `os.replace`, but numbers data files
from an index it read without a lock).

`install()` gives every cached rastercli kernel a cache that
- treats a file it cannot load, or an entry that holds another function's or signature's code,
  as a miss: the entry is removed, the kernel compiled again and saved, and one line on stderr
  names the folder;
- compiles without saving when the folder cannot be written (NUMBA_CACHE_DIR is honoured: the
  kernels are not cached elsewhere instead), with one line saying so once per run, leaving
  nothing half-written (numba removes its temporary file when a write fails);
- saves under a lock on the folder, the data file before the index entry that names it, so
  concurrent processes never pair an index entry with other code and a reader never finds an
  entry whose file is still to come;
- is stale when any file the kernels' code comes from changed, not only the kernel's own:
  numba's stamp is the decorated function's file (its time and size), so a new version of an
  inlined helper or of a constant in another module (kernels/texture.py's into the shader,
  fixedpoint's everywhere) left the old code in the cache, and an upgrade that touched only
  those files would have run it.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import inspect
import itertools
import os
import sys
from collections.abc import Callable, Iterator

from numba.core import config, sigutils
from numba.core.caching import FunctionCache, InTreeCacheLocator, IndexDataCacheFile, NullCache, \
    UserProvidedCacheLocator, _Cache, _CacheLocator
from numba.core.dispatcher import Dispatcher

try:
    import fcntl
except ImportError:  # Windows: saves are not locked, and a mismatched entry is still a miss
    fcntl = None

_PACKAGE = __name__.split(".")[0]
LOCK_NAME = ".rastercli.lock"  # in the cache folder, beside numba's .nbi and .nbc files
_numba_enable_caching = Dispatcher.enable_caching
_said: set[tuple[str, str]] = set()  # (what, folder) already said in this run
_saving_stopped = False  # a save failed: this run saves nothing more
_compiled = False  # a kernel was compiled in this run, not loaded from the cache
_compile_listener: Callable[[], None] | None = None


def when_compiling(listener: Callable[[], None] | None) -> None:
    """Call listener (from whichever thread compiles) before the first kernel this process
    compiles instead of loading it from the cache, or at once when one was compiled already;
    None: no more calls. One listener at a time: the running command's."""
    global _compile_listener
    _compile_listener = listener
    if _compiled and listener is not None:
        listener()


def compiling_elsewhere() -> None:
    """Another process compiles kernels this one waits for (rastercli.compiling): the listener
    is told as if this one compiled."""
    _compiling()


def _compiling() -> None:
    global _compiled
    if not _compiled:
        _compiled = True
        if _compile_listener is not None:
            _compile_listener()


def can_save(kernel: Dispatcher) -> bool:
    """Whether what another process compiles for kernel reaches this one: its cache is a
    KernelCache and saving has not failed in this run."""
    return isinstance(kernel._cache, KernelCache) and not _saving_stopped


def _cache_index(kernel: Dispatcher) -> dict:
    """kernel's cache index as it is on disk (entries not loaded, nor checked: a damaged entry
    is found when it is loaded); empty without a KernelCache or when the index cannot be read,
    which loading will rebuild."""
    cache = kernel._cache
    if not isinstance(cache, KernelCache):
        return {}
    try:
        return cache._cache_file._load_index()
    except Exception:
        return {}


def has_entry(kernel: Dispatcher, signature: tuple) -> bool:
    """Whether kernel's cache holds an entry for signature."""
    index = _cache_index(kernel)
    return bool(index) and kernel._cache._index_key(signature, kernel.targetctx.codegen()) in index


def is_ready(kernel: Dispatcher) -> bool:
    """Whether a call of kernel (whose callers all pass the same types) needs no compile: it is
    compiled in this process, or its cache holds an entry."""
    return bool(kernel.signatures) or bool(_cache_index(kernel))


def install() -> None:
    """Give every rastercli kernel decorated with cache=True from now on the guarded cache.

    Called by rastercli.kernels before any kernel module is imported; other numba functions in
    the process keep numba's own cache."""
    Dispatcher.enable_caching = _enable_caching


def _enable_caching(dispatcher: Dispatcher) -> None:
    if (dispatcher.py_func.__module__ or "").split(".")[0] != _PACKAGE:
        _numba_enable_caching(dispatcher)
        return
    dispatcher._cache = cache_for(dispatcher.py_func)


def cache_for(py_func: Callable) -> _Cache:
    """The cache of one kernel: a KernelCache in the folder numba chooses, or no cache (and one
    line on stderr) when NUMBA_CACHE_DIR, or every folder numba tries, cannot be written."""
    source = inspect.getfile(py_func)
    if config.CACHE_DIR:
        wanted = UserProvidedCacheLocator(py_func, source)
        error = _write_error(wanted)
        if error is not None:
            _cannot_write(wanted.get_cache_path(), error)
            return _NoCache()
    try:
        return KernelCache(py_func)
    except RuntimeError as exc:  # numba found no folder it can write (caching.CacheImpl)
        in_tree = InTreeCacheLocator(py_func, source)
        _cannot_write(in_tree.get_cache_path(), _write_error(in_tree) or exc)
        return _NoCache()


class _NoCache(NullCache):
    """No cache: every kernel compiles (and says so, as a miss of KernelCache does)."""

    def load_overload(self, sig, target_context):
        _compiling()
        return None


class KernelCache(FunctionCache):
    """numba's FunctionCache with every fault a miss (see the module's docstring)."""

    def __init__(self, py_func):
        super().__init__(py_func)
        stamp = (self._impl.locator.get_source_stamp(), kernel_sources_digest())
        self._cache_file = _LockedIndexDataFile(self._cache_path, self._impl.filename_base,
                                                stamp)

    def load_overload(self, sig, target_context):
        try:
            loaded = super().load_overload(sig, target_context)
        except Exception as exc:
            with contextlib.suppress(OSError):  # a folder that cannot be written says so on save
                self._cache_file.discard(self._index_key(sig, target_context.codegen()))
            _say("damaged", self._cache_path,
                 f"the kernel cache in {self._cache_path} is damaged ({_reason(exc)}); "
                 f"rebuilding the damaged entries")
            loaded = None
        if loaded is None:
            _compiling()
        return loaded

    def _load_overload(self, sig, target_context):
        """numba's, with the entry checked before its code is loaded into the process."""
        if not self._enabled:
            return None
        entry = self._cache_file.load(self._index_key(sig, target_context.codegen()))
        if entry is None:
            return None
        _check_entry(entry, self._py_func, sig)
        return self._impl.rebuild(target_context, entry)

    def save_overload(self, sig, data):
        global _saving_stopped
        if _saving_stopped:
            return
        try:
            super().save_overload(sig, data)
        except Exception as exc:
            _saving_stopped = True
            _cannot_write(self._cache_path, exc)


@functools.cache
def kernel_sources_digest() -> str:
    """The SHA-256 of every file the compiled kernels' code comes from: the modules of
    rastercli/kernels and rastercli/fixedpoint.py, whose constants they read."""
    package = os.path.dirname(os.path.abspath(__file__))
    kernels = os.path.join(package, "kernels")
    names = sorted(os.path.join(kernels, name) for name in os.listdir(kernels)
                   if name.endswith(".py"))
    digest = hashlib.sha256()
    for path in names + [os.path.join(package, "fixedpoint.py")]:
        with open(path, "rb") as source:
            data = source.read()
        digest.update(f"{os.path.basename(path)} {len(data)}\n".encode())
        digest.update(data)
    return digest.hexdigest()


class _MismatchedEntry(Exception):
    pass


def _check_entry(entry: tuple, py_func: Callable, sig) -> None:
    """Raise _MismatchedEntry unless a cache entry (as CompileResult._reduce lays it out:
    library, function descriptor, environment, signature, ...) holds py_func's code for sig."""
    _, function, _, signature, *_ = entry
    if (function.modname, function.qualname) != (py_func.__module__, py_func.__qualname__):
        raise _MismatchedEntry(f"its entry holds the code of {function.qualname}")
    args, _ = sigutils.normalize_signature(sig)
    if tuple(signature.args) != tuple(args):
        raise _MismatchedEntry("its entry holds the code of another signature")


class _LockedIndexDataFile(IndexDataCacheFile):
    """numba's index and data files, changed only under the folder's lock, data first."""

    def save(self, key, data):
        with _folder_lock(self._cache_path):
            overloads = self._index_or_empty()
            taken = set(overloads.values())
            name = overloads.get(key) or next(
                name for name in map(self._data_name, itertools.count(1)) if name not in taken)
            self._save_data(name, data)
            overloads[key] = name
            self._save_index(overloads)

    def discard(self, key) -> None:
        """Remove the entry of key and its data file; an index that cannot be read goes whole
        (its data files are numbered again, and overwritten, from the next save)."""
        with _folder_lock(self._cache_path):
            try:
                overloads = self._load_index()
            except Exception:
                _remove(self._index_path)
                return
            name = overloads.pop(key, None)
            if name is not None:
                self._save_index(overloads)
                _remove(self._data_path(name))

    def _index_or_empty(self) -> dict:
        try:
            return self._load_index()
        except Exception:  # damaged: the save replaces it
            return {}


@contextlib.contextmanager
def _folder_lock(folder: str) -> Iterator[None]:
    """An exclusive lock on the cache folder for as long as the block runs, where the file
    system has locks (on one without, numba's unlocked behaviour)."""
    fd = os.open(os.path.join(folder, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o666)
    try:
        if fcntl is not None:
            with contextlib.suppress(OSError):
                fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing releases the lock


def _remove(path: str) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.remove(path)


def _write_error(locator: _CacheLocator) -> OSError | None:
    """Why numba cannot write into the locator's folder, or None when it can (it creates the
    folder and a temporary file, as numba does before it chooses a folder)."""
    try:
        locator.ensure_cache_path()
    except OSError as exc:
        return exc
    return None


def _cannot_write(folder: str, error: BaseException) -> None:
    _say("unwritable", "", f"cannot write the kernel cache in {folder} ({_reason(error)}); "
                           f"this run compiles the kernels without saving them")


def _reason(error: BaseException) -> str:
    text = (error.strerror if isinstance(error, OSError) and error.strerror else str(error))
    return f"{type(error).__name__}: {text.splitlines()[0] if text else 'no message'}"


def _say(what: str, folder: str, line: str) -> None:
    """One warning line on stderr, the first time this run has this to say about this folder."""
    if (what, folder) not in _said:
        _said.add((what, folder))
        print(f"warning: {line}", file=sys.stderr)
