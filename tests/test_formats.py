"""glTF 2.0, STL and PLY (render spec, "glTF 2.0, STL and PLY, as read"): each file of
scenes/formats/make_formats.py renders like the same model written as OBJ, and what OBJ cannot
say is checked by its own values."""

import dataclasses
import json

import numpy as np
import pytest
from PIL import Image

from rastercli.assets import load_geometry, load_vehicle
from rastercli.errors import MeshError
from rastercli.model_formats import parse_model
from rastercli.mtl import parse_mtl
from rastercli.scene import load_scene
from tests.helpers import REPO, load_module

SIZE = ("--size", "96x72")


@pytest.fixture(scope="module")
def formats():
    return load_module(REPO / "scenes" / "formats" / "make_formats.py", "make_formats")


def pixels(path):
    return np.asarray(Image.open(path).convert("RGB")).astype(int)


def within(a, b, levels=2):
    return float((np.abs(a - b).max(axis=2) <= levels).mean())


def read(path):
    return parse_model(path.read_bytes(), path, str(path))


@pytest.mark.parametrize("case", ["hierarchy", "quantized", "sparse", "strips", "textured",
                                  "textured_embedded"])
def test_a_gltf_renders_like_its_obj_in_diffuse_mode(run, tmp_path, formats, case):
    writer = {"textured_embedded": lambda f: formats.write_textured(f, embedded=True)}.get(
        case, getattr(formats, f"write_{case}", None))
    model, obj = writer(tmp_path)
    for path, out in ((model, "model.png"), (obj, "obj.png")):
        result = run("render", path, "--mode", "diffuse", *SIZE, "-o", out)
        assert result.exit_code == 0, result.output + result.stderr
    gltf, reference = pixels(tmp_path / "model.png"), pixels(tmp_path / "obj.png")
    assert (np.abs(reference - 100) > 0).any(axis=2).mean() > 0.05  # something is drawn
    assert within(gltf, reference) >= 0.99


def test_the_hierarchy_has_every_node_and_skips_lines_saying_so(run, tmp_path, formats):
    model, _ = formats.write_hierarchy(tmp_path)
    result = run("render", model, *SIZE)
    assert result.exit_code == 0
    assert "hierarchy.glb: lines are not drawn (triangles only)\n" in result.stderr
    loaded = read(model)
    # Four box instances (12 triangles each); the line primitives are left out.
    assert loaded.mesh.triangle_count == 48
    assert [m.name for m in loaded.materials] == ["red", "blue"]
    assert np.bincount(loaded.mesh.triangle_materials).tolist() == [24, 24]


def test_quantized_attributes_are_scaled_as_normalized_integers(tmp_path, formats):
    model, _ = formats.write_quantized(tmp_path)
    mesh = read(model).mesh
    _, normals, uvs, _ = formats.box((0.5, 0.25, 0.75))
    quantized = np.rint(uvs * 65535) / 65535
    assert np.allclose(np.sort(mesh.uvs, axis=0), np.sort(quantized, axis=0), atol=1e-7)
    assert np.allclose(np.abs(mesh.normals).max(axis=1), 1.0)
    assert np.allclose(mesh.positions.min(axis=0), (-0.5, -0.25, -0.75))


def test_init_mesh_writes_the_scene_a_bare_gltf_makes(run, tmp_path, formats):
    model, _ = formats.write_textured(tmp_path)
    assert run("init", "work", "--mesh", model).exit_code == 0
    assert run("render", model, *SIZE, "-o", "direct.png").exit_code == 0
    result = run("render", "work/scene.toml", *SIZE, "-o", "pinned.png")
    assert result.exit_code == 0, result.output + result.stderr
    assert np.array_equal(pixels(tmp_path / "direct.png"), pixels(tmp_path / "pinned.png"))


