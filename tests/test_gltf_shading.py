"""A glTF model shaded, against the independent reference renderer and OpenGL (render spec, "glTF
2.0, STL and PLY, as read"): scenes/formats/make_formats.py's two normal-mapped boxes, the first
with the file's TANGENT (one face mirrored, w = -1), the second with the spec's own tangents.

rastercli renders the .glb itself: its reader, its material (roughness 0.5, not metallic: albedo 1,
ks 0.04, exponent (2/α² - 2)/4), the normal texture turned y-down and the given tangents. The
reference reads the same boxes written as OBJ with its own reader, the normal texture turned by
the test, and the tangents as the test wrote them into the file; OpenGL gets the geometry
rastercli's reader decoded (tested against OBJ in test_formats.py) and the same files. Both are
held to their bars of the default scene (tests/bars.py: REFERENCE, GL_DEFAULT).

The same for what the materials add, each against the reference given the glTF values (its own
reading of the spec's Materials): doubleSided, MASK, vertex colours, and emission, a roughness
per texel, the normal texture's scale and a coloured metal, these four also by an exact
property (an emitting black box, each texel's roughness alone, scale 0, a white metal)."""

import dataclasses

import numpy as np
import pytest
from PIL import Image

from rastercli import Renderer, load_scene
from rastercli.assets import load_vehicle
from tests.bars import GL_DEFAULT, REFERENCE
from tests.helpers import REPO, load_module, require_gl
from tests.reference_renderer import load_obj_reference, phong_exponent, render_reference_buffers

SHININESS = 12.5  # the gloss 7.5 / 12.5 = 0.6 is 153/255, a byte as OpenGL's texture holds it
VIEWS = {"front": ((-1.2, 1.6, -2.2), 0.0), "turned": ((1.9, 1.4, -1.9), 1.9),
         # double_sided.glb: into the half cylinders (their backs), and onto them (fronts)
         "inside": ((0.0, 0.9, 2.6), 0.0), "outside": ((2.2, 0.8, -1.8), 0.0),
         # mask.glb: the holed box in front of the solid one
         "masked": ((-0.6, 0.7, -2.4), 0.5),
         # colored.ply and colored.glb: three faces of the box
         "colored": ((1.3, 1.1, -1.6), 0.3),
         # rough.glb: the light's mirror image on the top face
         "highlight": ((1.3, 1.5, 1.4), 0.2)}


@pytest.fixture(scope="module")
def boxes(tmp_path_factory):
    folder = tmp_path_factory.mktemp("gltf")
    formats = load_module(REPO / "scenes" / "formats" / "make_formats.py", "make_formats")
    formats.write_normal_mapped(folder)
    return folder, formats


def scene_of(folder, mesh, mode, view, normal="", target=(0.5, 0.0, 0.0)):
    camera, yaw = VIEWS[view]
    textures = (f'[vehicle.textures]\nnormal = "{normal}"\ndiffuse = [1.0, 1.0, 1.0]\n'
                f'specular = [0.04, 0.04, 0.04]\ngloss = [{float(phong_exponent(0.5)) / SHININESS!r}, '
                f'0.0, 0.0]\n' if normal else "")
    path = folder / f"{mesh.replace('.', '_')}-{mode}-{view}.toml"
    path.write_text(
        f'[render]\nwidth = 240\nheight = 180\n'
        f'[camera]\nposition = [{camera[0]}, {camera[1]}, {camera[2]}]\n'
        f'target = [{target[0]}, {target[1]}, {target[2]}]\nfov = 40.0\n'
        f'[vehicle]\nmesh = "{mesh}"\nposition = [0.0, 0.0, 0.0]\nyaw = {yaw}\nrotate = false\n'
        f'[shading]\nmode = "{mode}"\nnormal_map = true\nshininess = {SHININESS}\n' + textures)
    return load_scene(path)


def reference_mesh(folder, formats):
    """The OBJ's boxes as the reference reads them, with the first box's tangents as the file
    gives them: its 24 vertices come first, in the file's order (each is a distinct v/vt/vn)."""
    mesh = load_obj_reference(folder / "normal_mapped.obj")
    given = formats.given_tangents()
    mesh["tangents"][:24] = given[:, :3] * (1.0, 1.0, -1.0)  # to left-handed, as positions
    mesh["handedness"][:24] = given[:, 3]
    return mesh


