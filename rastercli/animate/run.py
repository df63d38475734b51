"""A whole run: plan, what is on disk already, renderer, writer; and joining frames into a video."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from PIL import Image

from rastercli.animate.cluster import render_frames_on_cluster
from rastercli.animate.plan import FramePlan
from rastercli.animate.render import render_frames
from rastercli.animate.resume import is_complete_frame, remove_temporaries
from rastercli.animate.targets import FrameFiles, VideoFile
from rastercli.animate.writers.frames import FrameFileWriter
from rastercli.animate.writers.video import DEFAULT_CRF, VideoWriter
from rastercli.errors import RastercliError
from rastercli.pipeline import Renderer
from rastercli.scene import Scene


@dataclass(frozen=True)
class AnimationResult:
    """What a run did: frames rendered now, frames kept from before (--resume), wall seconds."""

    rendered: int
    kept: int
    seconds: float


def animate(scene: Scene, plan: FramePlan, target: VideoFile | FrameFiles, *,
            resume: bool = False, crf: int = DEFAULT_CRF, scheduler: str | None = None,
            on_start: Callable[[int, int], None] | None = None,
            on_frame: Callable[[int], None] | None = None) -> AnimationResult:
    """Render the plan's frames of the scene into the target.

    With `resume`, frame files that already exist and decode are kept (FrameFiles only).
    `scheduler`: the address of a Dask scheduler to render on. `on_start(kept, total)` is called
    before the first frame renders, `on_frame(frame)` after each frame is written.
    Raises RastercliError; KeyboardInterrupt leaves only complete frame files and no temporaries.
    """
    started = time.perf_counter()
    if resume and isinstance(target, VideoFile):
        raise ValueError("--resume needs PNG frames: an MP4 is written whole or not at all")
    renderer = Renderer(scene)  # loads and checks every asset before anything is written
    width, height = scene.render.width, scene.render.height
    frames = list(plan.frames)
    if isinstance(target, FrameFiles):
        try:
            target.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RastercliError(f"cannot create {str(target.folder)!r}: "
                                 f"{exc.strerror or exc}") from None
        remove_temporaries(target.folder, [target.name_of(f) for f in frames])
        if resume:
            frames = [f for f in frames
                      if not is_complete_frame(target.path_of(f), width, height)]
    else:
        folder = target.path.parent if str(target.path.parent) else Path(".")
        remove_temporaries(folder, [target.path.name])
    kept = len(plan.frames) - len(frames)
    if on_start is not None:
        on_start(kept, len(plan.frames))
    if frames:
        with (FrameFileWriter(target, on_frame) if isinstance(target, FrameFiles) else
              VideoWriter(target.path, width, height, plan.fps, crf, on_frame)) as writer:
            if scheduler is None:
                render_frames(renderer, plan, frames, writer)
            else:
                render_frames_on_cluster(scene, plan, frames, writer, scheduler)
    return AnimationResult(len(frames), kept, time.perf_counter() - started)


@dataclass(frozen=True)
class EncodeResult:
    frames: int
    width: int
    height: int
    seconds: float


def encode_frames(files: FrameFiles, path: Path, fps: float, crf: int = DEFAULT_CRF,
                  on_start: Callable[[int, int], None] | None = None,
                  on_frame: Callable[[int], None] | None = None) -> EncodeResult:
    """Join a finished sequence of frame files (consecutive numbers) into an MP4 at path."""
    started = time.perf_counter()
    found = files.existing()
    if not found:
        raise RastercliError(f"no frame files like {files.name_of(0)!r} in {str(files.folder)!r}")
    numbers = list(found)
    missing = sorted(set(range(numbers[0], numbers[-1] + 1)) - set(numbers))
    if missing:
        raise RastercliError(f"the sequence {files.name_of(numbers[0])} … "
                             f"{files.name_of(numbers[-1])} lacks {files.name_of(missing[0])}"
                             + (f" and {len(missing) - 1} more" if len(missing) > 1 else ""))

    def load(frame: int) -> np.ndarray:
        try:
            with Image.open(found[frame]) as image:
                return np.asarray(image.convert("RGB"))
        except (OSError, SyntaxError, ValueError) as exc:
            raise RastercliError(f"cannot read {str(found[frame])!r}: {exc}") from None

    first = load(numbers[0])
    height, width = first.shape[:2]
    folder = path.parent if str(path.parent) else Path(".")
    remove_temporaries(folder, [path.name])
    if on_start is not None:
        on_start(0, len(numbers))
    with VideoWriter(path, width, height, fps, crf, on_frame) as writer, \
            ThreadPoolExecutor(1) as reader:
        upcoming = reader.submit(load, numbers[0])
        for index, frame in enumerate(numbers):
            image = upcoming.result()
            if index + 1 < len(numbers):
                upcoming = reader.submit(load, numbers[index + 1])
            if image.shape != first.shape:
                raise RastercliError(f"{str(found[frame])!r} is {image.shape[1]}×"
                                     f"{image.shape[0]}, but {files.name_of(numbers[0])} is "
                                     f"{width}×{height}")
            writer.add_image(frame, image)
    return EncodeResult(len(numbers), width, height, time.perf_counter() - started)

