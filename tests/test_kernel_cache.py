"""numba's kernel cache is only a cache: damaged, unwritable or shared, it costs a compile at
most, never a run (rastercli.kernel_cache).

Every case runs `rastercli render` in a process of its own with NUMBA_CACHE_DIR in a temporary
folder, at 32×24 (the kernels compile the same at any size). One cache, filled by two cold
renders started at once, is copied for each case that needs a filled one; a cold compile is
about 35 s of CPU, so the module holds five.
"""

import importlib
import os
import re
import resource
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, kernel_cache, load_scene
from rastercli.kernels.raster import rasterize
from rastercli.scene import override
from tests.helpers import REPO

SIZE = (32, 24)
# The kernels a render dispatches from Python (pipeline.Renderer): a warm run loads these five
# from the cache, and a damaged one of them is found at the first call.
DISPATCHED = ("vertex.transform_vertices", "setup.setup_chunks", "raster.rasterize",
              "shade.setup_attributes", "shade.shade")


def start(cache: Path, out: Path, **popen) -> subprocess.Popen:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    return subprocess.Popen([sys.executable, "-m", "rastercli", "render", "--size",
                             "{}x{}".format(*SIZE), "-o", str(out)], env=env, cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **popen)


def render(cache: Path, out: Path, **popen) -> tuple[int, list[str]]:
    """Exit status and stderr's lines of one `rastercli render` into out."""
    process = start(cache, out, **popen)
    _, stderr = process.communicate()
    return process.returncode, stderr.splitlines()