@pytest.mark.parametrize("kind", ["stl_binary", "stl_ascii", "ply_binary", "ply_ascii"])
def test_stl_and_ply_render_like_the_obj_with_flat_normals(run, tmp_path, formats, kind):
    paths = formats.write_stl_ply(tmp_path)
    for name, path in (("model", paths[kind]), ("obj", paths["obj"])):
        (tmp_path / f"{name}.toml").write_text(
            f'[camera]\nframe = true\n[vehicle]\nmesh = "{path.name}"\nposition = [0.0, 0.0, 0.0]'
            f'\npivot = "center"\nnormals = "flat"\n[vehicle.textures]\ndiffuse = [0.7, 0.6, '
            f'0.5]\n[shading]\nmode = "diffuse"\nnormal_map = false\n')
        result = run("render", tmp_path / f"{name}.toml", *SIZE, "-o", f"{name}.png")
        assert result.exit_code == 0, result.output + result.stderr
    model, reference = pixels(tmp_path / "model.png"), pixels(tmp_path / "obj.png")
    assert (np.abs(reference - 100) > 0).any(axis=2).mean() > 0.05
    assert within(model, reference) >= 0.99


def test_stl_is_flat_and_ply_polygons_are_ear_clipped(tmp_path, formats):
    paths = formats.write_stl_ply(tmp_path)
    stl = read(paths["stl_binary"]).mesh
    assert stl.vertex_count == 36 and stl.triangle_count == 12
    p = stl.positions[stl.triangles].astype(np.float64)
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    assert np.allclose(stl.normals[stl.triangles[:, 0]], face, atol=1e-6)
    ply = read(paths["ply_binary"]).mesh
    assert ply.vertex_count == 8 and ply.triangle_count == 12
    # An L-shaped face: its 4 triangles cover its area, not its notch.
    corners = [(0, 0), (2, 0), (2, 1), (1, 1), (1, 2), (0, 2)]
    text = ("ply\nformat ascii 1.0\nelement vertex 6\nproperty float x\nproperty float y\n"
            "property float z\nproperty float s\nproperty float t\nproperty uchar red\n"
            "property uchar green\nproperty uchar blue\nelement face 1\n"
            "property list uchar int vertex_indices\nend_header\n"
            + "".join(f"{x} {y} 0 {x / 2} {y / 2} 255 0 51\n" for x, y in corners)
            + "6 2 3 4 5 0 1\n")
    (tmp_path / "l.ply").write_text(text)
    model = read(tmp_path / "l.ply")
    q = model.mesh.positions[model.mesh.triangles].astype(np.float64)
    area = np.abs(np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])[:, 2]).sum() / 2
    assert model.mesh.triangle_count == 4 and area == pytest.approx(3.0)
    assert np.allclose(model.mesh.uvs[1], (1.0, 1.0))  # s t, with t flipped like OBJ's v
    assert np.allclose(model.colors[0], (1.0, 0.0, 0.2, 1.0))


def test_alpha_double_sided_and_emissive_are_carried(run, tmp_path, formats):
    model = read(formats.write_alpha(tmp_path))
    mask, blend, two_sides, glow = model.materials
    texture = formats.checker(4, seed=5, alpha=True)
    assert mask.alpha_mode == "MASK" and mask.alpha_cutoff == 0.3
    assert np.array_equal(mask.alpha, texture[:, :, 3])
    assert np.array_equal(mask.diffuse, texture[:, :, :3])
    assert blend.alpha_mode == "BLEND" and blend.alpha == pytest.approx(0.4)
    # metallicFactor defaults to 1: no diffuse albedo, ks the base colour.
    assert blend.diffuse == (0.0, 0.0, 0.0)
    assert blend.specular == pytest.approx((0.2, 0.9, 0.2))
    assert two_sides.double_sided and not mask.double_sided
    assert glow.emissive == (1.0, 1.0, 1.0) and glow.emissive_scale == (3.0, 1.5, 0.0)
    result = run("render", tmp_path / "alpha.gltf", *SIZE)
    assert result.exit_code == 0
    assert "not applied" not in result.stderr  # every part of it is drawn


