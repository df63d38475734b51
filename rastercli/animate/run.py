"""A whole run: plan, what is on disk already, renderer, writer; and joining frames into a video."""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from rastercli.animate.cluster import render_frames_on_cluster
from rastercli.animate.plan import FramePlan, video_fps, with_turns
from rastercli.animate.render import render_frames, render_one
from rastercli.animate.resume import is_made_as, remove_temporaries
from rastercli.animate.targets import FrameFiles, VideoFile
from rastercli.animate.writers.frames import FrameFileWriter
from rastercli.animate.writers.video import decode_png, palette_sample, video_writer
from rastercli.errors import RastercliError
from rastercli.pipeline import Renderer
from rastercli.provenance import KEYWORD, frame_text, making_digest, parse_frame_text, \
    read_frame_text, scene_making
from rastercli.scene import Scene

DEFAULT_FPS = 30.0  # of `encode`, for frames that record none


@dataclass(frozen=True)
class AnimationResult:
    """What a run did: frames rendered now, frames kept from before (--resume), wall seconds,
    and the scene as the sequence showed it (with_turns: its rotation_speed is the one used)."""

    rendered: int
    kept: int
    seconds: float
    scene: Scene


def frame_channels(scene: Scene) -> int:
    """4 when the scene renders RGBA frames (render.background = "transparent"), else 3."""
    return 4 if scene.render.transparent else 3


def animate(scene: Scene, plan: FramePlan, target: VideoFile | FrameFiles, *,
            resume: bool = False, crf: int | None = None, scheduler: str | None = None,
            on_start: Callable[[int, int], None] | None = None,
            on_frame: Callable[[int], None] | None = None,
            on_finish: Callable[[], None] | None = None) -> AnimationResult:
    """Render the plan's frames of the scene (with_turns applied) into the target.

    Every frame file carries its provenance (rastercli.provenance). With `resume` (FrameFiles
    only), frame files that decode whole and carry exactly the provenance this run would write
    are kept; every other frame is rendered again. A video of a range with STEP k plays at
    fps / k (video_fps). `crf`: the quality of MP4 and WebM (None: the format's default).
    `scheduler`: the address of a Dask scheduler to render on. `on_start(kept, total)` is called
    before the first frame renders, `on_frame(frame)` after each frame is written, `on_finish()`
    after the last frame is handed to the writer, before the writer finishes the files.
    Raises RastercliError; KeyboardInterrupt leaves only complete frame files and no temporaries.
    """
    started = time.perf_counter()
    if resume and isinstance(target, VideoFile):
        raise ValueError("--resume needs PNG frames: a video is written whole or not at all")
    scene = with_turns(scene, plan)
    renderer = Renderer(scene)  # loads and checks every asset before anything is written
    width, height, channels = scene.render.width, scene.render.height, frame_channels(scene)
    if isinstance(target, VideoFile) and channels == 4 and not target.has_alpha:
        raise RastercliError(f"{target.path.suffix} has no alpha channel: the scene's "
                             f"transparent background needs .webm, .webp, .apng, .gif or PNG "
                             f"frames")
    making = scene_making(scene)
    digest = making_digest(making)

    def text_of(frame: int) -> dict[str, str]:
        return {KEYWORD: frame_text(digest, plan.seconds_of(frame))}

    frames = list(plan.frames)
    if isinstance(target, FrameFiles):
        try:
            target.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RastercliError(f"cannot create {str(target.folder)!r}: "
                                 f"{exc.strerror or exc}") from None
        remove_temporaries(target.folder, [target.name_of(f) for f in frames])
        if resume:
            frames = [f for f in frames if not is_made_as(target.path_of(f), width, height,
                                                          channels, text_of(f)[KEYWORD])]
    else:
        folder = target.path.parent if str(target.path.parent) else Path(".")
        remove_temporaries(folder, [target.path.name])
    kept = len(plan.frames) - len(frames)
    if on_start is not None:
        on_start(kept, len(plan.frames))
    if frames:
        # A GIF's palette comes from a sample of its frames, rendered first (and not again).
        sample = ({frame: render_one(renderer, plan.seconds_of(frame))
                   for frame in palette_sample(frames)} if _is_gif(target) else {})
        with (FrameFileWriter(target, text_of, on_frame) if isinstance(target, FrameFiles) else
              video_writer(target.path, width, height, video_fps(plan), channels, crf,
                           on_frame, list(sample.values()), text_of(frames[0])[KEYWORD])
              ) as writer:
            if scheduler is None:
                render_frames(renderer, plan, frames, writer, sample)
            else:
                render_frames_on_cluster(scene, making, plan, frames, writer, scheduler)
            if on_finish is not None:
                on_finish()
    return AnimationResult(len(frames), kept, time.perf_counter() - started, scene)