def with_maps(scene, **maps):
    """The scene with these [vehicle.textures] (constants or paths)."""
    textures = dataclasses.replace(scene.vehicle.textures, **maps)
    return dataclasses.replace(scene, vehicle=dataclasses.replace(scene.vehicle,
                                                                  textures=textures))


def reference_frame(scene, mesh, double_sided=None, alpha_test=None, **material):
    """The reference's frame of the scene and mesh; material: its glTF options (emissive, ...)."""
    c, s = scene.camera, scene
    return render_reference_buffers(
        None, mesh=mesh, width=s.render.width, height=s.render.height, camera_position=c.position,
        camera_target=c.target, fov_deg=c.fov, near=c.near, far=c.far,
        vehicle_position=s.vehicle.position, yaw=s.vehicle.yaw, rotate=False,
        light_direction=s.light.direction, light_intensity=s.light.intensity,
        mode=s.shading.mode, normal_map=True, shininess=s.shading.shininess,
        ambient=s.shading.ambient, background=s.render.background, double_sided=double_sided,
        alpha_test=alpha_test, msaa=s.render.msaa, texture_filter=s.render.filter,
        **{kind: getattr(s.vehicle.textures, kind)
           for kind in ("diffuse", "normal", "specular", "gloss")}, **material)["image"]


MODES = ["observed-area", "diffuse", "combined"]


@pytest.mark.parametrize("view", ["front", "turned"])
@pytest.mark.parametrize("mode", MODES)
def test_the_gltf_agrees_with_the_reference(boxes, mode, view):
    folder, formats = boxes
    ours = Renderer(scene_of(folder, "normal_mapped.glb", mode, view)).render(0.0)
    reference = reference_frame(
        scene_of(folder, "normal_mapped.obj", mode, view, "normal_mapped_y_down.png"),
        reference_mesh(folder, formats))
    assert (ours != reference).any(axis=2).mean() < 0.5  # the boxes are in view
    REFERENCE.check(reference, ours)


def test_the_given_tangents_are_what_is_drawn(boxes):
    """The file's w = -1 face is drawn mirrored: with the spec's tangents instead (the same
    boxes from the OBJ) that face, and only it, differs."""
    folder, formats = boxes
    gltf = scene_of(folder, "normal_mapped.glb", "observed-area", "front")
    ours = Renderer(gltf).render_frame(0.0)
    computed = Renderer(scene_of(folder, "normal_mapped.obj", "observed-area", "front",
                                 "normal_mapped_y_down.png")).render(0.0)
    differ = (ours.image != computed).any(axis=2)
    top_face = np.isin(ours.triangle_ids, [4, 5])  # face 2 of the first box: triangles 4, 5
    assert differ.sum() > 200 and not (differ & ~top_face).any()


@pytest.fixture(scope="module")
def gl():
    from tests import gl_oracle

    require_gl("the OpenGL cross-check of glTF")
    made = []

    def render(scene, mesh):
        renderer = gl_oracle.GLRenderer(scene, mesh=mesh)
        made.append(renderer)
        return renderer.render(0.0)

    yield render
    for renderer in made:
        renderer.release()


@pytest.mark.parametrize("view", ["front", "turned"])
@pytest.mark.parametrize("mode", MODES)
def test_the_gltf_agrees_with_opengl(boxes, gl, mode, view):
    folder, _ = boxes
    gltf = scene_of(folder, "normal_mapped.glb", mode, view)
    ours = Renderer(gltf).render(0.0)
    decoded, _ = load_vehicle(gltf, ("normal",))  # with the file's tangents
    theirs = gl(scene_of(folder, "normal_mapped.obj", mode, view, "normal_mapped_y_down.png"),
                decoded)
    GL_DEFAULT.check(theirs, ours)


@pytest.fixture(scope="module")
def sheets(boxes):
    folder, formats = boxes
    formats.write_double_sided(folder)
    return folder


