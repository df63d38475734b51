"""The OBJ reader and tangents (render spec, "OBJ, as read")."""

import numpy as np
import pytest

from rastercli import MeshError
from rastercli.mesh import compute_tangents, read_obj
from tests.helpers import write_obj

SQUARE = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
UVN = SQUARE + "vt 0 0\nvn 0 0 1\n"


def obj(tmp_path, text, name="m.obj"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_conversion_to_left_handed(tmp_path):
    mesh = read_obj(obj(tmp_path, "v 1 2 3\nv 4 5 6\nv 7 8 9\nvt 0.25 0.125\nvn 0 0 1\n"
                                  "f 1/1/1 2/1/1 3/1/1\n"))
    np.testing.assert_array_equal(mesh.positions, [[1, 2, -3], [4, 5, -6], [7, 8, -9]])
    np.testing.assert_array_equal(mesh.uvs[0], [0.25, 0.875])  # v replaced by 1 - v
    np.testing.assert_array_equal(mesh.normals[0], [0, 0, -1])
    np.testing.assert_array_equal(mesh.triangles, [[0, 2, 1]])  # winding swapped (0, 2, 1)


@pytest.mark.parametrize("face", ["f 1 2 3", "f 1/1 2/2 3/3", "f 1//1 2//1 3//1",
                                  "f 1/1/1 2/2/1 3/3/1", "f -4 -3 -2", "f -4/-3 -3/-2 -2/-1"])
def test_every_face_form_and_negative_indices(tmp_path, face):
    text = SQUARE + "vt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n" + face + "\n"
    mesh = read_obj(obj(tmp_path, text))
    np.testing.assert_array_equal(mesh.positions, [[0, 0, 0], [1, 0, 0], [1, 1, 0]])
    np.testing.assert_array_equal(mesh.triangles, [[0, 2, 1]])
    np.testing.assert_array_equal(mesh.normals, np.tile([0, 0, -1], (3, 1)))
    if "/" in face and "//" not in face:
        np.testing.assert_array_equal(mesh.uvs, [[0, 1], [1, 1], [1, 0]])


def test_negative_indices_count_back_from_the_face(tmp_path):
    text = SQUARE + "f -4 -3 -2\nv 0 0 5\nv 1 0 5\nv 1 1 5\nf -3 -2 -1\n"
    mesh = read_obj(obj(tmp_path, text))
    assert mesh.triangle_count == 2
    np.testing.assert_array_equal(mesh.positions[mesh.triangles[1]][:, 2], [-5, -5, -5])


def test_polygons_are_fanned(tmp_path):
    mesh = read_obj(obj(tmp_path, SQUARE + "v 0.5 1.5 0\nf 1 2 3 5 4\n"))
    # Fan (0,1,2) (0,2,3) (0,3,4), each with its winding swapped.
    np.testing.assert_array_equal(mesh.triangles, [[0, 2, 1], [0, 3, 2], [0, 4, 3]])


def test_vertices_are_deduplicated_by_triple(tmp_path):
    text = SQUARE + "vt 0 0\nvt 1 1\nvn 0 0 1\n" \
        "f 1/1/1 2/1/1 3/1/1\nf 1/1/1 3/1/1 4/1/1\nf 1/2/1 2/1/1 4/1/1\n"
    mesh = read_obj(obj(tmp_path, text))
    # Corners 1/1/1, 2/1/1, 3/1/1, 4/1/1 and 1/2/1: five distinct triples.
    assert mesh.vertex_count == 5
    np.testing.assert_array_equal(mesh.triangles, [[0, 2, 1], [0, 3, 2], [4, 3, 1]])


def test_missing_normals_are_area_weighted_per_position(tmp_path):
    # A tent: a large face in the y = 0 plane and a small one in the x = 0 plane share an edge.
    text = "v 0 0 0\nv 0 0 1\nv 4 0 0\nv 0 1 0\nf 1 2 3\nf 1 4 2\n"
    mesh = read_obj(obj(tmp_path, text))
    # In OBJ space the faces' normals are +y·(area 2) and +x·(area 0.5); z flips to left-handed.
    shared = mesh.normals[0]
    expected = np.array([0.5, 2.0, 0.0]) / np.hypot(0.5, 2.0)
    np.testing.assert_allclose(shared, expected, rtol=1e-6)
    np.testing.assert_allclose(mesh.normals[2], [0, 1, 0], atol=1e-7)
    np.testing.assert_allclose(mesh.normals[3], [1, 0, 0], atol=1e-7)


def test_tangents_and_handedness_on_a_mirrored_quad(tmp_path):
    # Two quads facing the camera (normal -z); u runs +x on the left one and -x on the
    # mirrored right one; v' (image rows) runs -y on both.
    positions = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                 [2, 0, 0], [3, 0, 0], [3, 1, 0], [2, 1, 0]]
    uvs = [[0, 1], [1, 1], [1, 0], [0, 0], [1, 1], [0, 1], [0, 0], [1, 0]]
    normals = [[0, 0, -1]] * 8
    triangles = [[0, 3, 2], [0, 2, 1], [4, 7, 6], [4, 6, 5]]
    mesh = read_obj(write_obj(tmp_path / "q.obj", positions, triangles, uvs, normals))
    tangents, handedness = compute_tangents(mesh)
    order = np.argsort(mesh.positions[:, 0] * 10 + mesh.positions[:, 1])
    np.testing.assert_allclose(tangents[order[:4]], np.tile([1, 0, 0], (4, 1)), atol=1e-6)
    np.testing.assert_allclose(tangents[order[4:]], np.tile([-1, 0, 0], (4, 1)), atol=1e-6)
    np.testing.assert_array_equal(handedness[order], [1, 1, 1, 1, -1, -1, -1, -1])
    # binormal = h·cross(n, tangent) runs along +v' (-y) on both quads.
    binormals = handedness[:, None] * np.cross(mesh.normals, tangents)
    np.testing.assert_allclose(binormals, np.tile([0, -1, 0], (8, 1)), atol=1e-6)