def test_metallic_roughness_is_baked_into_the_spec_maps(tmp_path, formats):
    b = formats.Builder()
    p, n, uv, t = formats.box()
    base = formats.checker(4, seed=1)
    texture = b.image(base, "buffer", tmp_path, "")
    mat = b.material(name="half", pbrMetallicRoughness={
        "baseColorTexture": {"index": texture}, "metallicFactor": 0.5, "roughnessFactor": 0.3})
    mesh = b.mesh([{"attributes": {"POSITION": b.accessor(p), "NORMAL": b.accessor(n),
                                   "TEXCOORD_0": b.accessor(uv)},
                    "indices": b.accessor(t.reshape(-1), formats.USHORT), "material": mat}])
    b.node(mesh=mesh)
    path = b.write(tmp_path / "metal.glb")
    (material,) = read(path).materials
    assert np.array_equal(material.diffuse, np.rint(base * 0.5).astype(np.uint8))
    assert np.array_equal(material.specular,
                          np.rint((0.02 + 0.5 * base / 255.0) * 255.0).astype(np.uint8))
    assert material.metallic_roughness == (0.0, 0.3, 0.5) and material.gloss is None
    # The scene's shininess does not make a glTF material's exponent: its roughness does, in
    # the gloss map's place; a gloss the scene gives replaces it, and a specular colour the
    # scene gives is no mix of the base colour (metallic 0: vertex colours leave it).
    (tmp_path / "s.toml").write_text('[vehicle]\nmesh = "metal.glb"\n[shading]\nmode = '
                                     '"combined"\nshininess = 0.0\nnormal_map = false\n')
    scene = load_scene(tmp_path / "s.toml")
    _, (loaded,) = load_vehicle(scene, ("diffuse", "specular", "gloss"))
    assert loaded.metallic_roughness == (0.0, 0.3, 0.5) and loaded.gloss is None
    glossy = dataclasses.replace(scene, vehicle=dataclasses.replace(
        scene.vehicle, textures=dataclasses.replace(scene.vehicle.textures,
                                                    gloss=(2.0, 2.0, 2.0))))
    _, (loaded,) = load_vehicle(glossy, ("diffuse", "specular", "gloss"))
    assert loaded.metallic_roughness is None and loaded.gloss == (2.0, 2.0, 2.0)
    plain = dataclasses.replace(scene, vehicle=dataclasses.replace(
        scene.vehicle, textures=dataclasses.replace(scene.vehicle.textures,
                                                    specular=(0.5, 0.5, 0.5))))
    _, (loaded,) = load_vehicle(plain, ("diffuse", "specular", "gloss"))
    assert loaded.metallic_roughness == (0.0, 0.3, 0.0) and loaded.specular == (0.5, 0.5, 0.5)


def test_normal_textures_are_turned_y_down_and_given_tangents_kept(tmp_path, formats):
    model = read(formats.write_normal_mapped(tmp_path))
    (material,) = model.materials
    texture = formats.checker(4, seed=9)
    assert np.array_equal(material.normal[:, :, [0, 2]], texture[:, :, [0, 2]])
    assert np.array_equal(material.normal[:, :, 1], 255 - texture[:, :, 1])
    given, computed = model.tangents[:24], model.tangents[24:]
    assert np.isnan(computed).all()
    right = np.repeat([r for _, r in formats._FACES], 4, axis=0) * (1, 1, -1)
    assert np.allclose(given[:, :3], right)
    assert given[:, 3].tolist() == [1.0] * 8 + [-1.0] * 4 + [1.0] * 12


def test_a_bare_glb_animates(run, tmp_path, formats):
    model, _ = formats.write_hierarchy(tmp_path)
    result = run("animate", model, "--turns", "1", "--fps", "4", "--seconds", "1",
                 "--size", "32x24", "-o", "turn.gif", "-q")
    assert result.exit_code == 0, result.output + result.stderr
    assert (tmp_path / "turn.gif").stat().st_size > 0


