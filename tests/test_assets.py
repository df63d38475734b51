"""The vehicle's files to a merged mesh and its materials: .mtl reading, overrides, constants,
parts, normals, and the one error that lists everything missing."""

import dataclasses
import shutil

import numpy as np
import pytest

from rastercli import SceneError, load_scene
from rastercli.assets import load_vehicle, material_notes, resolve_scene, scene_for_mesh
from rastercli.errors import MeshError
from rastercli.materials import DEFAULTS
from rastercli.mesh import read_obj
from rastercli.mtl import parse_mtl
from rastercli.scene import DATA_DIR, EMBEDDED_MESH, Scene, Textures, Vehicle
from rastercli.textures import load_texture
from tests.models import MATERIAL_COLOURS, write_figure, write_materials_model, write_sphere

ALL = ("diffuse", "specular", "gloss", "normal")


def mesh_scene(path, **shading):
    scene = scene_for_mesh(path)[0]
    return dataclasses.replace(scene, shading=dataclasses.replace(scene.shading, **shading))


def test_usemtl_names_each_triangle_in_order_of_first_use(tmp_path):
    path = tmp_path / "m.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nusemtl b\nf 1 2 3 4\n"
                    "usemtl a\nusemtl c\nf 1 3 4\nusemtl b\nf 1 2 3\n")
    mesh = read_obj(path)
    assert mesh.material_names == ("", "b", "c")
    assert mesh.material_lines == (0, 6, 9)
    np.testing.assert_array_equal(mesh.triangle_materials, [0, 1, 1, 2, 1])


def test_a_mesh_without_usemtl_has_no_material_list():
    mesh = read_obj(EMBEDDED_MESH)
    assert mesh.triangle_materials is None and mesh.material_names == ()


def test_mtl_reads_constants_maps_and_neutral_options(tmp_path):
    model = write_materials_model(tmp_path)
    library = parse_mtl((tmp_path / "boxes.mtl").read_bytes(), tmp_path / "boxes.mtl")
    assert list(library) == ["red", "green", "blue"]
    red, green, blue = library.values()
    assert red.maps == {"diffuse": tmp_path / "red.png", "normal": tmp_path / "flat_normal.png"}
    assert red.colours == {"specular": (0.2, 0.2, 0.2)} and red.exponent == 10.0
    assert green.maps["normal"] == tmp_path / "tilted normal.png"  # a name with a space
    assert green.maps["gloss"] == tmp_path / "gloss.png" and green.exponent is None
    assert blue.maps["normal"] == tmp_path / "flat_normal.png" and blue.line == 14
    assert model.exists()


@pytest.mark.parametrize("statement, message", [
    ("map_Kd -s 2 2 1 a.png", "'map_Kd' option -s 2 2 1 is not supported (only -s 1 1 1"),
    ("map_Bump -bm 0.5 n.png", "'map_Bump' option -bm 0.5 is not supported (only -bm 1"),
    ("map_Kd -clamp on a.png", "'map_Kd' option -clamp on is not supported"),
    ("norm -o 0.5 n.png", "'norm' option -o 0.5 is not supported"),
    ("map_Kd -imfchan r a.png", "'map_Kd' option -imfchan is not supported"),
    ("map_Ks -zz 1 a.png", "'map_Ks' option -zz is not supported"),
    ("map_Kd -bm", "'map_Kd' needs a file name"),
    ("map_Ns -mm 0 a.png", "'map_Ns' option -mm needs its values and then a file name"),
    ("Kd 1 x 0", "'Kd' takes numbers, got '1 x 0'"),
    ("Kd spectral a.rfl", "'Kd' takes numbers"),
    ("Ns -3", "'Ns' must be ≥ 0, got -3"),
])
def test_mtl_refuses_what_it_cannot_honour_naming_file_and_line(tmp_path, statement, message):
    path = tmp_path / "bad.mtl"
    path.write_text(f"# a comment\nnewmtl m\n{statement}\n")
    with pytest.raises(MeshError) as caught:
        parse_mtl(path.read_bytes(), path)
    assert str(caught.value).startswith(f"{path}:3: {message}")


