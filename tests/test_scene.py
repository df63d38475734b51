"""The scene loader: defaults, validation and its error messages."""

import dataclasses
import tomllib

import pytest

from rastercli import SceneError, load_scene
from rastercli.scene import (DEFAULT_SCENE_PATH, EMBEDDED_MESH, EMBEDDED_TEXTURES, Camera, Scene,
                             Shading, Textures, Vehicle, override)


def write(tmp_path, text, name="scene.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path, text):
    with pytest.raises(SceneError) as caught:
        load_scene(write(tmp_path, text))
    return str(caught.value)


def test_default_scene_is_the_handouts_final_result():
    scene = load_scene()
    assert (scene.render.width, scene.render.height) == (640, 480)
    assert scene.camera.position == (0.0, 0.0, 0.0) and scene.camera.look_at == (0.0, 0.0, 1.0)
    assert (scene.camera.fov, scene.camera.near, scene.camera.far) == (45.0, 0.1, 100.0)
    assert scene.vehicle.position == (0.0, 0.0, 50.0) and scene.vehicle.rotation_speed == 1.0
    assert scene.light.direction == (0.577, -0.577, 0.577) and scene.light.intensity == 7.0
    assert scene.shading == Shading(mode="combined", normal_map=True, shininess=25.0,
                                    ambient=(0.025, 0.025, 0.025))
    assert scene.vehicle.mesh == EMBEDDED_MESH and scene.vehicle.textures == EMBEDDED_TEXTURES
    assert scene.name == "default"


def test_default_toml_spells_out_exactly_the_dataclass_defaults():
    # One source of truth: the shipped default.toml repeats every default and nothing else.
    assert dataclasses.replace(load_scene(), source=None, name="scene") == Scene()
    document = tomllib.loads(DEFAULT_SCENE_PATH.read_text())
    for table in ("render", "camera", "vehicle", "light", "shading"):
        cls = type(getattr(Scene(), table))
        optional = {"target", "parts"}  # shown as comments: target follows the position
        assert set(document[table]) == {f.name for f in dataclasses.fields(cls)} - optional, table


def test_an_empty_file_is_the_default_scene_with_the_embedded_vehicle(tmp_path):
    scene = load_scene(write(tmp_path, ""))
    assert dataclasses.replace(scene, source=None, name="scene") == Scene()
    assert scene.name == "scene"


def test_paths_are_relative_to_the_scene_file(tmp_path):
    (tmp_path / "sub").mkdir()
    scene = load_scene(write(tmp_path / "sub", 'vehicle.mesh = "car.obj"\n'
                             '[vehicle.textures]\ndiffuse = "maps/d.png"\n'))
    assert scene.vehicle.mesh == tmp_path / "sub" / "car.obj"
    # Another mesh gets no embedded maps: only what the scene names.
    assert scene.vehicle.textures == Textures(diffuse=tmp_path / "sub" / "maps" / "d.png")


@pytest.mark.parametrize("text, message", [
    ("[camera]\nfov = 190\n", "scene.toml: camera.fov: must be in (0, 180), got 190"),
    ("[camera]\nfov = 0\n", "scene.toml: camera.fov: must be in (0, 180), got 0"),
    # tan(fov/2) > 0 but 1/tan overflows: the projection would hold inf.
    ("[camera]\nfov = 1.1125369292536007e-308\n",
     "scene.toml: camera.fov: is too small to project, got 1.1125369292536007e-308"),
    ("[camera]\nfov = 'wide'\n", "scene.toml: camera.fov: must be a number, got 'wide'"),
    ("[camera]\nnear = 0\n", "scene.toml: camera.near: must be > 0, got 0"),
    ("[camera]\nnear = 5.0\nfar = 5.0\n", "scene.toml: camera.far: must be > camera.near (5.0), got 5.0"),
    ("[camera]\nposition = [1, 2]\n", "scene.toml: camera.position: must be a list of 3 numbers, got [1, 2]"),
    ("[camera]\ntarget = [0, 0, 0]\n", "scene.toml: camera.target: must differ from camera.position"),
    ("[camera]\ntarget = [0, 7, 0]\n",
     "scene.toml: camera.target: must not be straight above or below camera.position"),
    ("[camera]\ntarget = [0, -7, 0]\n",
     "scene.toml: camera.target: must not be straight above or below camera.position"),
    ("[render]\nwidth = 0\n", "scene.toml: render.width: must be in 1…16384, got 0"),
    ("[render]\nheight = 20000\n", "scene.toml: render.height: must be in 1…16384, got 20000"),
    ("[render]\nwidth = 64.0\n", "scene.toml: render.width: must be an integer, got 64.0"),
    ("[render]\nwidth = true\n", "scene.toml: render.width: must be an integer, got true"),
    ("[render]\nbackground = [0, 0, 2]\n",
     "scene.toml: render.background: must have every channel in [0, 1], got [0, 0, 2]"),
    ("[render]\ncull = 'bak'\n",
     "scene.toml: render.cull: must be one of 'back', 'front', 'none', got 'bak' (did you mean 'back'?)"),
    ("[shading]\nmode = 'difuse'\n", "scene.toml: shading.mode: must be one of 'observed-area', "
     "'diffuse', 'specular', 'combined', 'depth', got 'difuse' (did you mean 'diffuse'?)"),
    ("[shading]\nnormal_map = 1\n", "scene.toml: shading.normal_map: must be true or false, got 1"),
    ("[shading]\nshininess = -1\n", "scene.toml: shading.shininess: must be ≥ 0, got -1"),
    ("[light]\ndirection = [0, 0, 0]\n", "scene.toml: light.direction: must not be the zero vector"),
    ("[light]\nintensity = -0.5\n", "scene.toml: light.intensity: must be ≥ 0, got -0.5"),
    ("[light]\nintensity = nan\n", "scene.toml: light.intensity: must be a finite number, got nan"),
    ("[vehicle]\nscale = 0\n", "scene.toml: vehicle.scale: must be > 0, got 0"),
    ("[vehicle]\nmesh = 3\n", "scene.toml: vehicle.mesh: must be a file path, got 3"),
    ("[vehicle]\nrotate = 'yes'\n", "scene.toml: vehicle.rotate: must be true or false, got 'yes'"),
    ("[camera]\nfvo = 19\n", "scene.toml: camera.fvo: unknown key (did you mean 'fov'?)"),
    ("[camra]\nfov = 19\n", "scene.toml: camra: unknown table (did you mean 'camera'?)"),
    ("[vehicle.textures]\ndifuse = 'a.png'\n",
     "scene.toml: vehicle.textures.difuse: unknown key (did you mean 'diffuse'?)"),
    ("camera = 3\n", "scene.toml: camera: must be a table, got 3"),
    ("version = 2\n", "scene.toml: version: must be 1, got 2"),
])
def test_bad_values_name_the_file_and_the_key(tmp_path, monkeypatch, text, message):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, text)
    with pytest.raises(SceneError) as caught:
        load_scene("scene.toml")
    assert str(caught.value) == message