def test_parts_mix_formats(run, tmp_path, formats):
    model, _ = formats.write_hierarchy(tmp_path)
    paths = formats.write_stl_ply(tmp_path)
    (tmp_path / "mix.toml").write_text(
        f'[camera]\nframe = true\n[vehicle]\nposition = [0.0, 0.0, 0.0]\n[vehicle.textures]\n'
        f'diffuse = [0.5, 0.5, 0.5]\n[[vehicle.parts]]\nmesh = "{model.name}"\n'
        f'[[vehicle.parts]]\nmesh = "{paths["stl_ascii"].name}"\noffset = [3.0, 0.0, 0.0]\n'
        f'[shading]\nmode = "diffuse"\nnormal_map = false\n')
    result = run("render", tmp_path / "mix.toml", *SIZE)
    assert result.exit_code == 0, result.output + result.stderr


def test_mtl_opacity_is_read_as_blend(tmp_path):
    (tmp_path / "a.png").write_bytes(b"")
    Image.fromarray(np.full((2, 2, 3), 200, np.uint8)).save(tmp_path / "mask.png")
    (tmp_path / "m.mtl").write_text("newmtl shell\nKd 1 1 1\nd 0.25\nnewmtl glass\nKd 1 1 1\n"
                                    "Tr 0.5\nmap_d mask.png\nnewmtl solid\nKd 1 1 1\nd 1\n")
    library = parse_mtl((tmp_path / "m.mtl").read_bytes(), tmp_path / "m.mtl")
    assert library["shell"].alpha == 0.25 and library["glass"].alpha == 0.5
    assert library["glass"].alpha_map == tmp_path / "mask.png"
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 1\nv 1 0 1\nv 0 1 1\nusemtl shell\n"
                                    "f 1 2 3\nusemtl glass\nf 1 3 2\nusemtl solid\nf 1 2 3\n")
    (tmp_path / "s.toml").write_text('[vehicle]\nmesh = "m.obj"\n[shading]\nmode = "diffuse"\n'
                                     'normal_map = false\n')
    _, (shell, glass, solid) = load_vehicle(load_scene(tmp_path / "s.toml"), ("diffuse",))
    assert (shell.alpha_mode, shell.alpha) == ("BLEND", 0.25)
    assert glass.alpha_mode == "BLEND" and (glass.alpha == 100).all()  # 200 × 0.5
    assert solid.alpha_mode == "OPAQUE" and solid.alpha is None


def _gltf(tmp_path, document, name="bad.gltf"):
    document = {"asset": {"version": "2.0"}, **document}
    (tmp_path / name).write_text(json.dumps(document))
    return tmp_path / name


