"""Property tests (hypothesis) of what reads user input, and of the renderer on random meshes.

The readers, `rastercli.mesh.read_obj`, `rastercli.scene.load_scene` and `parse_scene`, given
garbled, truncated and random input, return a valid result or raise the library's own error
(a RastercliError) whose message names the file and the line (OBJ) or the key (scene) — never
another exception, never a hang. The renderer, given random small meshes (degenerate triangles,
vertices behind the camera, on the near plane, far outside the screen), keeps its buffers finite
and consistent.

`make test` runs a few thousand cases in all, derandomized so that every run sees the same ones.
Input a property does not cover is rejected with hypothesis' assume/reject, never skipped by an
early return, and the run ends with a line saying how many valid cases ran; a test that ran fewer
than VALID_SHARE_FLOOR of the cases asked fails.
RASTERCLI_FUZZ_EXAMPLES=N runs N cases per test with fresh random seeds (and keeps failures in
.hypothesis/ to replay), e.g. `RASTERCLI_FUZZ_EXAMPLES=100000 .venv/bin/python -m pytest
tests/test_fuzz.py`.

Each bug fuzzing found has a test of its own, with the minimal input hypothesis found as an
explicit example (they were fixed, and these tests keep them fixed); the general strategies keep
clear of those inputs.
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import dataclasses
import functools
import itertools
import json
import math
import os
import re
import shutil
import signal
import tempfile
import tomllib
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, reject, settings
from hypothesis import strategies as st

from rastercli import Renderer
from rastercli import scene as scene_module
from rastercli.errors import MeshError, SceneError
from rastercli.mesh import Mesh, compute_tangents, read_obj
from rastercli.scene import (Camera, Light, RenderSettings, Scene, Shading, Textures, Vehicle,
                             load_scene, parse_scene)
from rastercli.transforms import clip_from_view, view_from_world
from tests.helpers import screen_to_view, tiny_scene, write_obj, write_png
from tests.test_hard_cases import GEN, convex_coverage, snapped_screen

_REQUESTED = os.environ.get("RASTERCLI_FUZZ_EXAMPLES")
TIME_LIMIT_S = 10.0  # per case: far above any real one (milliseconds); a hang fails with its input


# Per fuzz test that ran: the cases asked for, the cases tried, and the valid ones (the test ran
# to its end: neither rejected by assume/reject nor failed). A strategy whose input is mostly
# rejected would test nothing and still pass; `fuzz_report` says how many ran and sets a floor.
ASKED: dict[str, int] = {}
TRIED: collections.Counter[str] = collections.Counter()
VALID: collections.Counter[str] = collections.Counter()
VALID_SHARE_FLOOR = 0.9  # of the cases asked, per test


def fuzz(examples: int):
    """Settings for one fuzz test: `examples` cases by default (derandomized), or
    RASTERCLI_FUZZ_EXAMPLES of them with random seeds; and the count of its valid cases."""
    fuzz_settings = settings(
        max_examples=int(_REQUESTED) if _REQUESTED else examples,
        derandomize=_REQUESTED is None,
        deadline=timedelta(seconds=5),
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                               HealthCheck.filter_too_much],
    )

    def apply(test):
        name = test.__name__
        ASKED[name] = fuzz_settings.max_examples
        inner = test.hypothesis.inner_test  # hypothesis lets a wrapper replace it

        @functools.wraps(inner)
        def counted(*args, **kwargs):
            TRIED[name] += 1
            inner(*args, **kwargs)
            VALID[name] += 1

        test.hypothesis.inner_test = counted
        return fuzz_settings(test)

    return apply


@pytest.fixture(scope="module", autouse=True)
def fuzz_report(summary_lines):
    """After the module: a line at the end of the run of how many valid cases ran, and a failure
    naming every fuzz test that ran fewer than VALID_SHARE_FLOOR of the cases asked."""
    yield
    ran = [name for name in ASKED if TRIED[name]]
    if not ran:
        return
    fewest = min(ran, key=lambda name: VALID[name] / ASKED[name])
    summary_lines.append(
        f"fuzz: {sum(VALID[n] for n in ran)} valid cases of {sum(TRIED[n] for n in ran)} tried "
        f"in {len(ran)} tests; fewest valid: {fewest}, {VALID[fewest]} of {ASKED[fewest]} asked")
    starved = {name: f"{VALID[name]} valid of {ASKED[name]} asked ({TRIED[name]} tried)"
               for name in ran if VALID[name] < VALID_SHARE_FLOOR * ASKED[name]}
    assert not starved, starved


@contextlib.contextmanager
def no_hang(seconds: float = TIME_LIMIT_S):
    """Fail (with the input, through hypothesis) instead of hanging."""
    def timeout(signum, frame):
        raise TimeoutError(f"no result after {seconds} s")

    previous = signal.signal(signal.SIGALRM, timeout)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


_FOLDER = Path(tempfile.mkdtemp(prefix="rastercli-fuzz-"))
atexit.register(shutil.rmtree, _FOLDER, ignore_errors=True)
_NAMES = itertools.count()
_RECENT: collections.deque[Path] = collections.deque()


def new_file(data: bytes, suffix: str) -> Path:
    """A fresh file per case, since the renderer caches meshes by path, mtime and size; only
    the last few are kept, so that long runs stay small on disk."""
    path = _FOLDER / f"case{next(_NAMES)}{suffix}"
    path.write_bytes(data)
    _RECENT.append(path)
    while len(_RECENT) > 8:
        _RECENT.popleft().unlink(missing_ok=True)
    return path


# --- OBJ --------------------------------------------------------------------------------------

WEIRD_NUMBERS = ["nan", "-nan", "inf", "-Infinity", "1e400", "-1e400", "0x10", "1_0", "1e",
                 "", ".", "-", "+", "--1", "1.2.3", "1e5e5", "½", "\x00", "0" * 400]
FLOAT32_MAX = float(np.finfo(np.float32).max)


def number_tokens(max_magnitude: float = FLOAT32_MAX):
    return st.one_of(
        st.floats(-1e3, 1e3).map(repr),
        st.floats(-max_magnitude, max_magnitude).map(repr),
        st.integers(-10**6, 10**6).map(str),
        st.sampled_from(WEIRD_NUMBERS),
    )


def index_tokens(count: int, max_index: int = 2**62):
    index = st.one_of(st.integers(-count - 2, count + 2), st.integers(-max_index, max_index))
    part = st.one_of(index.map(str), st.just(""), st.sampled_from(["x", "+1", "01", "1.0", "-0"]))
    return st.one_of(
        index.map(str),
        st.lists(part, min_size=2, max_size=4).map("/".join),
        st.sampled_from(["/", "//", "1//", "/1/", "f"]),
    )


@st.composite
def obj_texts(draw, max_magnitude: float = FLOAT32_MAX, max_index: int = 2**62) -> str:
    """OBJ files as exporters write them (v, vt, vn, faces in every corner form, positive and
    negative indices, polygons, other statements, comments, CRLF), with up to three statements
    replaced by malformed ones."""
    nv, nt, nn = draw(st.integers(1, 10)), draw(st.integers(0, 5)), draw(st.integers(0, 5))
    number = st.one_of(st.floats(-100, 100).map(repr), st.integers(-5, 5).map(str),
                       st.floats(-max_magnitude, max_magnitude).map(repr))
    lines = [f"v {' '.join(draw(st.lists(number, min_size=3, max_size=7)))}" for _ in range(nv)]
    lines += [f"vt {' '.join(draw(st.lists(number, min_size=1, max_size=3)))}" for _ in range(nt)]
    lines += [f"vn {' '.join(draw(st.lists(number, min_size=3, max_size=3)))}" for _ in range(nn)]
    forms = ["p"] + ["p/t"] * (nt > 0) + ["p//n"] * (nn > 0) + ["p/t/n"] * (nt > 0 and nn > 0)

    def ref(count):  # 1-based from the start, or negative from the end (faces come last)
        i = draw(st.integers(1, count))
        return str(i if draw(st.booleans()) else i - count - 1)

    for _ in range(draw(st.integers(1, 6))):
        form = draw(st.sampled_from(forms))
        corners = []
        for _ in range(draw(st.integers(3, 6))):
            p, t, n = ref(nv), ref(nt) if "t" in form else "", ref(nn) if "n" in form else ""
            corners.append(form.replace("p", p).replace("t", t).replace("n", n))
        lines.append("f " + " ".join(corners))
    others = st.sampled_from(["o part", "g a b", "s 1", "s off", "usemtl red", "mtllib x.mtl",
                              "l 1 2", "vp 0.5", "# comment", "", "  \t "])
    for _ in range(draw(st.integers(0, 4))):
        lines.insert(draw(st.integers(0, len(lines))), draw(others))
    numbers = number_tokens(max_magnitude)
    malformed = st.one_of(
        st.lists(numbers, max_size=8).map(lambda n: "v " + " ".join(n)),
        st.lists(numbers, max_size=4).map(lambda n: "vt " + " ".join(n)),
        st.lists(numbers, max_size=4).map(lambda n: "vn " + " ".join(n)),
        st.lists(index_tokens(nv, max_index), max_size=7).map(lambda i: "f " + " ".join(i)),
        st.sampled_from(["f", "v", "vt", "vn", "f 1 2", "f 1/1/1/1 2 3"]),
        st.text(max_size=20),
    )
    for _ in range(draw(st.integers(0, 3))):
        lines[draw(st.integers(0, len(lines) - 1))] = draw(malformed)
    comment = st.one_of(st.just(""), st.text(max_size=8).map(lambda t: " #" + t))
    end = draw(st.sampled_from(["\n", "\r\n"]))
    return "".join(line + draw(comment) + end for line in lines)


def encode(text: str) -> bytes:
    return text.encode("utf-8", errors="surrogatepass")


@st.composite
def garbled(draw, texts) -> bytes:
    """A file from `texts`, then truncated, cut, spliced with random bytes, lines repeated or
    swapped."""
    data = bytearray(encode(draw(texts)))
    for _ in range(draw(st.integers(0, 4))):
        kind = draw(st.sampled_from(["truncate", "delete", "insert", "replace", "repeat", "swap"]))
        at = draw(st.integers(0, len(data)))
        if kind == "truncate":
            del data[at:]
        elif kind == "delete":
            del data[at:at + draw(st.integers(1, 16))]
        elif kind == "insert":
            data[at:at] = draw(st.binary(min_size=1, max_size=8))
        elif kind == "replace" and at < len(data):
            data[at] = draw(st.integers(0, 255))
        elif kind in ("repeat", "swap"):
            lines = bytes(data).split(b"\n")
            i, j = draw(st.integers(0, len(lines) - 1)), draw(st.integers(0, len(lines) - 1))
            if kind == "repeat":
                lines.insert(i, lines[j])
            else:
                lines[i], lines[j] = lines[j], lines[i]
            data = bytearray(b"\n".join(lines))
    return bytes(data)


def check_mesh(mesh: Mesh) -> None:
    """What the renderer relies on in a mesh read without error."""
    n = mesh.vertex_count
    assert n >= 1 and mesh.triangle_count >= 1
    for array, dtype, width in ((mesh.positions, np.float32, 3), (mesh.uvs, np.float32, 2),
                                (mesh.normals, np.float32, 3), (mesh.triangles, np.int32, 3)):
        assert array.dtype == dtype and array.shape == (len(array), width)
        assert array.flags.c_contiguous
    assert len(mesh.uvs) == len(mesh.normals) == n
    assert np.isfinite(mesh.positions).all() and np.isfinite(mesh.uvs).all()
    assert np.isfinite(mesh.normals).all()
    assert mesh.triangles.min() >= 0 and mesh.triangles.max() < n
    tangents, handedness = compute_tangents(mesh)
    assert np.isfinite(tangents).all() and np.isin(handedness, (-1.0, 1.0)).all()
    np.testing.assert_allclose(np.linalg.norm(tangents, axis=1), 1.0, atol=1e-5)


def read_or_mesh_error(data: bytes) -> Mesh | MeshError:
    """read_obj on the data: the mesh (checked), or the MeshError (checked); anything else
    propagates and fails the test."""
    path = new_file(data, ".obj")
    with no_hang():
        try:
            mesh = read_obj(path)
        except MeshError as error:
            message = str(error)
            if error.line is None:
                assert message.startswith(f"{path}: ")
            else:
                assert message.startswith(f"{path}:{error.line}: ")
                # A line of the file as read_obj splits it (the editor-line test is stricter).
                assert 1 <= error.line <= max(1, len(data.decode("latin-1").splitlines()))
                assert len(message) > len(f"{path}:{error.line}: ") + 5
            return error
    check_mesh(mesh)
    return mesh


@fuzz(600)
@given(obj_texts())
def test_obj_statements_read_or_raise_mesh_error(text):
    read_or_mesh_error(encode(text))


@fuzz(500)
@given(garbled(obj_texts()))
def test_garbled_and_truncated_obj_files_read_or_raise_mesh_error(data):
    read_or_mesh_error(data)


@fuzz(300)
@given(st.binary(max_size=600))
def test_random_bytes_read_or_raise_mesh_error(data):
    read_or_mesh_error(data)


def _bad_statement_line(text: str) -> int:
    return text.split("\n").index("f 1 2 x") + 1


EXOTIC_WHITESPACE = ["\x0b", "\x0c", "\x1c", "\x1d", "\x1e", "\x1f", "\x85", "\xa0", "\t"]


@fuzz(200)
@given(st.lists(st.tuples(st.sampled_from(["v 0 0 0", "vt 0 1", "# note", "g part", ""]),
                          st.sampled_from([""] + EXOTIC_WHITESPACE)).map("".join), max_size=6))
@example(["v 0 0 0\x0c"])
def test_an_error_names_the_line_an_editor_shows(lines):
    # Each line may end in a character that is whitespace to split() but no line break to an
    # editor; the one bad statement is on the last line.
    text = "\n".join(["v 0 0 0", "v 1 0 0", "v 0 1 0"] + lines + ["f 1 2 x"]) + "\n"
    error = read_or_mesh_error(text.encode("latin-1"))
    assert isinstance(error, MeshError) and error.line == _bad_statement_line(text)


@fuzz(100)
@given(obj_texts(max_index=10**30))
@example("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9223372036854775808\n")
def test_face_indices_beyond_int64_raise_mesh_error(text):
    read_or_mesh_error(encode(text))


@pytest.mark.filterwarnings("ignore:overflow encountered in cast")
@fuzz(100)
@given(obj_texts(max_magnitude=1.7e308))
@example("v 1e39 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
def test_numbers_beyond_float32_raise_mesh_error(text):
    read_or_mesh_error(encode(text))


# --- Scenes -----------------------------------------------------------------------------------

TABLES = {"render": RenderSettings, "camera": Camera, "vehicle": Vehicle, "light": Light,
          "shading": Shading}
TEXTURE_KEYS = [f.name for f in dataclasses.fields(Textures)]
CHOICES = [c for name in ("MODES", "CULL_MODES", "SAMPLE_GRIDS", "TEXTURE_FILTERS")
           for c in getattr(scene_module, name, ())]

path_strings = st.text(st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"),
                       min_size=0, max_size=30)
toml_scalars = st.one_of(
    st.integers(-2**63, 2**63 - 1), st.integers(-5, 20000), st.floats(), st.floats(-1e3, 1e3),
    st.booleans(), path_strings, st.sampled_from(CHOICES),
    st.datetimes(timezones=st.just(timezone.utc)),
)
toml_values = st.recursive(
    toml_scalars,
    lambda inner: st.one_of(st.lists(inner, max_size=4),
                            st.dictionaries(st.sampled_from(["a", "x", "diffuse"]), inner,
                                            max_size=2)),
    max_leaves=6,
)
components = st.one_of(st.floats(0.0, 1.0), st.floats(-1e3, 1e3), st.integers(-3, 3),
                       st.floats())


def plausible(field: dataclasses.Field):
    """Values of the field's own type, valid or near it, and now and then anything at all."""
    default = field.default
    if field.name in ("position", "target", "direction", "background", "ambient"):
        own = st.lists(components, min_size=3, max_size=3) | st.lists(components, max_size=4)
    elif isinstance(default, bool):
        own = st.booleans()
    elif isinstance(default, int):
        own = st.integers(1, 64) | st.integers(-3, 20000) | st.sampled_from([16384, 16385, 2**40])
    elif isinstance(default, float):
        own = st.floats(0.001, 200) | st.floats(-1e3, 1e3) | st.floats()
    elif isinstance(default, str):
        own = st.sampled_from(CHOICES) | path_strings
    else:  # paths
        own = path_strings
    return st.one_of(own, own, own, toml_values)