@pytest.mark.parametrize("view", ["inside", "outside"])
@pytest.mark.parametrize("mode", MODES)
def test_double_sided_agrees_with_the_reference(sheets, mode, view):
    """The left half cylinder is doubleSided: from inside, its back faces are drawn with the
    normal flipped (and the other's are culled); from outside, both are drawn as they are."""
    centre = (0.0, 0.0, -0.2)
    ours = Renderer(scene_of(sheets, "double_sided.glb", mode, view, target=centre)).render(0.0)
    obj = scene_of(sheets, "double_sided.obj", mode, view, "double_sided_y_down.png", centre)
    mesh = load_obj_reference(sheets / "double_sided.obj")
    two = np.arange(len(mesh["triangles"])) < len(mesh["triangles"]) // 2  # the first sheet
    REFERENCE.check(reference_frame(obj, mesh, double_sided=two), ours)
    if view == "inside":  # what doubleSided changes is in view
        single = reference_frame(obj, mesh)
        assert (single != ours).any(axis=2).sum() > 1000


@pytest.fixture(scope="module")
def masked(boxes):
    folder, formats = boxes
    formats.write_mask(folder)
    return folder


# (The reference's depth mode takes its z range from pixel centres, rastercli's from every
# multisample: depth with msaa is not a case of the reference, with or without MASK.)
@pytest.mark.parametrize("mode, msaa", [("observed-area", 1), ("observed-area", 4), ("depth", 1)])
def test_mask_agrees_with_the_reference(masked, mode, msaa):
    """MASK is coverage: where the holed box's alpha is below 0.5 its samples are not covered,
    and the solid box behind it shows through."""
    def scene(mesh):
        return dataclasses.replace(
            s := scene_of(masked, mesh, mode, "masked", target=(0.1, 0.1, 0.4)),
            render=dataclasses.replace(s.render, msaa=msaa))

    ours = Renderer(scene("mask.glb")).render_frame(0.0)
    mesh = load_obj_reference(masked / "mask.obj")
    holed = np.arange(len(mesh["triangles"])) < 12  # the first box
    alpha = np.asarray(Image.open(masked / "mask_alpha.png"), np.float64) / 255.0
    reference = reference_frame(scene("mask.obj"), mesh, alpha_test=(holed, alpha, 0.5))
    REFERENCE.check(reference, ours.image)
    through = ours.triangle_ids if msaa == 1 else ours.triangle_ids[..., 0]
    behind = (through >= 12).sum()
    opaque = Renderer(scene("mask.obj")).render_frame(0.0).triangle_ids
    opaque = opaque if msaa == 1 else opaque[..., 0]
    assert behind > (opaque >= 12).sum() + 500  # the holes show the solid box


@pytest.fixture(scope="module")
def colored(boxes):
    folder, formats = boxes
    formats.write_colored(folder)
    return folder, formats.vertex_colors()