@pytest.mark.parametrize("document, message", [
    ({"extensionsUsed": ["KHR_draco_mesh_compression"],
      "extensionsRequired": ["KHR_draco_mesh_compression"]},
     "bad.gltf: uses KHR_draco_mesh_compression, which rastercli does not decode"),
    ({"extensionsUsed": ["EXT_meshopt_compression"]},
     "bad.gltf: uses EXT_meshopt_compression, which rastercli does not decode"),
    ({"extensionsRequired": ["KHR_materials_volume"]},
     "bad.gltf: requires the extension KHR_materials_volume, which rastercli does not read"),
    ({"buffers": [{"uri": "gone.bin", "byteLength": 4}],
      "bufferViews": [{"buffer": 0, "byteLength": 4}],
      "accessors": [{"bufferView": 0, "componentType": 5126, "count": 1, "type": "SCALAR"}],
      "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}], "nodes": [{"mesh": 0}]},
     "bad.gltf: buffers[0]: cannot read"),
    ({"meshes": [{"primitives": [{"attributes": {"POSITION": 3}}]}], "nodes": [{"mesh": 0}]},
     "bad.gltf: accessors[3] does not exist (0 accessors)"),
    ({"asset": {"version": "1.0"}}, "bad.gltf: glTF version 1.0: rastercli reads glTF 2.0"),
])
def test_a_bad_gltf_is_one_line_and_writes_nothing(run, tmp_path, document, message):
    path = _gltf(tmp_path, document)
    result = run("render", path, "-o", "out.png")
    assert result.exit_code == 1, result.output + result.stderr
    assert result.stderr.count("\n") == 1 and message in result.stderr
    if "gone.bin" in json.dumps(document):
        assert "gone.bin" in result.stderr
    assert not (tmp_path / "out.png").exists()


def test_bad_stl_ply_and_unknown_files_are_one_line(run, tmp_path):
    (tmp_path / "short.stl").write_bytes(b"\0" * 80 + (5).to_bytes(4, "little") + b"\0" * 10)
    (tmp_path / "bad.ply").write_text("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x"
                                      "\nproperty float y\nproperty float z\nelement face 1\n"
                                      "property list uchar int vertex_indices\nend_header\n"
                                      "0 0 0\n3 0 1 2\n")
    (tmp_path / "m.fbx").write_bytes(b"\xc0\x01")
    facet = "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n{}endloop\nendfacet\n"
    (tmp_path / "two.stl").write_text("solid a\n" + facet.format("vertex 0 1 0\n")
                                      + facet.format("") + "endsolid a\n")
    (tmp_path / "cut.stl").write_text("solid a\n" + facet.format("vertex 0 1 0\n")[:-25])
    cases = [(("render", "short.stl"), 1, "short.stl: neither a binary STL"),
             (("render", "two.stl"), 1, "two.stl:13: a facet needs exactly 3 vertices, this one "
                                        "has 2"),
             (("render", "cut.stl"), 1, "cut.stl: the file ends inside a facet"),
             (("render", "bad.ply"), 1, "bad.ply: vertex index 1 is out of range (1 vertices)"),
             (("render", "m.fbx"), 1, "m.fbx: .fbx is not a model rastercli reads: models are "
                                      ".obj, .gltf, .glb, .stl, .ply; scenes are .toml"),
             (("init", "work", "--mesh", "m.fbx"), 1, "m.fbx: .fbx is not a model")]
    for args, code, message in cases:
        result = run(*args)
        assert result.exit_code == code, (args, result.output + result.stderr)
        assert result.stderr.count("\n") == 1 and message in result.stderr, result.stderr
    (tmp_path / "s.toml").write_text('[vehicle]\nmesh = "m.fbx"\n')
    result = run("render", "s.toml")
    assert result.exit_code == 1 and "m.fbx: .fbx is not a model" in result.stderr
    assert not (tmp_path / "work").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.ply", "cut.stl", "m.fbx",
                                                         "s.toml", "short.stl", "two.stl"]


def test_an_unknown_extension_is_said_once_and_ignored(run, tmp_path, formats):
    b = formats.Builder(("KHR_materials_sheen",))
    p, n, _, t = formats.box()
    mesh = b.mesh([{"attributes": {"POSITION": b.accessor(p), "NORMAL": b.accessor(n)},
                    "indices": b.accessor(t.reshape(-1), formats.USHORT)}])
    b.node(mesh=mesh)
    b.write(tmp_path / "sheen.gltf", "data")
    result = run("render", "sheen.gltf", *SIZE)
    assert result.exit_code == 0, result.output + result.stderr
    assert "sheen.gltf: ignored the extension KHR_materials_sheen\n" in result.stderr


def test_reader_errors_name_the_file(tmp_path):
    (tmp_path / "x.glb").write_bytes(b"glTF" + (1).to_bytes(4, "little") + b"\0" * 12)
    with pytest.raises(MeshError, match=r"x.glb: GLB version 1: rastercli reads glTF 2.0"):
        read(tmp_path / "x.glb")


