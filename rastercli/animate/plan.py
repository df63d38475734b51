"""Which frames a run renders: frame i of a sequence at `fps` is the scene at t = i / fps."""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass

from rastercli.scene import Scene

@dataclass(frozen=True)
class FramePlan:
    """The frames a run renders: `frames` holds global numbers of a sequence of `total` frames."""

    fps: float
    total: int
    frames: range

    def seconds_of(self, frame: int) -> float:
        """The scene time of a frame: frame / fps."""
        return frame / self.fps


_RANGE = re.compile(r"(\d*):(\d*)(?::(\d*))?")


def plan_frames(seconds: float, fps: float, frames: str | None = None) -> FramePlan:
    """The plan for a sequence of `seconds` at `fps`, or for the START:END[:STEP] part of it.

    START and END are global frame numbers, END excluded, as in a Python slice; either may be left
    out (0 and the sequence's end). Raises ValueError with a one-line reason for bad arguments.
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"--seconds must be a number > 0, got {seconds:g}")
    if not (math.isfinite(fps) and fps > 0):
        raise ValueError(f"--fps must be a number > 0, got {fps:g}")
    total = round(seconds * fps)
    if total < 1:
        raise ValueError(f"{seconds:g} s at {fps:g} fps is less than one frame")
    if frames is None:
        return FramePlan(fps, total, range(total))
    match = _RANGE.fullmatch(frames.replace(" ", ""))
    if match is None:
        raise ValueError(f"--frames must look like START:END or START:END:STEP with whole numbers "
                         f"≥ 0, got {frames!r}")
    start_text, end_text, step_text = match.groups()
    start = int(start_text) if start_text else 0
    end = int(end_text) if end_text else total
    step = int(step_text) if step_text else 1
    last = f"the sequence has {total} frames, 0…{total - 1}"
    if step < 1:
        raise ValueError(f"--frames: STEP must be ≥ 1, got {step}")
    if end > total:
        raise ValueError(f"--frames: END must be ≤ {total} ({last}), got {end}")
    if start >= end:
        raise ValueError(f"--frames: START must be < END ({last}), got {frames!r}")
    return FramePlan(fps, total, range(start, end, step))



def video_fps(plan: FramePlan) -> float:
    """The frame rate of a video of the plan's frames: a range with STEP k plays at fps / k, so
    that the video lasts as long as the sequence and the model turns at its real speed."""
    return plan.fps / plan.frames.step


def with_turns(scene: Scene, plan: FramePlan) -> Scene:
    """The scene as the plan's sequence shows it: with `vehicle.turns` = N ≠ 0 (and rotation on),
    rotation_speed = 2π·N·fps / total, so that N whole turns span the sequence and frame `total`,
    the one after the last, would equal frame 0. turns = 0 keeps rotation_speed."""
    vehicle = scene.vehicle
    if vehicle.turns == 0 or not vehicle.rotate:
        return scene
    speed = 2.0 * math.pi * vehicle.turns * plan.fps / plan.total
    return dataclasses.replace(scene, vehicle=dataclasses.replace(vehicle, rotation_speed=speed))