@pytest.mark.parametrize("mode", ["diffuse", "combined"])
@pytest.mark.parametrize("model", ["colored.ply", "colored.glb"])
def test_vertex_colours_agree_with_the_reference(colored, model, mode):
    """The vertex colours tint the albedo (PLY's red green blue, glTF's COLOR_0; the PLY has no
    material, so its albedo is the colours alone), perspective-correct."""
    folder, colors = colored
    target = (0.0, 0.0, 0.0)
    ours = Renderer(scene_of(folder, model, mode, "colored", target=target)).render(0.0)
    mesh = load_obj_reference(folder / "colored.obj")
    mesh["colors"] = colors / 255.0
    ks, gloss = ((0.04, 0.04, 0.04), (float(phong_exponent(1.0)) / SHININESS, 0.0, 0.0)) \
        if model.endswith(".glb") else ((0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    scene = scene_of(folder, "colored.obj", mode, "colored", target=target)
    scene = dataclasses.replace(scene, vehicle=dataclasses.replace(
        scene.vehicle, textures=dataclasses.replace(
            scene.vehicle.textures, diffuse=(1.0, 1.0, 1.0), specular=ks, gloss=gloss)))
    REFERENCE.check(reference_frame(scene, mesh), ours)
    plain = reference_frame(scene, load_obj_reference(folder / "colored.obj"))
    assert (plain != ours).any(axis=2).sum() > 2000  # the colours are in the picture


def test_the_course_compat_draws_a_gltf_with_its_own_per_face_tangents(boxes):
    """--compat course computes every tangent per face, as the course did: a file's TANGENT
    and vertex colours follow the unwelded mesh (the file's tangents dropped), so the .glb
    draws as its OBJ does."""
    folder, _ = boxes

    def course(scene):
        return dataclasses.replace(scene, render=dataclasses.replace(scene.render,
                                                                     compat="course"))

    ours = Renderer(course(scene_of(folder, "normal_mapped.glb", "observed-area",
                                    "front"))).render(0.0)
    obj = Renderer(course(scene_of(folder, "normal_mapped.obj", "observed-area", "front",
                                   "normal_mapped_y_down.png"))).render(0.0)
    np.testing.assert_array_equal(ours, obj)


@pytest.fixture(scope="module")
def glowing(boxes):
    folder, formats = boxes
    formats.write_emissive(folder)
    return folder, formats


@pytest.mark.parametrize("mode", ["diffuse", "combined"])
def test_emission_agrees_with_the_reference(glowing, mode):
    """Combined mode adds emissiveFactor · emissiveTexture · emissiveStrength before MaxToOne
    (strength 2.5: MaxToOne at work on the bright texels); the other modes do not emit."""
    folder, formats = glowing
    target = (0.0, 0.0, 0.0)
    ours = Renderer(scene_of(folder, "emissive.glb", mode, "colored", target=target)).render(0.0)
    scene = with_maps(scene_of(folder, "emissive.obj", mode, "colored", target=target),
                      diffuse=(0.3, 0.5, 0.7), specular=(0.04, 0.04, 0.04),
                      gloss=(float(phong_exponent(0.5)) / SHININESS, 0.0, 0.0))
    mesh = load_obj_reference(folder / "emissive.obj")
    REFERENCE.check(reference_frame(scene, mesh, emissive=folder / "emissive.png",
                                    emissive_factor=formats.EMISSIVE_FACTOR,
                                    emissive_strength=formats.EMISSIVE_STRENGTH), ours)
    if mode == "combined":  # the emission is in the picture
        assert (reference_frame(scene, mesh) != ours).any(axis=2).sum() > 2000


def test_a_black_box_that_emits_is_its_emission_after_max_to_one(glowing):
    """No diffuse, no specular colour: each pixel of the box is emissiveFactor ·
    emissiveStrength + ambient, after MaxToOne, to the byte."""
    folder, formats = glowing
    scene = scene_of(folder, "emissive_black.glb", "combined", "colored", target=(0.0, 0.0, 0.0))
    frame = Renderer(scene).render_frame(0.0)
    *factor, strength = formats.BLACK_EMISSION
    colour = np.asarray(factor) * strength + np.asarray(scene.shading.ambient)
    colour = colour / colour.max() if colour.max() > 1.0 else colour
    covered = frame.triangle_ids >= 0
    assert covered.sum() > 2000
    assert (frame.image[covered] == np.rint(colour * 255.0)).all()


@pytest.fixture(scope="module")
def rough(boxes):
    folder, formats = boxes
    formats.write_rough(folder)
    return folder, formats


def rough_scene(folder, mesh, mode, filter_mode="nearest"):
    scene = scene_of(folder, mesh, mode, "highlight", target=(0.0, 0.0, 0.0))
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render,
                                                                 filter=filter_mode))


@pytest.mark.parametrize("filter_mode", ["nearest", "bilinear"])
@pytest.mark.parametrize("mode", ["specular", "combined"])
def test_a_roughness_per_texel_agrees_with_the_reference(rough, mode, filter_mode):
    """The Phong exponent per texel: the metallicRoughnessTexture's green filtered as every map
    is (bilinear: between texels of different roughness), then (2/α² - 2)/4 with
    α = max(roughness, 0.05)²."""
    folder, _ = rough
    ours = Renderer(rough_scene(folder, "rough.glb", mode, filter_mode)).render(0.0)
    scene = with_maps(rough_scene(folder, "rough.obj", mode, filter_mode), diffuse=(0.2, 0.4, 0.8))
    REFERENCE.check(reference_frame(scene, load_obj_reference(folder / "rough.obj"),
                                    metallic_roughness=folder / "rough.png"), ours)


