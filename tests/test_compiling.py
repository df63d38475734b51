"""A cold cache compiles on two cores (rastercli.compiling): the shading kernel in a helper
process, the other stages and the shader's last passes here, and the frame is the same.

The cold case runs in a process of its own with NUMBA_CACHE_DIR in a temporary folder (about
15 s); the others use the kernels this session compiled already.
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from rastercli import Renderer, compiling, kernel_cache, load_scene
from rastercli.kernels import shade as shade_module
from rastercli.scene import override
from tests.helpers import REPO

SIZE = (32, 24)

# In a process with an empty cache: render the default scene, then other settings, and report
# what this process compiled (numba's compile events, by function name), the image, and
# whether each Renderer's stand-in arguments have the types its frame passed.
_COLD = """
import json, sys
import numpy as np
from numba.core import event
compiled = []
class Listener(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Listener())
from rastercli import Renderer, load_scene
from rastercli.kernels import shade
from rastercli.scene import override
first = Renderer(override(load_scene(), size=(32, 24)))
image = first.render(0.0)
seen = len(compiled)
others = [Renderer(override(load_scene(), size=(32, 24), **settings)) for settings in
          [dict(msaa=4, filter="trilinear", background="transparent"), dict(samples=4),
           dict(mode="diffuse", normal_map=False)]]
for renderer in others:
    renderer.render(0.5)
def same_types(renderer):
    arguments = renderer._shade_argument_types()
    jobs = [(shade.shade, arguments)] + shade.last_passes(*arguments)
    return [tuple(kernel.typeof_pyval(a) for a in args) in kernel.overloads
            for kernel, args in jobs]
print(json.dumps({"compiled": compiled[:seen], "image": image.tolist(),
                  "same_types": [same_types(r) for r in [first] + others]}))
"""


def test_a_cold_first_frame_compiles_the_shader_beside_the_other_stages(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), NUMBA_NUM_THREADS="2")
    env.pop(compiling.DISABLE, None)
    done = subprocess.run([sys.executable, "-c", _COLD], env=env, cwd=REPO,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    report = json.loads(done.stdout)
    compiled = set(report["compiled"])
    # This process compiled the stages before shading and the shader's last passes, and
    # loaded the shader the helper compiled.
    assert {"transform_vertices", "rasterize", "setup_attributes", "_light",
            "_finish"} <= compiled
    assert not compiled & {"shade", "_shade_row", "_sample_maps", "_interpolate"}
    expected = Renderer(override(load_scene(), size=SIZE)).render(0.0)
    np.testing.assert_array_equal(np.array(report["image"], np.uint8), expected)
    # The helper's and this process's kernels are of the frames' very types: one signature
    # each in the cache, and every renderer's stand-ins among the compiled signatures.
    for kernel in ("shade.shade", "shade._light", "shade._finish"):
        assert len(list((tmp_path / "cache").glob(f"*/{kernel}-*.nbc"))) == 1, kernel
    assert report["same_types"] == [[True, True, True]] * 4


def fail_helpers(monkeypatch, folder, script="cat > /dev/null; exit 1") -> None:
    """Two threads, and a helper program that runs script and fails: after reading its work, or
    with "exit 1" at once (the work is then given to a process that may have exited already)."""
    program = folder / "fails"
    program.write_text(f"#!/bin/sh\n{script}\n")
    program.chmod(0o755)
    monkeypatch.setattr(compiling, "thread_count", lambda: 2)
    monkeypatch.setattr(compiling.sys, "executable", str(program))


@pytest.fixture(params=["cat > /dev/null; exit 1", "exit 1"], ids=["reads", "exits at once"])
def failing_helper(request, monkeypatch, tmp_path):
    fail_helpers(monkeypatch, tmp_path, request.param)


def test_a_helper_that_fails_costs_only_the_compile(monkeypatch, failing_helper):
    # The shader already compiled here is "missing", and the helper is a program that fails.
    monkeypatch.setattr(compiling, "_missing", lambda kernel, signature: True)
    renderer = Renderer(override(load_scene(), size=SIZE))
    image = renderer.render(0.0)
    assert renderer._compile_helper is None  # waited for
    monkeypatch.undo()
    np.testing.assert_array_equal(image, Renderer(override(load_scene(), size=SIZE)).render(0.0))


@pytest.mark.parametrize("case", ["one thread", "switched off", "all compiled"])
def test_no_helper_is_started_when_it_has_nothing_to_do(monkeypatch, case):
    def no_process(*args, **kwargs):
        raise AssertionError("a helper process was started")

    monkeypatch.setattr(compiling.subprocess, "Popen", no_process)
    if case == "one thread":
        monkeypatch.setattr(compiling, "thread_count", lambda: 1)
        monkeypatch.setattr(compiling, "_missing", lambda kernel, signature: True)
    elif case == "switched off":
        monkeypatch.setenv(compiling.DISABLE, "0")
        monkeypatch.setattr(compiling, "_missing", lambda kernel, signature: True)
    renderer = Renderer(override(load_scene(), size=SIZE))
    renderer.render(0.0)
    arguments = renderer._shade_argument_types()
    assert compiling.compile_beside([(shade_module.shade, arguments)],
                                    here=lambda: shade_module.last_passes(*arguments)) is None


def test_waiting_for_the_helper_is_said_like_compiling(monkeypatch, tmp_path):
    # Only the shader is missing (another process compiles it): the command's listener, which
    # prints the terminal's notice, is still told.
    fail_helpers(monkeypatch, tmp_path)

    monkeypatch.setattr(kernel_cache, "_compiled", False)
    monkeypatch.setattr(compiling, "_missing", lambda kernel, signature: kernel is
                        shade_module.shade)
    told = []
    kernel_cache.when_compiling(lambda: told.append(True))
    try:
        Renderer(override(load_scene(), size=SIZE)).render(0.0)
    finally:
        kernel_cache.when_compiling(None)
    assert told == [True]