def test_ply_faces_of_mixed_sizes_in_ascii_and_binary(tmp_path):
    header = ("ply\nformat {}\nelement vertex 5\nproperty float x\nproperty float y\n"
              "property float z\nelement face 2\nproperty list uchar int vertex_indices\n"
              "property uchar flags\nend_header\n")
    corners = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (2, 0, 0)]
    (tmp_path / "a.ply").write_text(header.format("ascii 1.0")
                                    + "".join(f"{x} {y} {z}\n" for x, y, z in corners)
                                    + "4 0 1 2 3 7\n3 1 4 2 7\n")
    faces = (bytes([4]) + np.array([0, 1, 2, 3], "<i4").tobytes() + bytes([7])
             + bytes([3]) + np.array([1, 4, 2], "<i4").tobytes() + bytes([7]))
    (tmp_path / "b.ply").write_bytes(header.format("binary_little_endian 1.0").encode()
                                     + np.array(corners, "<f4").tobytes() + faces)
    for name in ("a.ply", "b.ply"):
        mesh = read(tmp_path / name).mesh
        assert mesh.triangles.tolist() == [[0, 2, 1], [0, 3, 2], [1, 2, 4]]
    (tmp_path / "c.ply").write_text(header.format("ascii 1.0")
                                    + "".join(f"{x} {y} {z}\n" for x, y, z in corners)
                                    + "4 0 1 2 3 7\n3 1 x 2 7\n")
    with pytest.raises(MeshError, match=r"c.ply:17: face 1: cannot read '3 1 x 2 7'"):
        read(tmp_path / "c.ply")


def _strips_by_hand(indices):
    """Triangle strips decoded one entry at a time, as GL_TRIANGLE_STRIP draws them."""
    triangles, strip = [], []
    for index in list(indices) + [-1]:
        if index < 0:
            for k in range(len(strip) - 2):
                a, b, c = strip[k:k + 3]
                if len({a, b, c}) == 3:
                    triangles.append([b, a, c] if k % 2 else [a, b, c])
            strip = []
        else:
            strip.append(index)
    return triangles


@pytest.mark.parametrize("indices", [
    [0, 1, 2, 3, 4],  # one strip, unended
    [0, 1, 2, 3, -1, 4, 5, 6, -1],  # two, each ended
    [0, 1, 2, 3, 3, 4, 4, 5, 6, 7, -1, 8, 9, -1, 1, 2, 5],  # joined by repeats; one too short
    [-1, -1, 0, 1, 2, -1, -1],
    [0, 1],
])
def test_triangle_strips_wind_as_their_first_triangle(indices):
    from rastercli.ply import strip_triangles
    got = strip_triangles(np.array(indices, np.int64))
    assert got.dtype == np.int64 and got.shape[1:] == (3,)
    assert got.tolist() == _strips_by_hand(indices)


def test_a_ply_of_tristrips_reads_as_its_triangles(tmp_path):
    """Stanford's scans store triangle strips (element tristrips, -1 between strips): read in
    ASCII and binary, one record or several, beside faces; each triangle faces the way of the
    strip's first, so back-face culling keeps a strip's front."""
    corners = [(0, 0, 0), (0, 1, 0), (1, 0, 0), (1, 1, 0), (2, 0, 0), (2, 1, 0), (3, 0, 0)]
    header = ("ply\nformat {}\nelement vertex 7\nproperty float x\nproperty float y\n"
              "property float z\n{}end_header\n")
    strips = "element tristrips {}\nproperty list int int vertex_indices\n"
    records = [[0, 1, 2, 3, -1, 2, 3, 4, 5, 6], [4, 5, 6]]
    ascii_ = "".join(f"{x} {y} {z}\n" for x, y, z in corners)
    (tmp_path / "one.ply").write_text(
        header.format("ascii 1.0", strips.format(1)) + ascii_
        + " ".join(map(str, [len(records[0])] + records[0])) + "\n")
    (tmp_path / "two.ply").write_bytes(
        header.format("binary_big_endian 1.0", strips.format(2)).encode()
        + np.array(corners, ">f4").tobytes()
        + b"".join(np.array([len(r)] + r, ">i4").tobytes() for r in records))
    (tmp_path / "both.ply").write_text(
        header.format("ascii 1.0", "element face 1\nproperty list uchar int vertex_indices\n"
                      + strips.format(1)) + ascii_ + "3 0 2 4\n4 4 5 6 -1\n")
    swap = lambda triangles: [[a, c, b] for a, b, c in triangles]  # to left-handed, as OBJ
    one = read(tmp_path / "one.ply").mesh.triangles.tolist()
    assert one == swap([[0, 1, 2], [2, 1, 3], [2, 3, 4], [4, 3, 5], [4, 5, 6]])
    # Two records are strips of their own: 4 5 6 does not join the first record's last strip.
    two = read(tmp_path / "two.ply").mesh.triangles.tolist()
    assert two == one + swap([[4, 5, 6]])
    assert read(tmp_path / "both.ply").mesh.triangles.tolist() == swap([[0, 2, 4], [4, 5, 6]])
    # Seen from the default side (z towards the camera before the flip), every triangle of a
    # strip winds the same way as its first.
    mesh = read(tmp_path / "one.ply").mesh
    q = mesh.positions[mesh.triangles].astype(np.float64)
    turn = np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])[:, 2]
    assert (np.sign(turn) == np.sign(turn[0])).all()