def test_each_roughness_texel_draws_as_that_roughness_would_alone(rough):
    """Nearest: every pixel is, to the byte, the pixel of the same material with the constant
    roughness of its texel, and each of the texture's roughnesses is in the picture."""
    folder, formats = rough
    scene = rough_scene(folder, "rough.glb", "specular")
    mesh, (material,) = load_vehicle(scene, ("specular", "gloss"))
    ours = Renderer(scene, mesh, [material]).render(0.0)
    matches = np.stack([
        (Renderer(scene, mesh, [dataclasses.replace(
            material, metallic_roughness=(0.0, level / 255.0, 0.0))]).render(0.0) == ours)
        .all(axis=2) for level in formats.ROUGHNESS_LEVELS])
    assert matches.any(axis=0).all()
    only = matches & (matches.sum(axis=0) == 1)
    assert (only.sum(axis=(1, 2)) > 100).all(), only.sum(axis=(1, 2))


@pytest.fixture(scope="module")
def scaled(boxes):
    folder, formats = boxes
    formats.write_normal_scaled(folder)
    return folder, formats


@pytest.mark.parametrize("mode", MODES)
def test_the_normal_scale_agrees_with_the_reference(scaled, mode):
    """The normal texture's scale multiplies s.x and s.y before the tangent frame, so the map's
    bumps are flatter (scale 0.4)."""
    folder, formats = scaled
    centre = (0.0, 0.0, 0.0)
    ours = Renderer(scene_of(folder, "normal_scaled.glb", mode, "front", target=centre)).render(0.0)
    obj = scene_of(folder, "normal_scaled.obj", mode, "front", "normal_scaled_y_down.png", centre)
    mesh = load_obj_reference(folder / "normal_scaled.obj")
    REFERENCE.check(reference_frame(obj, mesh, normal_scale=formats.NORMAL_SCALE), ours)
    assert (reference_frame(obj, mesh) != ours).any(axis=2).sum() > 1000  # scale 1 is not it


def test_a_normal_scale_of_zero_draws_the_unmapped_normal(scaled):
    """s = (0, 0, s.z) with s.z > 0: the interpolated normal, to the byte."""
    folder, _ = scaled
    scene = scene_of(folder, "normal_scaled.glb", "combined", "front", target=(0.0, 0.0, 0.0))
    mesh, (material,) = load_vehicle(scene, ("diffuse", "specular", "gloss", "normal"))
    flat = Renderer(scene, mesh, [dataclasses.replace(material, normal=None)]).render(0.0)
    zero = Renderer(scene, mesh, [dataclasses.replace(material, normal_scale=0.0)]).render(0.0)
    np.testing.assert_array_equal(zero, flat)
    assert (Renderer(scene, mesh, [material]).render(0.0) != flat).any(axis=2).sum() > 1000


@pytest.fixture(scope="module")
def metal(boxes):
    folder, formats = boxes
    formats.write_metal_colored(folder)
    return folder, formats


@pytest.mark.parametrize("mode", ["specular", "combined"])
def test_vertex_colours_tint_a_metals_specular_colour_as_the_reference(metal, mode):
    """base = baseColorFactor · COLOR_0 in ks = mix(0.04, base, metallic) too (metallic 0.7),
    as in the albedo (1 - metallic)·base."""
    folder, formats = metal
    target = (0.0, 0.0, 0.0)
    ours = Renderer(scene_of(folder, "metal_colored.glb", mode, "highlight",
                             target=target)).render(0.0)
    scene = with_maps(scene_of(folder, "metal_colored.obj", mode, "highlight", target=target),
                      diffuse=formats.METAL_BASE)
    mesh = load_obj_reference(folder / "metal_colored.obj")
    mesh["colors"] = formats.vertex_colors() / 255.0
    metallic_roughness = (0.0, formats.METAL_ROUGHNESS, formats.METAL_METALLIC)
    REFERENCE.check(reference_frame(scene, mesh, metallic_roughness=metallic_roughness), ours)
    plain = reference_frame(scene, load_obj_reference(folder / "metal_colored.obj"),
                            metallic_roughness=metallic_roughness)
    assert (plain != ours).any(axis=2).sum() > 2000  # the colours are in the picture