def test_tangents_are_made_perpendicular_to_the_normal(tmp_path):
    positions = [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    uvs = [[0, 1], [1, 1], [0, 0]]
    tilted = np.array([0.6, 0.0, -0.8])
    mesh = read_obj(write_obj(tmp_path / "t.obj", positions, [[0, 2, 1]], uvs, [tilted] * 3))
    tangents, _ = compute_tangents(mesh)
    # Reject(T = +x, n) = x - n(n·x), normalized.
    expected = np.array([1, 0, 0]) - tilted * 0.6
    np.testing.assert_allclose(tangents[0], expected / np.linalg.norm(expected), atol=1e-6)


def test_degenerate_uvs_and_zero_normals_give_no_nan(tmp_path):
    text = SQUARE + "vt 0.5 0.5\nvn 0 0 0\nf 1/1/1 2/1/1 3/1/1\nf 1/1/1 3/1/1 4/1/1\n" \
        "v 2 0 0\nv 3 0 0\nv 4 0 0\nvt 0 0\nvt 1 0\nvt 2 0\nvn 0 1 0\nf 5/2/2 6/3/2 7/4/2\n"
    mesh = read_obj(obj(tmp_path, text))
    tangents, handedness = compute_tangents(mesh)
    assert np.isfinite(tangents).all() and np.isfinite(handedness).all()
    lengths = np.linalg.norm(tangents, axis=1)
    np.testing.assert_allclose(lengths, 1.0, rtol=1e-6)
    # Where there is a normal, the fallback tangent is perpendicular to it.
    with_normal = np.linalg.norm(mesh.normals, axis=1) > 0
    assert with_normal.any()
    np.testing.assert_allclose(np.sum(tangents[with_normal] * mesh.normals[with_normal], axis=1),
                               0.0, atol=1e-6)
    np.testing.assert_array_equal(handedness, 1.0)


def test_other_statements_and_comments_are_skipped(tmp_path):
    text = ("# a comment\nmtllib m.mtl\no thing\ng group\ns 1\nusemtl red\n" + SQUARE
            + "l 1 2\nf 1 2 3 # trailing comment\n")
    mesh = read_obj(obj(tmp_path, text))
    assert mesh.triangle_count == 1


@pytest.mark.parametrize("text, line, message", [
    ("v 1 2\nf 1 1 1\n", 1, "'v' needs 3 to 7 numbers, got 2"),
    ("v 1 2 x\n", 1, "'v': 'x' is not a number"),
    (SQUARE + "vt\n", 5, "'vt' needs 1 to 3 numbers, got 0"),
    (SQUARE + "vn 0 0 nan\nf 1 2 3\n", 5, "'vn': numbers must be finite"),
    (SQUARE + "f 1 2\n", 5, "a face needs at least 3 vertices, got 2"),
    (SQUARE + "f 1/1/1/1 2 3\n", 5, "face vertex '1/1/1/1' has more than v/vt/vn"),
    (SQUARE + "f a b c\n", 5, "face vertex 'a' is not of the form v, v/vt, v//vn or v/vt/vn"),
    (SQUARE + "f 0 1 2\n", 5, "face vertex '0' has no position index"),
    (SQUARE + "\nf 1 2 9\n", 6, "v index 9 is out of range (4 defined in the file)"),
    (SQUARE + "f -5 1 2\n", 5, "v index -5 is out of range (4 defined before this face)"),
    (SQUARE + "f 1/3 2/1 3/1\nvt 0 0\n", 5, "vt index 3 is out of range (1 defined in the file)"),
    # Index 0 is never "absent": that is an empty field. One bad corner, and every corner bad
    # (a face the fast pass parses whole).
    (UVN + "f 1/0/1 2/1/1 3/1/1\n", 7, "face vertex '1/0/1': vt index 0 is malformed (OBJ "
                                      "indices start at 1)"),
    (UVN + "f 1/0/1 2/0/1 3/0/1\n", 7, "face vertex '1/0/1': vt index 0 is malformed (OBJ "
                                      "indices start at 1)"),
    (UVN + "f 1/1/1 2/1/1 3/1/0\n", 7, "face vertex '3/1/0': vn index 0 is malformed (OBJ "
                                      "indices start at 1)"),
    (UVN + "f 1//0 2//0 3//0\n", 7, "face vertex '1//0': vn index 0 is malformed (OBJ "
                                   "indices start at 1)"),
])
def test_malformed_lines_name_file_and_line(tmp_path, text, line, message):
    path = obj(tmp_path, text)
    with pytest.raises(MeshError) as caught:
        read_obj(path)
    assert str(caught.value) == f"{path}:{line}: {message}"


def test_unreadable_and_faceless_files(tmp_path):
    with pytest.raises(MeshError, match="missing.obj: cannot read: No such file"):
        read_obj(tmp_path / "missing.obj")
    with pytest.raises(MeshError, match="no faces"):
        read_obj(obj(tmp_path, SQUARE))


def test_a_large_obj_reads_into_the_expected_counts(tmp_path):
    # A 1 MB-class grid: 110 × 110 quads with vt and vn (about 24k triangles).
    n = 110
    lines = [f"v {i} {j} 0" for j in range(n + 1) for i in range(n + 1)]
    lines += [f"vt {i / n} {j / n}" for j in range(n + 1) for i in range(n + 1)]
    lines.append("vn 0 0 1")
    for j in range(n):
        for i in range(n):
            a = j * (n + 1) + i + 1
            lines.append(f"f {a}/{a}/1 {a + 1}/{a + 1}/1 {a + n + 2}/{a + n + 2}/1 {a + n + 1}/{a + n + 1}/1")
    path = obj(tmp_path, "\n".join(lines) + "\n")
    assert path.stat().st_size > 900_000
    mesh = read_obj(path)
    assert mesh.vertex_count == (n + 1) ** 2 and mesh.triangle_count == 2 * n * n


def test_the_fast_and_the_careful_pass_read_the_same_mesh(tmp_path):
    from rastercli.mesh import _build_mesh, _scan_careful
    from rastercli.obj_scan import scan_obj
    from rastercli.scene import EMBEDDED_MESH
    from tests.models import write_blob

    for path in (EMBEDDED_MESH, write_blob(tmp_path / "blob.obj", rings=12, segments=16)):
        data = path.read_bytes()
        fast = scan_obj(data)
        assert fast is not None
        a = _build_mesh(str(path), fast)
        b = _build_mesh(str(path), _scan_careful(str(path), data))
        for name in ("positions", "uvs", "normals", "triangles"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize("text", ["v 0 0 0\r\nv 1 0 0\r\nv 0 1 0\r\nf 1 2 3\r\n",
                                  "v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r"])
def test_windows_and_old_mac_line_endings(tmp_path, text):
    path = tmp_path / "crlf.obj"
    path.write_bytes(text.encode())
    assert read_obj(path).triangle_count == 1


def test_usemtl_per_triangle_on_the_careful_pass_and_polygons(tmp_path):
    # Negative indices take the careful pass; a quad is two triangles of its usemtl.
    path = tmp_path / "m.obj"
    path.write_text("mtllib  my lib.mtl \nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                    "usemtl glass # a comment\nf -4 -3 -2 -1\nusemtl steel\nf 1 2 3\n")
    mesh = read_obj(path)
    assert mesh.material_names == ("glass", "steel") and mesh.material_lines == (6, 8)
    assert mesh.material_libraries == (("my lib.mtl", 1),)
    np.testing.assert_array_equal(mesh.triangle_materials, [0, 0, 1])


def test_usemtl_without_a_name_names_its_line(tmp_path):
    path = tmp_path / "m.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl\nf 1 2 3\n")
    with pytest.raises(MeshError, match=r"m.obj:4: 'usemtl' needs a name"):
        read_obj(path)


@pytest.mark.parametrize("megabytes, compiled, scanned", [
    (2.1, True, True), (2.1, False, False), (1.9, True, False), (8.1, False, True)])
def test_which_files_the_compiled_scan_reads(tmp_path, monkeypatch, megabytes, compiled,
                                             scanned):
    """From 8 MiB on always (its compile pays for itself), from 2 MiB on when its kernels need
    no compile (they load in less time than the careful pass takes), never below."""
    import rastercli.mesh as mesh_module

    calls = []
    real_scan = mesh_module.scan_obj
    monkeypatch.setattr(mesh_module, "scan_is_compiled", lambda: compiled)
    monkeypatch.setattr(mesh_module, "scan_obj", lambda data: calls.append(len(data))
                        or real_scan(data))
    square = (SQUARE + "f 1 2 3 4\n").encode()
    comment = b"# " + b"x" * 1000 + b"\n"
    padding = comment * int(megabytes * 2**20 / len(comment))
    path = tmp_path / "padded.obj"
    path.write_bytes(padding + square)
    mesh = read_obj(path)
    assert bool(calls) == scanned and mesh.triangle_count == 2