def test_mtl_statements_before_newmtl_are_an_error(tmp_path):
    path = tmp_path / "bad.mtl"
    path.write_text("Kd 1 1 1\n")
    with pytest.raises(MeshError, match=r"bad.mtl:1: 'Kd' before any 'newmtl'"):
        parse_mtl(path.read_bytes(), path)


def test_load_vehicle_gives_each_material_its_maps_and_constants(tmp_path):
    model = write_materials_model(tmp_path)
    scene = mesh_scene(model)
    mesh, materials = load_vehicle(scene, ALL)
    assert [m.name for m in materials] == ["red", "green", "blue"]
    red, green, blue = materials
    np.testing.assert_array_equal(red.diffuse, load_texture(tmp_path / "red.png"))
    assert red.specular == (0.2, 0.2, 0.2)
    assert red.gloss == pytest.approx((10 / 25,) * 3)  # Ns over shading.shininess
    assert green.diffuse == pytest.approx(tuple(c / 255 for c in MATERIAL_COLOURS["green"]))
    np.testing.assert_array_equal(green.gloss, load_texture(tmp_path / "gloss.png"))
    np.testing.assert_array_equal(green.normal, load_texture(tmp_path / "tilted normal.png"))
    assert blue.gloss == pytest.approx((2.0, 2.0, 2.0))
    # 12 triangles per box, the boxes in file order.
    np.testing.assert_array_equal(mesh.triangle_materials, np.repeat([0, 1, 2], 12))


def test_only_the_kinds_the_mode_needs_are_read(tmp_path):
    model = write_materials_model(tmp_path)
    (tmp_path / "spec.png").write_bytes(b"not an image")
    (tmp_path / "tilted normal.png").unlink()
    _, materials = load_vehicle(mesh_scene(model, mode="diffuse", normal_map=False), ("diffuse",))
    assert all(m.specular is None and m.normal is None and m.gloss is None for m in materials)
    # No map at all: the .mtl is not even opened.
    (tmp_path / "boxes.mtl").unlink()
    mesh, materials = load_vehicle(dataclasses.replace(Scene(), vehicle=Vehicle(mesh=model)), ())
    assert len(materials) == 3 and mesh.triangle_count == 36


def test_scene_textures_override_the_mtl_and_may_be_constants(tmp_path):
    write_materials_model(tmp_path)
    (tmp_path / "scene.toml").write_text(
        'vehicle.mesh = "boxes.obj"\n[vehicle.textures]\nspecular = [0.5, 0.25, 0.0]\n'
        'gloss = 2\nnormal = "flat_normal.png"\n')
    _, materials = load_vehicle(load_scene(tmp_path / "scene.toml"), ALL)
    assert all(m.specular == (0.5, 0.25, 0.0) and m.gloss == (2.0, 2.0, 2.0) for m in materials)
    for material in materials:
        np.testing.assert_array_equal(material.normal, load_texture(tmp_path / "flat_normal.png"))
    np.testing.assert_array_equal(materials[0].diffuse, load_texture(tmp_path / "red.png"))


def test_what_a_material_lacks_takes_the_default_said_in_one_line(tmp_path):
    (tmp_path / "d.png").write_bytes((DATA_DIR / "vehicle_diffuse.png").read_bytes())
    (tmp_path / "m.mtl").write_text("newmtl a\nmap_Kd d.png\n\nnewmtl b\nKd 1 0 0\nKs 1 1 1\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\n"
                                    "f 1 2 3\nusemtl b\nf 1 3 2\n")
    (tmp_path / "scene.toml").write_text('vehicle.mesh = "m.obj"\n')
    scene = load_scene(tmp_path / "scene.toml")
    kinds = ("diffuse", "specular", "gloss", "normal")
    _, materials = load_vehicle(scene, kinds)
    assert materials[0].specular == DEFAULTS["specular"] == (0.0, 0.0, 0.0)
    assert materials[0].gloss == materials[1].gloss == DEFAULTS["gloss"] == (1.0, 1.0, 1.0)
    assert materials[1].specular == (1.0, 1.0, 1.0) and materials[1].diffuse == (1.0, 0.0, 0.0)
    defaults, flat = material_notes(scene, kinds)
    # A material without a normal map is flat, not lacking: the normal map has its own line.
    assert defaults == (f"defaults: no Ks or map_Ks in 'a' ({tmp_path / 'm.mtl'}:1): specular 0, "
                        f"no highlight; no Ns or map_Ns in 'a' ({tmp_path / 'm.mtl'}:1) and 1 "
                        f"more: gloss 1, the exponent is shading.shininess (25)")
    assert flat.startswith("shading.normal_map is on, but 'a'")
    assert material_notes(scene, ("diffuse",)) == []