def table_of(cls: type):
    fields = {f.name: f for f in dataclasses.fields(cls) if f.name != "textures"}
    known = st.sampled_from(sorted(fields)).flatmap(
        lambda key: st.tuples(st.just(key), plausible(fields[key])))
    unknown = st.tuples(st.text(min_size=1, max_size=8), toml_values)
    return st.lists(st.one_of(known, known, known, known, known, unknown), max_size=6).map(dict)


@st.composite
def scene_documents(draw) -> dict:
    """Scene documents that mostly get deep into validation: known tables and keys with values
    of about the right type, and now and then a wrong version, table, key or type."""
    doc = {}
    # (hypothesis favours the small end of a range, so that is where the valid choices are)
    version = draw(st.integers(0, 9))
    if version == 9:
        doc["version"] = draw(toml_scalars)
    elif version > 5:
        doc["version"] = 1
    for name in draw(st.lists(st.sampled_from(list(TABLES)), unique=True, max_size=5)):
        table = draw(table_of(TABLES[name]))
        if name == "vehicle" and draw(st.booleans()):
            table["textures"] = draw(st.dictionaries(
                st.one_of(st.sampled_from(TEXTURE_KEYS), st.text(max_size=6)),
                st.one_of(path_strings, path_strings, toml_values), max_size=4))
        doc[name] = table
    odd = draw(st.integers(0, 19))
    if odd == 19:
        doc[draw(st.sampled_from(["render", "camera"]))] = draw(toml_scalars)
    elif odd == 18:
        doc[draw(st.sampled_from(["lights", "Camera", "shade"]))] = {"x": 1}
    return doc


def toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value) if isinstance(value, int) or math.isfinite(value) else \
            ("nan" if math.isnan(value) else ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, datetime):
        return value.isoformat()
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    return "{" + ", ".join(f"{toml_key(k)} = {toml_value(v)}" for k, v in value.items()) + "}"


def to_toml(doc: dict) -> str:
    lines = [f"{toml_key(k)} = {toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for name, table in doc.items():
        if isinstance(table, dict):
            lines.append(f"[{toml_key(name)}]")
            lines += [f"{toml_key(k)} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def check_scene_error(error: SceneError, document: dict | None, shown) -> None:
    """A scene error names the file (when there is one) and the key, then says what is wrong."""
    assert error.message and len(error.message) > 5
    if shown is not None:
        assert error.file == shown and str(error).startswith(f"{shown}: ")
    if document is None:  # the text is not TOML, or not readable: no key to name
        assert error.key is None
        return
    assert error.key is not None, str(error)
    # The key is the document's: every default is valid, so the fault is in what it says.
    assert any(error.key == k or error.key.startswith((f"{k}.", f"{k}[")) for k in document), \
        (error.key, list(document))
    assert str(error).endswith(f"{error.key}: {error.message}")


def load_or_scene_error(data: bytes) -> Scene | SceneError:
    path = new_file(data, ".toml")
    try:
        # load_scene reads the text with universal newlines, as Path.read_text does.
        text = data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
        document = tomllib.loads(text)
    except (UnicodeDecodeError, tomllib.TOMLDecodeError):
        document = None
    with no_hang():
        try:
            scene = load_scene(path)
        except SceneError as error:
            check_scene_error(error, document, str(path))
            return error
    assert document is not None and isinstance(scene, Scene) and scene.source == path
    return scene


@fuzz(500)
@given(scene_documents())
def test_scene_documents_load_or_raise_scene_error(doc):
    load_or_scene_error(to_toml(doc).encode("utf-8"))


@fuzz(300)
@given(garbled(scene_documents().map(to_toml)))
def test_garbled_and_truncated_scene_files_load_or_raise_scene_error(data):
    load_or_scene_error(data)


@fuzz(400)
@given(scene_documents())
def test_parse_scene_builds_a_scene_or_raises_scene_error(doc):
    with no_hang():
        try:
            scene = parse_scene(doc, _FOLDER, "fuzz")
        except SceneError as error:
            check_scene_error(error, doc, None)
            return
    assert isinstance(scene, Scene)


@fuzz(50)
@given(st.text(min_size=1, max_size=5).map(lambda s: s + "\x00"))
@example("a\x00b")
def test_a_nul_in_a_mesh_path_is_a_scene_error(name):
    load_or_scene_error(to_toml({"vehicle": {"mesh": name}}).encode("utf-8"))


@fuzz(300)
@given(st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=3, max_size=3),
       st.floats(0.0, 180.0, exclude_min=True, exclude_max=True),
       st.floats(min_value=5e-324, allow_infinity=False), st.floats(1.0, 1e10))
@example(direction=[1e-320, 0.0, 0.0], fov=45.0, near=0.1, ratio=1000.0)
@example(direction=[0.0, 0.0, 1.0], fov=1.1125369292536007e-308, near=1.0, ratio=2.0)
def test_a_scene_that_loads_has_a_unit_light_and_finite_matrices(direction, fov, near, ratio):
    try:
        light = Light(direction=tuple(direction))
        camera = Camera(fov=fov, near=near, far=near * ratio)
    except SceneError:
        reject()  # the property is of scenes that load
    unit = np.asarray(light.unit_direction)
    assert np.isfinite(unit).all() and abs(np.linalg.norm(unit) - 1.0) < 1e-9
    assert np.isfinite(view_from_world(camera)).all()
    assert np.isfinite(clip_from_view(camera, 4 / 3)).all()


@fuzz(100)
@given(st.binary(max_size=300))
def test_random_bytes_as_a_scene_raise_scene_error_or_load(data):
    load_or_scene_error(data)


# --- The renderer on random meshes ------------------------------------------------------------

_MAPS = {}


def maps() -> Textures:
    if not _MAPS:
        rng = np.random.default_rng(3)
        for kind in ("diffuse", "normal", "specular", "gloss"):
            _MAPS[kind] = write_png(_FOLDER / f"{kind}.png",
                                    rng.integers(0, 256, (5, 3, 3), dtype=np.uint8))
    return Textures(**_MAPS)


coordinates = st.one_of(st.floats(-3, 3), st.sampled_from([0.0, 0.1, -0.1, 1e-30, 1e6, -1e6,
                                                            1e30, -1e30, 2.5, -2.5]))
# Depths stay below 1e15: beyond, see test_a_ground_triangle_to_the_horizon_is_cut_where_the_...
depths = st.one_of(st.floats(-2, 8), st.sampled_from([0.0, 0.1, 0.1000001, 99.9, 100.0, 150.0,
                                                      1e-30, 1e12, -1e12]))


@st.composite
def random_meshes(draw):
    """Up to 10 random triangles over up to 12 vertices: repeated corners, collinear ones,
    vertices behind the camera, on the near plane, past far, far outside the screen."""
    count = draw(st.integers(3, 12))
    positions = np.array([[draw(coordinates), draw(coordinates), draw(depths)]
                          for _ in range(count)])
    for i in range(count):  # some exactly collinear with, or equal to, earlier vertices
        if i >= 2 and draw(st.integers(0, 5)) == 0:
            t = draw(st.sampled_from([0.0, 0.5, 1.0, 2.0]))
            positions[i] = positions[i - 2] + t * (positions[i - 1] - positions[i - 2])
    index = st.integers(0, count - 1)
    triangles = draw(st.lists(st.tuples(index, index, index), min_size=1, max_size=10))
    uvs = np.array(draw(st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
                                 min_size=count, max_size=count)))
    unit_or_zero = st.one_of(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
                             st.just((0.0, 0.0, 0.0)))
    normals = np.array(draw(st.lists(unit_or_zero, min_size=count, max_size=count)))
    return positions, np.array(triangles), uvs, normals