def _is_gif(target: VideoFile | FrameFiles | Path) -> bool:
    path = target.path if isinstance(target, VideoFile) else target
    return isinstance(path, Path) and path.suffix.lower() == ".gif"


@dataclass(frozen=True)
class EncodeResult:
    """What `encode` did: frames joined, their size, the video's frame rate, wall seconds."""

    frames: int
    width: int
    height: int
    fps: float
    seconds: float


@dataclass(frozen=True)
class FrameSequence:
    """Finished frame files to join: numbers first, first + step, … with none missing, the
    frame rate their provenance records and the first frame's record (None for frames that
    carry none)."""

    paths: dict[int, Path]
    step: int
    fps: float | None
    record: str | None = None


def find_sequence(files: FrameFiles) -> FrameSequence:
    """The frame files of a finished sequence, checked: raises RastercliError naming the first
    frame missing from the step the numbers follow (their greatest common difference), or the
    first frame made differently from the first one (another scene, option, frame rate or
    rastercli version; or provenance on some frames and not others)."""
    found = files.existing()
    if not found:
        raise RastercliError(f"no frame files like {files.name_of(0)!r} in {str(files.folder)!r}")
    numbers = list(found)
    step = math.gcd(*(b - a for a, b in zip(numbers, numbers[1:]))) or 1
    missing = sorted(set(range(numbers[0], numbers[-1] + 1, step)) - set(numbers))
    if missing:
        raise RastercliError(f"the sequence {files.name_of(numbers[0])} … "
                             f"{files.name_of(numbers[-1])} lacks {files.name_of(missing[0])}"
                             + (f" and {len(missing) - 1} more" if len(missing) > 1 else ""))
    makings, texts = {}, {}
    for number, path in found.items():
        try:
            texts[number] = read_frame_text(path)
        except (OSError, SyntaxError, ValueError) as exc:
            raise RastercliError(f"cannot read {str(path)!r}: {exc}") from None
        makings[number] = parse_frame_text(texts[number]) if texts[number] is not None else None
    first = numbers[0]
    rates = {n: n / making[1] for n, making in makings.items() if making and making[1] > 0}
    fps = next(iter(rates.values()), None)
    for number, making in makings.items():
        same = (making is None) == (makings[first] is None) and (
            making is None or making[0] == makings[first][0])
        if same and number in rates and not math.isclose(rates[number], fps, rel_tol=1e-9):
            same = False
        if not same:
            raise RastercliError(f"{files.name_of(number)} was made differently from "
                                 f"{files.name_of(first)} (another scene, option, frame rate or "
                                 f"rastercli version): frames of one making only")
    return FrameSequence(found, step, None if fps is None else float(f"{fps:.9g}"),
                         texts[first] if makings[first] is not None else None)


def encode_frames(files: FrameFiles, path: Path, fps: float | None = None,
                  crf: int | None = None,
                  on_start: Callable[[int, int], None] | None = None,
                  on_frame: Callable[[int], None] | None = None,
                  on_finish: Callable[[], None] | None = None) -> EncodeResult:
    """Join a finished sequence of frame files (find_sequence) into a video at path.

    `fps`: the sequence's frame rate, None for the one the frames record (30 when they record
    none). A sequence of every k-th frame plays at fps / k, as `animate` writes its video.
    The callbacks are animate's.
    """
    started = time.perf_counter()
    sequence = find_sequence(files)
    numbers = list(sequence.paths)
    video_rate = (fps or sequence.fps or DEFAULT_FPS) / sequence.step

    def load(frame: int) -> np.ndarray:
        try:
            return decode_png(sequence.paths[frame].read_bytes())
        except (OSError, SyntaxError, ValueError) as exc:
            raise RastercliError(f"cannot read {str(sequence.paths[frame])!r}: {exc}") from None

    first = load(numbers[0])
    height, width, channels = first.shape
    folder = path.parent if str(path.parent) else Path(".")
    remove_temporaries(folder, [path.name])
    if on_start is not None:
        on_start(0, len(numbers))
    sample = [load(frame) for frame in palette_sample(numbers)] if _is_gif(path) else None
    with video_writer(path, width, height, video_rate, channels, crf, on_frame,
                      sample, sequence.record) as writer, \
            ThreadPoolExecutor(1) as reader:
        upcoming = reader.submit(load, numbers[0])
        for index, frame in enumerate(numbers):
            image = upcoming.result()
            if index + 1 < len(numbers):
                upcoming = reader.submit(load, numbers[index + 1])
            if image.shape != first.shape:
                raise RastercliError(f"{str(sequence.paths[frame])!r} is {image.shape[1]}×"
                                     f"{image.shape[0]}×{image.shape[2]}, but "
                                     f"{files.name_of(numbers[0])} is {width}×{height}×"
                                     f"{channels}")
            writer.add_image(frame, image)
        if on_finish is not None:
            on_finish()
    return EncodeResult(len(numbers), width, height, video_rate, time.perf_counter() - started)
