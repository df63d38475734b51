"""The example models of scenes/models/ are what scenes/models/make_models.py writes, and each
loads as the scene `rastercli render` makes of it."""


import pytest

from rastercli import load_scene
from rastercli.assets import load_vehicle, resolve_scene, scene_for_mesh
from rastercli.pipeline import maps_needed
from tests.helpers import REPO, load_module

MODELS = REPO / "scenes" / "models"


def make_models():
    return load_module(MODELS / "make_models.py", "make_models")


def test_committed_models_are_what_the_generator_writes(tmp_path):
    make_models().write_all(tmp_path)
    written = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.is_file())
    committed = sorted(p.relative_to(MODELS) for p in MODELS.rglob("*")
                       if p.is_file() and p.name != "make_models.py" and "__pycache__" not in
                       p.parts)
    assert written == committed
    for relative in written:
        if relative.suffix in (".obj", ".mtl", ".toml"):
            assert (tmp_path / relative).read_bytes() == (MODELS / relative).read_bytes(), relative


@pytest.mark.parametrize("model", ["boxes/boxes.obj", "speck/speck.obj", "figure/figure.toml",
                                   "inside_out/smooth.toml"])
def test_every_example_loads_framed_with_what_its_mode_needs(model):
    path = MODELS / model
    scene = scene_for_mesh(path)[0] if path.suffix == ".obj" else load_scene(path)
    scene = resolve_scene(scene)
    assert not scene.camera.frame and not isinstance(scene.vehicle.pivot, str)
    mesh, materials = load_vehicle(scene, maps_needed(scene))
    assert len(materials) == int(mesh.triangle_materials.max()) + 1