@pytest.fixture(scope="module")
def warm_kernels():
    """Compile (or load from numba's cache) every kernel variant these tests use before
    hypothesis times anything: after a kernel changes, that takes seconds."""
    path = write_obj(new_file(b"", ".obj"), screen_to_view([(0, 0), (4, 0), (0, 4)], 4, 2.0),
                     [[0, 1, 2]], uvs=[[0, 0]] * 3, normals=[[0, 0, -1]] * 3)
    for mode in ("observed-area", "diffuse", "combined", "depth"):
        for bilinear in (False, True):
            scene = tiny_scene(path, size=4, mode=mode, textures=maps(),
                               normal_map=mode == "combined")
            scene = dataclasses.replace(scene, render=dataclasses.replace(
                scene.render, filter="bilinear" if bilinear else "nearest"))
            Renderer(scene).render_frame(count_coverage=True)


def check_frame(scene, result, positions, triangles) -> None:
    ids, depth = result.triangle_ids, result.depth
    covered = ids >= 0
    assert ids.min() >= -1 and ids.max() < len(triangles)
    assert np.isfinite(depth[covered]).all(), "NaN or inf depth where covered"
    assert (depth[covered] >= 0.0).all() and (depth[covered] <= 1.0).all()
    assert (depth[~covered] == np.inf).all()
    assert (result.coverage[covered] >= 1).all()
    # A triangle with two equal corners, or wholly behind the near plane, never shows.
    p = positions[triangles]
    flat = ((p[:, 0] == p[:, 1]).all(axis=1) | (p[:, 1] == p[:, 2]).all(axis=1)
            | (p[:, 2] == p[:, 0]).all(axis=1))
    behind = (p[:, :, 2] < scene.camera.near).all(axis=1)
    assert not np.isin(ids, np.flatnonzero(flat | behind)).any()
    background = np.rint(np.asarray(scene.render.background) * 255)
    assert (result.image[~covered] == background).all()
    if scene.shading.mode == "observed-area":
        assert (result.image[..., 0] == result.image[..., 1]).all()


