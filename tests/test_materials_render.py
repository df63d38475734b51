"""Pixels of per-material shading: each triangle shows its own material, an .mtl renders as the
scene naming the same maps, and materials that are alike render as one.

They drive the Renderer as the command line does: it reads the materials itself.
"""

import dataclasses
import math

import numpy as np
import pytest

from rastercli import load_scene
from rastercli.assets import resolve_scene, scene_for_mesh
from rastercli.pipeline import Renderer
from rastercli.scene import DATA_DIR, EMBEDDED_MESH, Textures, Vehicle, override
from tests.models import MATERIAL_COLOURS, write_materials_model

SMALL = (96, 72)


def renderer(scene):
    renderer = Renderer(scene)
    return renderer, renderer.mesh


def car_through_mtl(folder, names=("paint",), split=None):
    """The embedded vehicle with an .mtl naming its four maps, once per name; with `split`,
    faces from that line on use the second name."""
    folder.mkdir(parents=True, exist_ok=True)
    maps = "".join(f"{statement} {DATA_DIR / f'vehicle_{kind}.png'}\n"
                   for statement, kind in (("map_Kd", "diffuse"), ("map_Ks", "specular"),
                                           ("map_Ns", "gloss"), ("norm", "normal")))
    (folder / "car.mtl").write_text("".join(f"newmtl {name}\n{maps}\n" for name in names))
    lines = EMBEDDED_MESH.read_text().split("\n")
    if split is not None:
        faces = [i for i, line in enumerate(lines) if line.startswith("f ")]
        lines.insert(faces[len(faces) // 2], f"usemtl {names[1]}")
    (folder / "car.obj").write_text(f"mtllib car.mtl\nusemtl {names[0]}\n" + "\n".join(lines))
    return dataclasses.replace(override(load_scene(), size=SMALL),
                               vehicle=Vehicle(mesh=folder / "car.obj", textures=Textures()))


@pytest.mark.parametrize("t", [i * 2 * math.pi / 8 for i in range(8)])
def test_each_pixel_shows_the_material_of_its_triangle(tmp_path, t):
    scene = resolve_scene(override(scene_for_mesh(write_materials_model(tmp_path))[0],
                                   mode="diffuse", normal_map=False, size=SMALL))
    render, mesh = renderer(scene)
    frame = render.render_frame(t)
    covered = frame.triangle_ids >= 0
    material = mesh.triangle_materials[frame.triangle_ids[covered]]
    pixels = frame.image[covered].astype(int)
    lit = pixels.max(axis=1) > 0
    dominant = np.argmax(pixels, axis=1)
    expected = np.array([np.argmax(MATERIAL_COLOURS[n]) for n in ("red", "green", "blue")])
    assert (dominant[lit] == expected[material[lit]]).all()
    seen = np.bincount(material[lit], minlength=3)
    assert (seen > 0).sum() >= 2


def test_an_mtl_naming_the_four_maps_renders_as_the_scene_naming_them(tmp_path):
    scene = car_through_mtl(tmp_path)
    default = override(load_scene(), size=SMALL)
    for mode in ("combined", "diffuse", "specular", "observed-area"):
        mine, _ = renderer(override(scene, mode=mode))
        theirs = Renderer(override(default, mode=mode))
        np.testing.assert_array_equal(mine.render(0.5), theirs.render(0.5))


def test_two_materials_with_identical_maps_render_as_one(tmp_path):
    one = car_through_mtl(tmp_path / "one")
    two = car_through_mtl(tmp_path / "two", names=("front", "back"), split=True)
    render_two, mesh = renderer(two)
    assert set(np.unique(mesh.triangle_materials)) == {0, 1}
    np.testing.assert_array_equal(renderer(one)[0].render(1.0), render_two.render(1.0))


def test_parts_keep_their_own_materials(tmp_path):
    from tests.models import write_figure

    scene = resolve_scene(override(load_scene(write_figure(tmp_path)), mode="diffuse",
                                   size=SMALL))
    render, mesh = renderer(scene)
    frame = render.render_frame(0.0)
    covered = frame.triangle_ids >= 0
    material = mesh.triangle_materials[frame.triangle_ids[covered]]
    pixels = frame.image[covered].astype(int)
    lit = pixels.max(axis=1) > 8
    body = pixels[lit & (material == 0)]
    assert len(body) and (body[:, 2] > 2 * body[:, 0]).all()  # [0.2, 0.3, 0.8]
    head = pixels[lit & (material == 1)]
    assert len(head) and (head[:, 0] > head[:, 2]).all()  # skin.png, (220, 180, 140)
    eyes = pixels[(material >= 2)]
    assert len(eyes) and (eyes[:, 0] == eyes[:, 2]).all()  # gray, [0.05, 0.05, 0.05]
    assert eyes.mean() < head.mean() / 4



def test_a_material_without_a_normal_map_is_flat_beside_one_with(tmp_path):
    """Blue loses its (flat) normal map: with the normal map on, blue's pixels shade the
    unmapped normal exactly as with it off, and green keeps its tilted map."""
    path = write_materials_model(tmp_path)
    mtl = tmp_path / "boxes.mtl"
    mtl.write_text(mtl.read_text().replace("bump -bm 1 flat_normal.png\n", ""))
    scene = resolve_scene(override(scene_for_mesh(path)[0], mode="combined", normal_map=True,
                                   size=SMALL))
    on, mesh = renderer(scene)
    off, _ = renderer(override(scene, normal_map=False))
    assert on.maps[-1] == "normal"
    frame = on.render_frame(0.7)
    covered = frame.triangle_ids >= 0
    material = np.full(frame.triangle_ids.shape, -1)
    material[covered] = mesh.triangle_materials[frame.triangle_ids[covered]]
    image_off = off.render(0.7)
    blue, green = material == 2, material == 1
    assert blue.sum() > 100 and green.sum() > 100
    np.testing.assert_array_equal(frame.image[blue], image_off[blue])
    assert (frame.image[green] != image_off[green]).any()