def test_a_white_metal_has_its_vertex_colour_as_its_specular_colour(metal):
    """Metallic 1, base white, one colour at every vertex: ks is that colour, to the byte."""
    folder, _ = metal
    scene = scene_of(folder, "metal_colored.glb", "specular", "highlight", target=(0.0, 0.0, 0.0))
    mesh, (material,) = load_vehicle(scene, ("specular", "gloss"))
    colour = (1.0, 0.5, 0.0)
    white = dataclasses.replace(material, specular=(1.0, 1.0, 1.0),
                                metallic_roughness=(0.0, 0.35, 1.0))
    coloured = dataclasses.replace(mesh, colors=np.tile(np.float32((*colour, 1.0)),
                                                        (mesh.vertex_count, 1)))
    tinted = Renderer(scene, coloured, [white]).render(0.0)
    plain = Renderer(scene, dataclasses.replace(mesh, colors=None),
                     [dataclasses.replace(white, specular=colour)]).render(0.0)
    np.testing.assert_array_equal(tinted, plain)
    assert (tinted[..., 0] > 100).sum() > 100  # the highlight is in the picture


@pytest.fixture(scope="module")
def blended(boxes):
    folder, formats = boxes
    formats.write_blend(folder)
    return folder


def blend_scene(folder, mesh, mode, **render):
    scene = scene_of(folder, mesh, mode, "masked", target=(0.1, 0.1, 0.0))
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, **render))


@pytest.mark.parametrize("msaa", [1, 4])
def test_blend_agrees_with_the_reference(blended, msaa):
    """BLEND: the glass box (alpha 0.5) and the lace box behind it (the texture's alpha) are
    laid over the opaque box and the background, farthest first, per sample."""
    ours = Renderer(blend_scene(blended, "blend.glb", "observed-area", msaa=msaa)).render(0.0)
    mesh = load_obj_reference(blended / "blend.obj")
    index = np.arange(len(mesh["triangles"]))
    alpha = np.asarray(Image.open(blended / "blend_alpha.png"), np.float64) / 255.0
    reference = reference_frame(blend_scene(blended, "blend.obj", "observed-area", msaa=msaa),
                                mesh, blend=[(index < 12, 0.5), ((index >= 12) & (index < 24),
                                                                 alpha)])
    REFERENCE.check(reference, ours)
    opaque = reference_frame(blend_scene(blended, "blend.obj", "observed-area", msaa=msaa), mesh)
    assert (opaque != ours).any(axis=2).sum() > 10000  # the blending is in the picture


def test_a_blended_frame_after_others_is_a_fresh_renderers(blended):
    """The opaque and the blended triangles keep their per-triangle arrays apart from frame to
    frame: a turning scene's frame after others is the one a new Renderer draws."""
    scene = blend_scene(blended, "blend.glb", "diffuse", msaa=4)
    scene = dataclasses.replace(scene, vehicle=dataclasses.replace(scene.vehicle, rotate=True))
    renderer = Renderer(scene)
    for t in (0.0, 0.7, 1.9):
        renderer.render(t)
    assert ("screen", "blended", "edges") in renderer._kept._arrays
    for t in (0.3, 1.2):
        np.testing.assert_array_equal(renderer.render(t), Renderer(scene).render(t))


@pytest.mark.parametrize("render", [{}, {"msaa": 4}, {"samples": 4}, {"samples": 16}])
def test_mtl_opacity_draws_as_the_gltf_blend(blended, render):
    """MTL d 0.5 and map_d are the glTF's BLEND alphas: the same pixels in diffuse mode, where
    the two files' materials agree, with multisampling and supersampling too."""
    ours = Renderer(blend_scene(blended, "blend.glb", "diffuse", **render)).render(0.0)
    obj = Renderer(blend_scene(blended, "blend.obj", "diffuse", **render)).render(0.0)
    np.testing.assert_array_equal(ours, obj)