@fuzz(150)
@given(random_meshes(), st.sampled_from(["observed-area", "combined", "depth"]),
       st.sampled_from(["none", "back"]), st.booleans(), st.integers(4, 12))
def test_random_meshes_render_with_finite_consistent_buffers(warm_kernels, mesh, mode, cull,
                                                             bilinear, size):
    positions, triangles, uvs, normals = mesh
    path = write_obj(new_file(b"", ".obj"), positions, triangles, uvs=uvs, normals=normals)
    scene = tiny_scene(path, size=size, mode=mode, cull=cull, textures=maps(),
                       normal_map=mode == "combined", light=(0.3, -0.5, 0.8))
    if bilinear:
        scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render,
                                                                      filter="bilinear"))
    # The mesh as the renderer sees it: float32, vertices renumbered by the reader.
    read_back = read_obj(path)
    positions, triangles = read_back.positions.astype(np.float64), read_back.triangles
    renderer = Renderer(scene)
    with no_hang():
        result = renderer.render_frame(count_coverage=True)
    check_frame(scene, result, positions, triangles)
    again = renderer.render_frame(count_coverage=True)
    assert result.image.tobytes() == again.image.tobytes()


@fuzz(50)
@given(st.floats(1e6, 1e38), st.floats(-10.0, 0.0))  # within float32: see the float32 test
@example(distance=1e17, behind=0.0)
@example(distance=1e15, behind=-1.0)
def test_a_ground_triangle_to_the_horizon_is_cut_where_the_near_plane_is(warm_kernels, distance,
                                                                        behind):
    # The ground y = -h from behind the camera to `distance` ahead, 90° camera, near 0.1: it
    # covers exactly the rows between the horizon (row N/2) and the near cut (row
    # (1 + h/near)/2·N, here 35.84), across the whole width.
    size, height = 64, 0.012
    positions = [[-1.0, -height, behind], [1.0, -height, behind], [0.0, -height, distance]]
    path = write_obj(new_file(b"", ".obj"), positions, [[0, 1, 2]])
    scene = tiny_scene(path, size=size, far=1e300)
    with no_hang():
        result = Renderer(scene).render_frame(count_coverage=True)
    read_back = read_obj(path)
    check_frame(scene, result, read_back.positions.astype(np.float64), read_back.triangles)
    near_cut = (1 + height / scene.camera.near) / 2 * size
    horizon = (1 + height / distance) / 2 * size
    centres = np.arange(size) + 0.5
    rows = (centres > horizon) & (centres < near_cut)
    assert rows.sum() == 4
    np.testing.assert_array_equal(result.coverage, np.repeat(rows[:, None], size, axis=1))