def test_a_toml_syntax_error_gives_line_and_column(tmp_path):
    message = error_of(tmp_path, "[camera]\nfov = = 19\n")
    assert message.endswith("scene.toml: invalid TOML: Invalid value (at line 2, column 7)")


def test_a_missing_scene_file_is_a_scene_error(tmp_path):
    with pytest.raises(SceneError, match="nothing.toml: cannot read the scene: No such file"):
        load_scene(tmp_path / "nothing.toml")


def test_replace_validates_like_the_loader():
    camera = Camera()
    with pytest.raises(SceneError, match=r"camera.fov: must be in \(0, 180\), got 200"):
        dataclasses.replace(camera, fov=200)
    with pytest.raises(SceneError, match="vehicle.scale: must be > 0"):
        dataclasses.replace(Vehicle(), scale=-1)


def test_overrides_change_only_what_they_name():
    scene = load_scene()
    changed = override(scene, mode="depth", normal_map=False, rotate=False, size=(32, 24))
    assert changed.shading.mode == "depth" and not changed.shading.normal_map
    assert not changed.vehicle.rotate
    assert (changed.render.width, changed.render.height) == (32, 24)
    assert changed.camera == scene.camera and changed.light == scene.light
    assert override(scene) == scene


def test_yaw_follows_time_only_while_rotating():
    vehicle = Vehicle(yaw=0.5, rotation_speed=2.0)
    assert vehicle.yaw_at(1.5) == 0.5 + 3.0
    assert dataclasses.replace(vehicle, rotate=False).yaw_at(1.5) == 0.5


def test_scene_to_toml_writes_every_key_back_to_the_same_scene(tmp_path):
    from rastercli.assets import resolve_scene
    from rastercli.scene import scene_to_toml
    from tests.models import write_figure

    original = resolve_scene(load_scene(write_figure(tmp_path / "models")))
    (tmp_path / "elsewhere").mkdir()
    path = tmp_path / "elsewhere" / "scene.toml"
    path.write_text(scene_to_toml(original, path.parent, "a header\nof two lines"))
    assert path.read_text().startswith("# a header\n# of two lines\nversion = 1\n")
    again = load_scene(path)

    def normalized(scene):
        parts = tuple(dataclasses.replace(p, mesh=p.mesh.resolve()) for p in scene.vehicle.parts)
        return dataclasses.replace(scene, vehicle=dataclasses.replace(scene.vehicle, parts=parts),
                                   source=None, name="scene")

    assert normalized(again) == normalized(original)
    assert len(again.vehicle.parts) == 4 and again.vehicle.parts[2].textures.gloss == (2.0,) * 3