def test_bad_tristrips_are_one_line_errors(tmp_path):
    head = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\n")
    body = "0 0 0\n1 0 0\n0 1 0\n"
    cases = {
        "range.ply": ("element tristrips 1\nproperty list int int vertex_indices\n",
                      "4 0 1 2 3\n", r"range.ply: tristrips: vertex index 3 is out of range "
                                      r"\(3 vertices\)"),
        "minus.ply": ("element tristrips 1\nproperty list int int vertex_indices\n",
                      "4 0 1 -2 2\n", r"tristrips: vertex index -2 is out of range"),
        "short.ply": ("element tristrips 1\nproperty list int int vertex_indices\n",
                      "3 0 1 -1\n", r"short.ply: no faces"),
        "none.ply": ("element edge 0\nproperty int vertex1\n", "",
                     r"none.ply: a PLY model needs a 'vertex' element and a 'face' or "
                     r"'tristrips' element"),
    }
    for name, (element, rows, message) in cases.items():
        (tmp_path / name).write_text(head + element + "end_header\n" + body + rows)
        with pytest.raises(MeshError, match=message):
            read(tmp_path / name)
    # A file cut short names the element it ends in, ASCII and binary.
    strips = "element tristrips 1\nproperty list int int vertex_indices\nend_header\n"
    (tmp_path / "cut.ply").write_text(head + strips + "0 0 0\n1 0 0\n")
    with pytest.raises(MeshError, match=r"cut.ply: the file ends inside its 'vertex' element "
                                        r"\(3 records\)$"):
        read(tmp_path / "cut.ply")
    (tmp_path / "cut.bin.ply").write_bytes(
        head.replace("ascii", "binary_little_endian").encode() + strips.encode()
        + np.zeros((3, 3), "<f4").tobytes() + np.array([5, 0, 1, 2], "<i4").tobytes())
    with pytest.raises(MeshError, match=r"the file ends inside its 'tristrips' element "
                                        r"\(1 record\)$"):
        read(tmp_path / "cut.bin.ply")


def test_the_files_tangents_and_colours_follow_the_merged_mesh(tmp_path, formats):
    model = formats.write_normal_mapped(tmp_path)
    paths = formats.write_stl_ply(tmp_path)
    (tmp_path / "s.toml").write_text(
        f'[vehicle]\n[[vehicle.parts]]\nmesh = "{paths["stl_ascii"].name}"\n'
        f'[[vehicle.parts]]\nmesh = "{model.name}"\n')
    geometry = load_geometry(load_scene(tmp_path / "s.toml"))
    assert geometry.tangents.shape == (36 + 48, 4) and geometry.colors is None
    assert np.isnan(geometry.tangents[:36]).all() and np.isnan(geometry.tangents[60:]).all()
    assert np.array_equal(geometry.tangents[36:60], read(model).tangents[:24])
