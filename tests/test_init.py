"""`rastercli init`: a folder to edit, that never loses the user's own files."""

import dataclasses


from rastercli.assets import resolve_scene, scene_for_mesh
from rastercli.scene import DATA_DIR, load_scene
from tests.models import write_offset_box

TEMPLATE = ["scene.toml", "vehicle.obj", "vehicle_diffuse.png", "vehicle_gloss.png",
            "vehicle_normal.png", "vehicle_specular.png"]


def contents(folder):
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def test_force_never_overwrites_the_users_own_vehicle_files(run, tmp_path):
    (tmp_path / "vehicle.obj").write_text("v 0 0 0\n# my own model\n")
    (tmp_path / "vehicle_diffuse.png").write_bytes(b"my own picture")
    before = contents(tmp_path)
    result = run("init", ".", "--force")
    assert result.exit_code == 1
    assert result.output.count("\n") == 1
    assert "vehicle.obj" in result.output and "vehicle_diffuse.png" in result.output
    assert contents(tmp_path) == before


def test_the_refusal_lists_every_file_it_would_replace(run, tmp_path):
    (tmp_path / "scene.toml").write_text("# mine\n")
    (tmp_path / "vehicle_gloss.png").write_bytes(b"mine")
    (tmp_path / "vehicle_normal.png").write_bytes(b"mine too")
    before = contents(tmp_path)
    result = run("init", ".")
    assert result.exit_code == 1
    assert result.output.count("\n") == 1
    for name in ("scene.toml", "vehicle_gloss.png", "vehicle_normal.png"):
        assert name in result.output
    assert contents(tmp_path) == before


def test_force_replaces_the_scene_and_keeps_template_copies(run, tmp_path):
    assert run("init", "start").exit_code == 0
    (tmp_path / "start" / "scene.toml").write_text("# edited\n")
    result = run("init", "start", "--force")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "start" / "scene.toml").read_bytes() == \
        (DATA_DIR / "default.toml").read_bytes()
    assert sorted(contents(tmp_path / "start")) == TEMPLATE


def test_nothing_is_written_when_one_file_cannot_be(run, tmp_path):
    (tmp_path / "start").mkdir()
    (tmp_path / "start" / "vehicle_specular.png").mkdir()  # a folder where a file would go
    result = run("init", "start", "--force")
    assert result.exit_code == 1
    assert result.output.count("\n") == 1 and "vehicle_specular.png" in result.output
    assert [p.name for p in (tmp_path / "start").iterdir()] == ["vehicle_specular.png"]


def test_help_says_what_force_may_overwrite(run):
    result = run("init", "--help")
    assert "--force" in result.output and "scene.toml" in result.output
    assert "never" in result.output


def test_init_mesh_references_the_users_files_and_writes_every_decision(run, tmp_path):
    model = write_offset_box(tmp_path / "models" / "box.obj")
    before = contents(model.parent)
    result = run("init", "work", "--mesh", model)
    assert result.exit_code == 0, result.output
    assert sorted(contents(tmp_path / "work")) == ["scene.toml"]
    assert contents(model.parent) == before
    text = (tmp_path / "work" / "scene.toml").read_text()
    assert '"../models/box.obj"' in text
    written = load_scene(tmp_path / "work" / "scene.toml")
    # Every decision is a key: the pivot a point, the camera framing from its elevation and
    # margin, which place the same camera as `render MODEL` does.
    assert written.camera.frame and isinstance(written.vehicle.pivot, tuple)
    assert written.vehicle.mesh.resolve() == model
    direct = resolve_scene(scene_for_mesh(model)[0])
    vehicle = dataclasses.replace(written.vehicle, mesh=model)
    assert resolve_scene(dataclasses.replace(written, vehicle=vehicle, source=None,
                                             name=direct.name)) == direct


def test_init_mesh_refuses_a_missing_mesh_and_an_existing_scene(run, tmp_path):
    result = run("init", "work", "--mesh", tmp_path / "nope.obj")
    assert result.exit_code == 2 and not (tmp_path / "work").exists()
    model = write_offset_box(tmp_path / "box.obj")
    (tmp_path / "work").mkdir()
    (tmp_path / "work" / "scene.toml").write_text("# mine\n")
    result = run("init", "work", "--mesh", model)
    assert result.exit_code == 1 and "scene.toml" in result.output
    assert (tmp_path / "work" / "scene.toml").read_text() == "# mine\n"


def test_a_write_that_fails_half_way_leaves_nothing(run, tmp_path, monkeypatch):
    import rastercli.output

    real = rastercli.output.temporary_file
    calls = []

    def failing(path):
        calls.append(path)
        if len(calls) == 3:
            raise OSError(28, "No space left on device")
        return real(path)

    monkeypatch.setattr(rastercli.output, "temporary_file", failing)
    result = run("init", "start")
    assert result.exit_code == 1 and "No space left on device" in result.output
    assert not (tmp_path / "start").exists()
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("keep")
    calls.clear()
    result = run("init", "mine")
    assert result.exit_code == 1
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["notes.txt"]