def test_a_material_without_a_normal_map_is_flat(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 1 0 0\nKs 1 1 1\nNs 10\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\n"
                                    "f 1 2 3\n")
    (tmp_path / "scene.toml").write_text('vehicle.mesh = "m.obj"\n')
    _, materials = load_vehicle(load_scene(tmp_path / "scene.toml"),
                                ("diffuse", "specular", "gloss", "normal"))
    assert materials[0].normal is None and materials[0].diffuse == (1.0, 0.0, 0.0)


def test_a_mesh_without_mtl_takes_every_default(tmp_path):
    shutil.copy(EMBEDDED_MESH, tmp_path / "car.obj")
    scene = dataclasses.replace(Scene(), vehicle=Vehicle(mesh=tmp_path / "car.obj",
                                                         textures=Textures()))
    _, materials = load_vehicle(scene, ("diffuse", "specular", "gloss"))
    assert [(m.diffuse, m.specular, m.gloss) for m in materials] == \
        [((0.8, 0.8, 0.8), (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))]


def test_usemtl_of_a_material_no_library_defines(tmp_path):
    (tmp_path / "m.mtl").write_text("newmtl a\nKd 1 1 1\n")
    (tmp_path / "m.obj").write_text("mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\n\nusemtl zz\n"
                                    "f 1 2 3\n")
    scene = dataclasses.replace(Scene(), vehicle=Vehicle(mesh=tmp_path / "m.obj",
                                                         textures=Textures()))
    with pytest.raises(MeshError, match=r"m.obj:6: usemtl 'zz': no such material in m.mtl"):
        load_vehicle(scene, ("diffuse",))
    (tmp_path / "m.mtl").unlink()
    with pytest.raises(MeshError, match=r"m.obj:1: mtllib 'm.mtl': cannot read"):
        load_vehicle(scene, ("diffuse",))


def test_an_unreadable_map_names_the_mtl_line(tmp_path):
    model = write_materials_model(tmp_path)
    (tmp_path / "blue.png").write_bytes(b"garbage")
    with pytest.raises(MeshError, match=r"boxes.mtl:17: cannot read .*blue.png"):
        load_vehicle(mesh_scene(model, mode="diffuse", normal_map=False), ("diffuse",))


def test_the_embedded_vehicle_through_an_mtl_loads_as_the_default_scene(tmp_path):
    # An OBJ with an .mtl that names the four maps gives exactly the default scene's arrays.
    (tmp_path / "car.mtl").write_text(
        "newmtl paint\n" + "".join(f"{statement} {DATA_DIR / f'vehicle_{kind}.png'}\n"
                                   for statement, kind in (("map_Kd", "diffuse"),
                                                           ("map_Ks", "specular"),
                                                           ("map_Ns", "gloss"),
                                                           ("norm", "normal"))))
    (tmp_path / "car.obj").write_text("mtllib car.mtl\nusemtl paint\n" + EMBEDDED_MESH.read_text())
    default_mesh, (default,) = load_vehicle(load_scene(), ALL)
    scene = dataclasses.replace(Scene(), vehicle=Vehicle(mesh=tmp_path / "car.obj",
                                                         textures=Textures()))
    mesh, (material,) = load_vehicle(scene, ALL)
    for name in ("positions", "uvs", "normals", "triangles", "triangle_materials"):
        np.testing.assert_array_equal(getattr(mesh, name), getattr(default_mesh, name))
    for kind in ALL:
        np.testing.assert_array_equal(material.map_of(kind), default.map_of(kind))


