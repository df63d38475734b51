"""The OBJ reader's fast pass (rastercli.obj_scan) reads exactly what the careful pass reads.

Every mesh read by parse_obj is compared, array by array and bit by bit, with the careful pass's
reading of the same bytes; every error is the careful pass's error. The fast pass must also take
the files exporters write, or it would be no faster.
"""

from __future__ import annotations

import struct

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from rastercli.errors import MeshError
from rastercli.kernels import obj
from rastercli.mesh import _build_mesh, _scan_careful, parse_obj
from rastercli.obj_scan import scan_obj
from rastercli.scene import EMBEDDED_MESH
from tests.test_fuzz import encode, garbled, obj_texts

SAME_AS_CAREFUL = settings(max_examples=400, derandomize=True, deadline=None,
                           suppress_health_check=[HealthCheck.too_slow,
                                                  HealthCheck.data_too_large])
FLOAT32_MAX = float(np.finfo(np.float32).max)
FIELDS = ("positions", "uvs", "normals", "triangles", "triangle_materials")


@pytest.fixture(autouse=True)
def compiled_passes(monkeypatch):
    """Every file through the compiled scan and the compiled deduplication, whatever its size:
    parse_obj keeps them for large files, and these small ones would all take the careful pass
    and be compared with themselves."""
    monkeypatch.setattr("rastercli.mesh.COMPILED_SCAN_BYTES", 0)
    monkeypatch.setattr("rastercli.mesh.COMPILED_DEDUP_CORNERS", 0)


def careful(data: bytes):
    """The careful pass alone: its Mesh or its MeshError."""
    data = data.replace(b"\r\n", b"\n").replace(b"\r", b"\n")
    try:
        return _build_mesh("m.obj", _scan_careful("m.obj", data))
    except MeshError as error:
        return error


def assert_same_as_careful(data: bytes) -> None:
    expected = careful(data)
    try:
        mesh = parse_obj(data, "m.obj")
    except MeshError as error:
        assert isinstance(expected, MeshError), f"fast pass raised {error}"
        assert str(error) == str(expected)
        return
    assert not isinstance(expected, MeshError), f"careful pass raised {expected}"
    for name in FIELDS:
        a, b = getattr(mesh, name), getattr(expected, name)
        assert (a is None) == (b is None), name
        if a is not None:
            # Bit for bit: -0.0 and 0.0 differ here.
            assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), name
    for name in ("material_names", "material_lines", "material_libraries"):
        assert getattr(mesh, name) == getattr(expected, name), name


@SAME_AS_CAREFUL
@given(obj_texts())
def test_generated_files_read_as_the_careful_pass_reads_them(text):
    assert_same_as_careful(encode(text))


@SAME_AS_CAREFUL
@given(garbled(obj_texts()))
def test_garbled_files_read_or_fail_as_the_careful_pass_does(data):
    assert_same_as_careful(data)


def _number_texts():
    doubles = st.floats(allow_nan=False, allow_infinity=False, width=64)
    return st.one_of(
        doubles.map(repr),  # up to 17 significant digits, exponents to ±308
        st.floats(-1e6, 1e6).map(lambda x: f"{x:.6f}"),
        st.floats(-1e3, 1e3).map(lambda x: f"{x:.9g}"),
        st.floats(-1e3, 1e3).map(lambda x: f"{x:.17e}".replace("e", "E")),
        st.integers(-10**20, 10**20).map(str),
        st.builds(lambda d, e: f"{d}e{e}", st.integers(0, 2**60), st.integers(-40, 40)),
        st.builds(lambda a, b: f"{a}.{b}", st.integers(-999, 999),
                  st.text("0123456789", min_size=0, max_size=25)),
    )


@settings(max_examples=600, derandomize=True, deadline=None)
@given(st.lists(_number_texts(), min_size=3, max_size=3))
@example(["-0", "-0.000", "+0.5"])
@example(["0.1", "9007199254740993", "1e22"])  # 2^53 + 1 and the largest exact power
@example(["123456789012345678", "1e-22", "4.9406564584124654e-324"])
def test_numbers_are_float_of_their_text(texts):
    data = f"v {' '.join(texts)}\nf 1 1 1\n".encode()
    scanned = scan_obj(data)
    values = [float(t) for t in texts]
    if any(abs(v) > FLOAT32_MAX for v in values):
        assert scanned is None  # the careful pass names the number beyond float32
        return
    assert scanned is not None
    assert [struct.pack("<d", v) for v in scanned.positions[0]] == \
        [struct.pack("<d", v) for v in values]


@pytest.mark.parametrize("text", [
    "# an exporter's header\nmtllib car.mtl\no body\nv 1.000000 -2.500000 0.125000\n"
    "v 0 1 0\nv 1 1 0 1.0\nvt 0.5 0.5\nvt 0.25\nvn 0 0 1\ng body\nusemtl paint\ns 1\n"
    "f 1/1/1 2/2/1 3/1/1\nusemtl glass # tinted\nf 1//1 2//1 3//1 1//1\nf -3/-2 -2/-1 -1/-1\n",
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3",  # no final line break
    "v\t0 0 0\nv 1\t0 0\nv 0 1 0\nf\t1 2\t3 \n",
])
def test_the_fast_pass_takes_what_exporters_write(text):
    data = text.encode()
    assert scan_obj(data) is not None
    assert_same_as_careful(data)


def test_the_embedded_vehicle_takes_the_fast_pass():
    data = EMBEDDED_MESH.read_bytes()
    assert scan_obj(data) is not None
    assert_same_as_careful(data)


@pytest.mark.parametrize("text", [
    " v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # a statement led by a blank
    "v 0 0 0\x0c\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # whitespace to split() only
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",  # out of range
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/0 2 3\n",  # a written 0
    "v 0 0 0\nv 1 0 0\nv 0 1 0\nv#\nf 1 2 3\n",
])
def test_the_fast_pass_leaves_the_rest_to_the_careful_pass(text):
    data = text.encode()
    assert scan_obj(data) is None
    assert_same_as_careful(data)


def test_corners_are_numbered_in_order_of_first_appearance():
    corners = np.array([[2, -1, 0], [0, 0, 0], [2, -1, 0], [0, 0, 1], [0, 0, 0], [5, 5, 5]],
                       dtype=np.int64)
    number = np.empty(len(corners), np.int64)
    first = np.empty(len(corners), np.int64)
    assert obj.unique_corners(corners, number, first) == 4
    np.testing.assert_array_equal(number, [0, 1, 0, 2, 1, 3])
    np.testing.assert_array_equal(first[:4], [0, 1, 3, 5])