@fuzz(30)
@given(st.floats(1e19, 3e38), st.booleans())
@example(magnitude=1e19, bilinear=True)
def test_huge_uvs_sample_texels_of_the_map(warm_kernels, magnitude, bilinear):
    positions = screen_to_view([(0, 0), (16, 0), (0, 16)], 8, 2.0)
    uvs = [[magnitude, -magnitude], [magnitude, magnitude], [-magnitude, magnitude]]
    path = write_obj(new_file(b"", ".obj"), positions, [[0, 1, 2]], uvs=uvs,
                     normals=[[0, 0, -1]] * 3)
    texels = GEN.texel_truth()
    texture = write_png(new_file(b"", ".png"), texels)
    scene = tiny_scene(path, size=8, mode="diffuse", textures=Textures(diffuse=texture))
    scene = dataclasses.replace(
        scene, light=Light(direction=(0, 0, 1), intensity=math.pi),
        render=dataclasses.replace(scene.render, filter="bilinear" if bilinear else "nearest"))
    result = Renderer(scene).render_frame()
    covered = result.triangle_ids >= 0
    assert covered.sum() > 10
    # u·W has no fraction at such magnitudes: each pixel is one texel of the map.
    known = {tuple(t) for t in texels.reshape(-1, 3).tolist()}
    assert {tuple(p) for p in result.image[covered].tolist()} <= known