def test_parts_merge_with_their_offsets_and_materials(tmp_path):
    scene = load_scene(write_figure(tmp_path))
    mesh, materials = load_vehicle(scene, ("diffuse", "specular", "gloss"))
    body, head, eye = (read_obj(tmp_path / name) for name in ("body.obj", "head.obj", "eye.obj"))
    assert mesh.vertex_count == body.vertex_count + head.vertex_count + 2 * eye.vertex_count
    assert [m.name for m in materials] == ["", "skin", "", ""]
    assert materials[0].diffuse == (0.2, 0.3, 0.8)
    np.testing.assert_array_equal(materials[1].diffuse, load_texture(tmp_path / "skin.png"))
    assert materials[2].gloss == (2.0, 2.0, 2.0) and materials[3].specular == (1.0, 1.0, 1.0)
    counts = np.bincount(mesh.triangle_materials)
    assert counts.tolist() == [body.triangle_count, head.triangle_count] + [eye.triangle_count] * 2
    # The second eye is the first moved by 0.3 along x; z is the file's, negated.
    start = body.vertex_count + head.vertex_count
    first = mesh.positions[start:start + eye.vertex_count].astype(np.float64)
    second = mesh.positions[start + eye.vertex_count:].astype(np.float64)
    np.testing.assert_allclose(second - first, np.tile([0.3, 0.0, 0.0], (len(first), 1)),
                               atol=1e-6)
    np.testing.assert_allclose((first.min(axis=0) + first.max(axis=0)) / 2, [-0.15, 1.3, -0.37],
                               atol=1e-6)


@pytest.mark.parametrize("text, message", [
    ('vehicle.mesh = "a.obj"\n[[vehicle.parts]]\nmesh = "b.obj"\n',
     "vehicle.mesh: cannot be given with [[vehicle.parts]]"),
    ('[[vehicle.parts]]\noffset = [0, 0, 0]\n', "vehicle.parts[0].mesh: is required"),
    ('[[vehicle.parts]]\nmesh = "b.obj"\n[[vehicle.parts]]\nmesh = "c.obj"\noffset = [1, 2]\n',
     "vehicle.parts[1].offset: must be a list of 3 numbers"),
    ('[[vehicle.parts]]\nmesh = "b.obj"\nmesch = 1\n', "vehicle.parts[0].mesch: unknown key"),
    ('[[vehicle.parts]]\nmesh = "b.obj"\ntextures = { normal = [0, 0, 1] }\n',
     "vehicle.parts[0].textures.normal: must be an image file"),
    ('[vehicle.textures]\nspecular = [0.5, -1, 0]\n', "vehicle.textures.specular: must not be "
                                                      "negative"),
    ('[vehicle.textures]\ngloss = true\n', "vehicle.textures.gloss: must be a file path, "
                                           "[r, g, b] or a number"),
    ('[vehicle]\npivot = "middle"\n', "vehicle.pivot: must be one of 'origin', 'center'"),
    ('[vehicle]\nnormals = "flipped"\n', "vehicle.normals: must be one of 'file', 'smooth', "
                                         "'flat'"),
    ('[camera]\nframe = true\nposition = [0, 0, 0]\n', "camera.position: is placed by "
                                                       "camera.frame = true"),
    ('[camera]\nelevation = 90\n', "camera.elevation: must be in (-90, 90), got 90"),
    ('[camera]\nmargin = 0.95\n', "camera.margin: must be in [0, 0.9], got 0.95"),
])
def test_scene_keys_of_models_are_validated(tmp_path, text, message):
    (tmp_path / "scene.toml").write_text(text)
    with pytest.raises(SceneError) as caught:
        load_scene(tmp_path / "scene.toml")
    assert str(caught.value).startswith(f"{tmp_path / 'scene.toml'}: {message}")