def files(folder: Path) -> dict[str, tuple[int, int, int]]:
    """Every file under folder: (inode, size, mtime) by relative path; numba replaces a file it
    saves, so a new inode is a save."""
    return {str(p.relative_to(folder)): (p.stat().st_ino, p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(folder.rglob("*")) if p.is_file()}


def entry(cache: Path, kernel: str, suffix: str) -> Path:
    """The index (.nbi) or first data file (.1.nbc) of a kernel, e.g. 'raster.rasterize'."""
    (path,) = cache.glob(f"*/{kernel}-*.py*{suffix}")
    return path


def assert_warm(cache: Path, out: Path, expected: bytes) -> None:
    """A render that compiles nothing (saves no file) and writes the expected bytes."""
    before = files(cache)
    status, stderr = render(cache, out)
    assert (status, stderr) == (0, [])
    assert files(cache) == before
    assert out.read_bytes() == expected


@pytest.fixture(scope="module")
def reference() -> np.ndarray:
    return Renderer(override(load_scene(), size=SIZE)).render(0.0)


@pytest.fixture(scope="module")
def filled(tmp_path_factory):
    """An empty cache folder, two cold renders into it started at once, then a third."""
    work = tmp_path_factory.mktemp("concurrent")
    cache = work / "cache"
    pictures = [work / "cold1.png", work / "cold2.png"]
    cold = [start(cache, picture) for picture in pictures]
    results = []
    for process in cold:
        _, stderr = process.communicate()
        results.append((process.returncode, stderr.splitlines()))
    return cache, results, pictures, work


def test_two_cold_renders_into_one_empty_cache_at_once(filled, reference):
    cache, results, pictures, work = filled
    assert results == [(0, []), (0, [])]
    for picture in pictures:
        np.testing.assert_array_equal(np.asarray(Image.open(picture)), reference)
    assert pictures[0].read_bytes() == pictures[1].read_bytes()
    assert not [name for name in files(cache) if ".tmp." in name]
    assert_warm(cache, work / "warm.png", pictures[0].read_bytes())


def test_a_damaged_cache_is_rebuilt_with_one_line_and_is_warm_again(filled, tmp_path):
    cache, _, pictures, _ = filled
    expected = pictures[0].read_bytes()
    damaged = tmp_path / "cache"
    shutil.copytree(cache, damaged)
    # The case, a restored archive cut short: every data file cut to 100 bytes. The
    # helpers' are read when a kernel that calls them compiles again.
    for path in damaged.rglob("*.nbc"):
        path.write_bytes(path.read_bytes()[:100])
    vertex, setup, raster, attributes, shade = DISPATCHED
    entry(damaged, vertex, ".1.nbc").write_bytes(b"")
    entry(damaged, attributes, ".1.nbc").write_bytes(b"\x00not numba's data " * 64)
    entry(damaged, setup, ".nbi").write_bytes(b"")
    entry(damaged, raster, ".nbi").write_bytes(b"\x00not numba's index " * 64)
    # An index that names other code: the shader's entry holds the raster kernel's data.
    entry(damaged, shade, ".1.nbc").write_bytes(entry(cache, raster, ".1.nbc").read_bytes())

    status, stderr = render(damaged, tmp_path / "repaired.png")
    assert status == 0, stderr
    assert len(stderr) == 1, stderr
    assert stderr[0].startswith(f"warning: the kernel cache in {damaged}{os.sep}")
    assert "is damaged" in stderr[0] and stderr[0].endswith("rebuilding the damaged entries")
    assert (tmp_path / "repaired.png").read_bytes() == expected
    assert not [name for name in files(damaged) if ".tmp." in name]
    assert_warm(damaged, tmp_path / "warm.png", expected)


def test_a_cache_folder_that_cannot_be_created_costs_only_the_compile(filled, tmp_path):
    # Root may write into any folder whatever its mode, but nobody can make a folder under a
    # file: the path fails as a read-only folder does, in numba's check before it caches.
    _, _, pictures, _ = filled
    expected = pictures[0].read_bytes()
    blocker = tmp_path / "a-file"
    blocker.write_bytes(b"not a folder")
    cache = blocker / "cache"
    status, stderr = render(cache, tmp_path / "out.png")
    assert status == 0, stderr
    assert len(stderr) == 1, stderr
    assert stderr[0].startswith(f"warning: cannot write the kernel cache in {cache}{os.sep}")
    assert stderr[0].endswith("this run compiles the kernels without saving them")
    assert (tmp_path / "out.png").read_bytes() == expected
    assert blocker.read_bytes() == b"not a folder"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file", "out.png"]


def test_a_full_disk_costs_only_the_compile_and_leaves_nothing_half_written(filled, tmp_path):
    # RLIMIT_FSIZE stops every write past 8 KiB, root's too, as a full disk would: the
    # picture (under 1 KiB) and numba's indexes (1-4 KiB) fit, none of its data files do.
    _, _, pictures, _ = filled
    expected = pictures[0].read_bytes()
    cache = tmp_path / "cache"

    def limit_file_size():
        resource.setrlimit(resource.RLIMIT_FSIZE, (8192, 8192))

    status, stderr = render(cache, tmp_path / "out.png", preexec_fn=limit_file_size)
    assert status == 0, stderr
    assert len(stderr) == 1, stderr
    assert stderr[0].startswith(f"warning: cannot write the kernel cache in {cache}{os.sep}")
    assert "File too large" in stderr[0]
    assert (tmp_path / "out.png").read_bytes() == expected
    # No data file, no temporary file, and no index entry naming a data file that is not there.
    assert [Path(name).name for name in files(cache)] == [kernel_cache.LOCK_NAME]


def test_no_writable_folder_at_all_is_one_line_and_no_cache(monkeypatch, capsys):
    # A read-only install with a read-only home: numba finds no folder and would raise when the
    # kernel module is imported. Here numba may only try NUMBA_CACHE_DIR, and it is not set.
    import numba.core.config

    monkeypatch.setattr(numba.core.config, "CACHE_DIR", "")
    monkeypatch.setattr(numba.core.config, "CACHE_LOCATOR_CLASSES", "UserProvidedCacheLocator")
    monkeypatch.setattr(kernel_cache, "_said", set())
    for _ in range(2):
        assert type(kernel_cache.cache_for(rasterize.py_func)).__name__ == "_NoCache"
    (line,) = capsys.readouterr().err.splitlines()
    folder = Path(rasterize.py_func.__code__.co_filename).parent / "__pycache__"
    assert line.startswith(f"warning: cannot write the kernel cache in {folder} (")


def test_every_cached_kernel_of_the_package_has_the_guarded_cache():
    # The guard is in each kernel's cache, not at the places that call it, so every first call
    # is covered (render, animate, Dask workers, bench, and a caller compiling its helpers):
    # what must hold is that no kernel decorated with cache=True got numba's own cache.
    from numba.core.caching import NullCache
    from numba.core.dispatcher import Dispatcher

    # Kernels are @njit(..., cache=True); helpers only kernels call are @helper (always cached).
    decorator = re.compile(r"^@((numba\.)?n?jit\(.*\bcache=True|helper\b)", re.MULTILINE)
    package = REPO / "rastercli"
    checked = 0
    for source in sorted(package.rglob("*.py")):
        decorated = len(decorator.findall(source.read_text()))
        if not decorated:
            continue
        module = importlib.import_module(
            ".".join(source.relative_to(REPO).with_suffix("").parts))
        caches = [value._cache for value in vars(module).values()
                  if isinstance(value, Dispatcher) and value.py_func.__module__ == module.__name__
                  and not isinstance(value._cache, NullCache)]
        assert [type(cache) for cache in caches] == [kernel_cache.KernelCache] * decorated, source
        checked += decorated
    assert checked >= len(DISPATCHED)


def test_two_saves_of_other_signatures_at_once_keep_apart(tmp_path, monkeypatch):
    # Two saves into one kernel's index at once, through two handles on the folder as two
    # processes have them: the first is held while it writes its data file until the second
    # is inside the lock and has read the index, or for 2 s. Unlocked, both read an empty
    # index and take data file 1.
    first, second = (kernel_cache._LockedIndexDataFile(str(tmp_path), "kernel", "stamp")
                     for _ in range(2))
    second_inside = threading.Event()
    second_saves = threading.Thread(target=second.save, args=("B", "code of B"))
    save_data = first._save_data
    read_index = second._index_or_empty

    def held_save_data(name, data):
        second_saves.start()
        second_inside.wait(timeout=2)
        save_data(name, data)

    def signalled_read_index():
        overloads = read_index()
        second_inside.set()
        return overloads

    monkeypatch.setattr(first, "_save_data", held_save_data)
    monkeypatch.setattr(second, "_index_or_empty", signalled_read_index)
    first.save("A", "code of A")
    second_saves.join()
    assert (first.load("A"), first.load("B")) == ("code of A", "code of B")
    assert sorted(p.name for p in tmp_path.glob("*.nbc")) == ["kernel.1.nbc", "kernel.2.nbc"]


def test_a_changed_helper_in_another_file_is_not_run_from_the_cache(tmp_path):
    """numba's cache stamp is the kernel's own file: a new version of a helper inlined from
    another file (here the shader's texel values, kernels/texture.py) must not be served the
    old code from the cache (kernel_cache.kernel_sources_digest)."""
    tree = tmp_path / "tree"
    shutil.copytree(REPO / "rastercli", tree / "rastercli",
                    ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(tree))

    def picture(name: str) -> np.ndarray:
        out = tmp_path / name
        subprocess.run([sys.executable, "-m", "rastercli", "render", "--size",
                        "{}x{}".format(*SIZE), "-o", str(out)], env=env, cwd=tmp_path,
                       check=True, capture_output=True)
        return np.asarray(Image.open(out))

    before = picture("before.png")
    texture = tree / "rastercli" / "kernels" / "texture.py"
    source = texture.read_text()
    assert source.count("_UNIT_OF_BYTE = np.arange(256) / 255.0") == 1
    texture.write_text(source.replace("_UNIT_OF_BYTE = np.arange(256) / 255.0",
                                      "_UNIT_OF_BYTE = np.arange(256)[::-1] / 255.0"))
    after = picture("after.png")  # the same cache folder
    assert (before != after).any(axis=2).sum() > 20  # the maps read inverted: the new code ran


def test_the_obj_scan_counts_as_compiled_once_it_is_in_the_cache(tmp_path):
    """mesh.parse_obj reads mid-size files with the compiled scan only when that costs no
    compile: not in an empty cache, then in this process once compiled, and in a new one."""
    from rastercli.scene import EMBEDDED_MESH

    script = ("import sys; import rastercli.mesh as m; from rastercli.obj_scan import "
              "scan_is_compiled; before = scan_is_compiled(); m.COMPILED_SCAN_BYTES = 0; "
              "m.read_obj(sys.argv[1]); print(before, scan_is_compiled())")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    said = [subprocess.run([sys.executable, "-c", script, str(EMBEDDED_MESH)], env=env,
                           cwd=REPO, capture_output=True, text=True, check=True).stdout.split()
            for _ in range(2)]
    assert said == [["False", "True"], ["True", "True"]]