@st.composite
def screen_partitions(draw):
    """A Delaunay triangulation of random points on the 1/256-pixel grid of a size² screen
    (some on pixel centres and corners), at dyadic depths."""
    from scipy.spatial import Delaunay, QhullError

    size = draw(st.integers(4, 24))
    limit = size * GEN.SUBPIXEL
    grid_point = st.tuples(st.integers(-limit // 4, limit + limit // 4),
                           st.integers(-limit // 4, limit + limit // 4))
    centre = st.tuples(st.integers(0, size - 1), st.integers(0, size - 1)).map(
        lambda p: (p[0] * GEN.SUBPIXEL + GEN.SUBPIXEL // 2, p[1] * GEN.SUBPIXEL + GEN.SUBPIXEL // 2))
    corner = st.tuples(st.integers(0, size), st.integers(0, size)).map(
        lambda p: (p[0] * GEN.SUBPIXEL, p[1] * GEN.SUBPIXEL))
    points = draw(st.lists(st.one_of(grid_point, centre, corner), min_size=4, max_size=40,
                           unique=True))
    points = np.array(points, dtype=np.int64)
    if np.linalg.matrix_rank(points[1:] - points[0]) < 2:
        return size, points, np.zeros((0, 3), np.int64)
    try:
        triangles = Delaunay(points.astype(np.float64)).simplices.astype(np.int64)
    except QhullError:  # qhull refuses some degenerate inputs: not the renderer's concern
        return size, points, np.zeros((0, 3), np.int64)
    flips = draw(st.lists(st.booleans(), min_size=len(triangles), max_size=len(triangles)))
    triangles[flips] = triangles[flips][:, [0, 2, 1]]
    return size, points, triangles


@fuzz(120)
@given(screen_partitions(), st.integers(0, 2**32 - 1))
def test_a_random_triangulation_covers_its_hull_exactly_once(warm_kernels, partition, seed):
    size, points, triangles = partition
    assume(len(triangles) > 0)
    depths = np.random.default_rng(seed).integers(4, 17, len(points)) / 4.0
    path = write_obj(new_file(b"", ".obj"), screen_to_view(points / GEN.SUBPIXEL, size, depths),
                     triangles)
    # The mesh as read (vertices renumbered), where its vertices snap: as placed, but for a
    # rare one-unit float32 rounding.
    snapped = snapped_screen(path, size)
    clockwise = read_obj(path).triangles.astype(np.int64)
    p = snapped[clockwise]
    area = ((p[:, 1, 0] - p[:, 0, 0]) * (p[:, 2, 1] - p[:, 0, 1])
            - (p[:, 1, 1] - p[:, 0, 1]) * (p[:, 2, 0] - p[:, 0, 0]))
    clockwise[area < 0] = clockwise[area < 0][:, [0, 2, 1]]
    try:
        GEN.check_partition(snapped, clockwise)
    except ValueError:
        reject()  # qhull left a degenerate triangulation, or a snap folded a sliver: no partition
    result = Renderer(tiny_scene(path, size=size, cull="none")).render_frame(count_coverage=True)
    expected = convex_coverage(GEN.convex_hull(snapped), size)
    np.testing.assert_array_equal(result.coverage, expected)