def test_normals_from_the_file_or_recomputed(tmp_path):
    path = write_sphere(tmp_path / "inside_out.obj", inward_normals=True)
    scene = dataclasses.replace(Scene(), vehicle=Vehicle(mesh=path))
    outward = []
    for normals in ("file", "smooth", "flat"):
        mesh, _ = load_vehicle(dataclasses.replace(
            scene, vehicle=dataclasses.replace(scene.vehicle, normals=normals)), ())
        radial = mesh.positions / np.linalg.norm(mesh.positions, axis=1, keepdims=True)
        outward.append(np.sum(radial * mesh.normals, axis=1))
    assert (outward[0] < -0.99).all()  # the file's: inward
    assert (outward[1] > 0.99).all()  # smooth: outward, per position (the seam welded)
    flat, _ = load_vehicle(dataclasses.replace(
        scene, vehicle=dataclasses.replace(scene.vehicle, normals="flat")), ())
    assert flat.vertex_count == 3 * flat.triangle_count
    # Flat: each face's own normal, outward; the poles' degenerate triangles have none.
    corners = flat.positions.astype(np.float64).reshape(-1, 3, 3)
    area = np.linalg.norm(np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]),
                          axis=1)
    faces = outward[2].reshape(-1, 3)
    assert (faces[area > 1e-6] > 0.9).all() and (faces[area <= 1e-6] == 0).all()
    assert (area > 1e-6).sum() == 12 * 24 * 2 - 2 * 24


def test_a_bare_obj_gets_the_richest_mode_its_materials_give(tmp_path):
    scene, notes = scene_for_mesh(write_materials_model(tmp_path / "boxes"))
    assert (scene.shading.mode, scene.shading.normal_map, notes) == ("combined", True, {})
    assert scene.vehicle.pivot == "center" and scene.camera.frame
    scene, notes = scene_for_mesh(write_figure(tmp_path / "fig").with_name("head.obj"))
    assert (scene.shading.mode, scene.shading.normal_map) == ("combined", False)
    assert list(notes) == ["normal_map"] and "'skin'" in notes["normal_map"]
    scene, notes = scene_for_mesh(write_sphere(tmp_path / "plain.obj"))
    assert scene.shading.mode == "observed-area" and "no Kd or map_Kd" in notes["mode"]


def test_resolving_a_center_pivot_and_a_framed_camera(tmp_path):
    scene = resolve_scene(scene_for_mesh(write_materials_model(tmp_path))[0])
    assert scene.vehicle.pivot == pytest.approx((0.0, 0.0, 0.0), abs=1e-7)
    assert not scene.camera.frame and scene.camera.target == (0.0, 0.0, 0.0)
    assert resolve_scene(scene) == scene
    assert resolve_scene(load_scene()) == load_scene()


def test_a_parts_textures_win_over_the_vehicles(tmp_path):
    from tests.models import write_sphere

    write_sphere(tmp_path / "a.obj")
    (tmp_path / "scene.toml").write_text(
        '[vehicle.textures]\ndiffuse = [1.0, 1.0, 1.0]\n'
        '[[vehicle.parts]]\nmesh = "a.obj"\ntextures = { diffuse = [0.25, 0.5, 0.75] }\n'
        '[[vehicle.parts]]\nmesh = "a.obj"\noffset = [3, 0, 0]\n')
    _, (first, second) = load_vehicle(load_scene(tmp_path / "scene.toml"), ("diffuse",))
    assert first.diffuse == (0.25, 0.5, 0.75) and second.diffuse == (1.0, 1.0, 1.0)


def test_a_gray_bump_map_is_a_height_map_and_refused(tmp_path):
    model = write_materials_model(tmp_path)
    from PIL import Image

    Image.fromarray(np.full((4, 4), 128, np.uint8)).save(tmp_path / "tilted normal.png")
    with pytest.raises(MeshError, match=r"boxes.mtl:12: 'tilted normal.png' is a gray image, a "
                                        r"height map"):
        load_vehicle(mesh_scene(model), ALL)
