"""Seamless turntables: N whole turns span the sequence exactly."""

import dataclasses
import math

import numpy as np
import pytest

from rastercli import Renderer, SceneError, load_scene
from rastercli.animate import plan_frames, with_turns
from rastercli.scene import Vehicle
from tests.animate.support import FPS, files_of, read, run_cli


def turned(scene, turns):
    return dataclasses.replace(scene, vehicle=dataclasses.replace(scene.vehicle, turns=turns))


@pytest.mark.parametrize("turns, seconds", [(1, 0.2), (2, 0.3), (-1, 0.4)])
def test_the_frame_after_the_last_is_the_first(scenes, turns, seconds):
    plan = plan_frames(seconds, FPS)
    scene = with_turns(turned(load_scene(scenes["vehicle"]), turns), plan)
    assert scene.vehicle.rotation_speed == pytest.approx(2 * math.pi * turns * FPS / plan.total)
    renderer = Renderer(scene)
    first = renderer.render(plan.seconds_of(0)).astype(int)
    after_the_last = renderer.render(plan.seconds_of(plan.total)).astype(int)
    assert np.abs(after_the_last - first).max() <= 1
    halfway = renderer.render(plan.seconds_of(plan.total // 2)).astype(int)
    assert np.abs(halfway - first).max() > 100  # it does turn


def test_turns_leave_rotation_speed_alone_at_zero_or_with_rotation_off(scenes):
    plan = plan_frames(0.2, FPS)
    scene = load_scene(scenes["vehicle"])
    assert with_turns(scene, plan) == scene
    still = turned(dataclasses.replace(scene, vehicle=dataclasses.replace(scene.vehicle,
                                                                          rotate=False)), 3)
    assert with_turns(still, plan) == still


def test_the_scene_key_and_the_option_make_the_same_frames(scenes, tmp_path):
    keyed = tmp_path / "keyed.toml"
    mesh = (scenes["box"].parent / "box.obj").as_posix()
    keyed.write_text(scenes["box"].read_text().replace("rotation_speed = 1.3",
                                                       "rotation_speed = 1.3\nturns = 1")
                     .replace('mesh = "box.obj"', f'mesh = "{mesh}"'))
    result = run_cli("animate", keyed, "--seconds", "0.2", "-o", f"{tmp_path}/a/")
    assert result.exit_code == 0, result.output
    assert "1 turn at rotation_speed 31.4159" in result.stdout  # 2π / 0.2 s
    result = run_cli("animate", scenes["box"], "--seconds", "0.2", "--turns", "1",
                     "-o", f"{tmp_path}/b/")
    assert result.exit_code == 0, result.output
    assert files_of(tmp_path / "a") != {}
    for name in files_of(tmp_path / "a"):
        np.testing.assert_array_equal(read(tmp_path / "a" / name), read(tmp_path / "b" / name))
    # --turns 0 gives rotation_speed back, over the scene key.
    result = run_cli("animate", keyed, "--seconds", "0.2", "--turns", "0", "--resume",
                     "-o", f"{tmp_path}/a/")
    assert result.exit_code == 0 and "kept" not in result.stdout and "turn" not in result.stdout


@pytest.mark.parametrize("value, message", [(1.5, "must be an integer, got 1.5"),
                                            (True, "must be an integer, got true"),
                                            (10001, "must be in -10000…10000, got 10001")])
def test_bad_turns(value, message):
    with pytest.raises(SceneError, match=f"vehicle.turns: {message}"):
        Vehicle(turns=value)