def test_blended_triangles_at_one_depth_are_laid_in_mesh_order(tmp_path):
    """Two coplanar quads of alpha 0.5: the later one in the file is laid last, over the other,
    c = ½·c₂ + ½·(½·c₁ + ½·background), to floating-point rounding; swapped, the other way."""
    quad = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    kd = {"red": (0.9, 0.1, 0.1), "blue": (0.1, 0.2, 0.9)}

    def frame(names, alpha):
        lines = ["mtllib quads.mtl"] + [f"v {x} {y} {z}" for x, y, z in quad] + ["vn 0 0 1"]
        for name in names:
            lines += [f"usemtl {name}", "f 1//1 2//1 3//1", "f 1//1 3//1 4//1"]
        (tmp_path / "quads.obj").write_text("\n".join(lines) + "\n")
        (tmp_path / "quads.mtl").write_text("".join(
            f"newmtl {name}\nKd {' '.join(map(str, c))}\nd {alpha}\n" for name, c in kd.items()))
        (tmp_path / "quads.toml").write_text(
            '[render]\nwidth = 32\nheight = 32\nbackground = [0.3, 0.6, 0.1]\ncull = "none"\n'
            '[camera]\nposition = [0.0, 0.0, -3.0]\ntarget = [0.0, 0.0, 0.0]\nfov = 20.0\n'
            '[light]\ndirection = [0.0, 0.0, 1.0]\n'
            '[vehicle]\nmesh = "quads.obj"\nposition = [0.0, 0.0, 0.0]\nrotate = false\n'
            '[shading]\nmode = "diffuse"\nnormal_map = false\n')
        return Renderer(load_scene(tmp_path / "quads.toml")).render_frame(0.0, float_color=True)

    red = frame(["red"], 1.0).color[16, 16]
    blue = frame(["blue"], 1.0).color[16, 16]
    background = np.array([0.3, 0.6, 0.1])
    blue_on_top = frame(["red", "blue"], 0.5)
    red_on_top = frame(["blue", "red"], 0.5)
    np.testing.assert_allclose(blue_on_top.color[16, 16],
                               0.5 * blue + 0.5 * (0.5 * red + 0.5 * background), atol=1e-12)
    np.testing.assert_allclose(red_on_top.color[16, 16],
                               0.5 * red + 0.5 * (0.5 * blue + 0.5 * background), atol=1e-12)
    assert (blue_on_top.image[16, 16] != red_on_top.image[16, 16]).any()
    # The whole quad is covered, each pixel the same colour as its centre's.
    assert (blue_on_top.image == blue_on_top.image[16, 16]).all(axis=2).sum() > 400


def test_a_transparent_background_accumulates_the_alpha(blended):
    """With a transparent background a blended triangle over nothing gives its alpha, and its
    colour straight (not premultiplied); over the opaque box, alpha 1."""
    scene = blend_scene(blended, "blend.glb", "observed-area", transparent=True)
    frame = Renderer(scene).render_frame(0.0)
    glass = frame.image[frame.triangle_ids < 0]
    glass = glass[glass[:, 3] > 0]
    assert len(glass) > 2000
    assert (glass[:, 3] == 128).sum() > 1000  # the glass alone: 0.5
    assert (frame.image[frame.triangle_ids >= 0][:, 3] == 255).all()


@pytest.mark.parametrize("alpha_mode", ["BLEND", "MASK"])
def test_the_vertex_colours_alpha_is_the_materials_too(boxes, alpha_mode):
    """alpha is base.a, COLOR_0's alpha included: a box whose vertex colours have alpha 0.4
    draws as the same box with baseColorFactor alpha 0.4 (BLEND), and is cut away whole below
    MASK's cutoff 0.5."""
    folder, formats = boxes
    p, n, uv, t = formats.box((0.4, 0.4, 0.4))

    def write(name, factor_alpha, vertex_alpha):
        b = formats.Builder()
        material = b.material(name="m", alphaMode=alpha_mode, pbrMetallicRoughness={
            "baseColorFactor": [0.9, 0.3, 0.2, factor_alpha], "metallicFactor": 0.0})
        colors = np.tile([1.0, 1.0, 1.0, vertex_alpha], (len(p), 1))
        b.node(mesh=b.mesh([{"attributes": {
            "POSITION": b.accessor(p), "NORMAL": b.accessor(n), "COLOR_0": b.accessor(colors)},
            "indices": b.accessor(t.reshape(-1), formats.USHORT), "material": material}]))
        return b.write(folder / f"{name}-{alpha_mode}.glb").name

    def image(mesh):
        return Renderer(scene_of(folder, mesh, "diffuse", "colored",
                                 target=(0.0, 0.0, 0.0))).render_frame(0.0)

    by_vertex = image(write("vertex-alpha", 1.0, 0.4))
    by_factor = image(write("factor-alpha", 0.4, 1.0))
    opaque = image(write("opaque-alpha", 1.0, 1.0))
    if alpha_mode == "BLEND":
        np.testing.assert_array_equal(by_vertex.image, by_factor.image)
        assert (by_vertex.image != opaque.image).any(axis=2).sum() > 5000
    else:
        assert (by_vertex.triangle_ids >= 0).sum() == 0 < (opaque.triangle_ids >= 0).sum()
