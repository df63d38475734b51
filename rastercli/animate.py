"""Animations: the frames of one scene over time, as PNG files or one H.264 MP4.

Frame i of a sequence at `fps` frames per second is the scene at t = i / fps, i = 0 … total − 1 with
total = round(seconds × fps). A run renders some of those frames (all, or a range of global frame
numbers) through one Renderer, or through one Renderer per process of a Dask cluster, and hands each
frame straight to a writer: PNG files encoded in a small thread pool while the next frame renders,
or ffmpeg's H.264 encoder fed by a thread. Local and Dask runs encode frames with the same
function, output.encode_png_fast, so their files are byte-identical.

Nothing half-written is left under a final name: every frame file is written under a temporary name
and renamed, and the MP4 is assembled under a temporary name and renamed when complete. A killed
process may leave temporaries (output.temporary_file names them); the next run into the same place
removes those of the frames it renders.
"""

from __future__ import annotations

import collections
import math
import os
import queue
import re
import string
import subprocess
import sys
import tempfile
import threading
import time
import uuid
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, TextIO

import numpy as np
from PIL import Image

from rastercli.errors import RastercliError
from rastercli.output import PNG_SUFFIX, atomic_write_bytes, check_writable, encode_png_fast, \
    temporary_file, temporary_target
from rastercli.pipeline import Renderer
from rastercli.scene import Scene

VIDEO_SUFFIX = ".mp4"
DEFAULT_FRAME_NAME = "frame_####.png"
DEFAULT_CRF = 18  # x264's scale: 0 lossless … 51 worst; 18 is visually lossless for most content
# x264's "veryfast" preset: at 640×480, 3.6 ms of CPU per frame against 5.0 for the default
# "medium" (the encoder shares the cores with the renderer), and the default turntable came out
# no larger than with "fast" at the same CRF (487 against 498 KiB).
X264_PRESET = "veryfast"
# RGB → Y'CbCr with the BT.709 matrix in limited range, 4:2:0, and the stream says so: players that
# would guess BT.601 for an untagged small video show the same colours as those that guess BT.709.
_VIDEO_FILTERS = ("scale=out_color_matrix=bt709:out_range=tv,format=yuv420p,"
                  "setparams=color_primaries=bt709:color_trc=bt709:colorspace=bt709:range=tv")
_PNG_THREADS = 2
# Encoder threads and ffmpeg run at this niceness (Linux, where it is per thread): they take the
# time the renderer leaves a core idle (its serial passes, the Python between kernels) instead of
# stretching its parallel kernels, whose static split waits for the slowest thread. A full queue
# makes the renderer wait, and then they have the cores to themselves.
_HELPER_NICENESS = 10
_MAX_CHUNK_FRAMES = 8  # frames per Dask task, at most


# --- Which frames -------------------------------------------------------------------------------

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


# --- Where they go ------------------------------------------------------------------------------

@dataclass(frozen=True)
class VideoFile:
    """An H.264 MP4 file."""

    path: Path

    def __str__(self) -> str:
        return str(self.path)


@dataclass(frozen=True)
class FrameFiles:
    """One PNG file per frame, named prefix + the frame number zero-padded to `digits` + suffix."""

    folder: Path
    prefix: str
    digits: int
    suffix: str

    def name_of(self, frame: int) -> str:
        return f"{self.prefix}{frame:0{self.digits}d}{self.suffix}"

    def path_of(self, frame: int) -> Path:
        return self.folder / self.name_of(frame)

    def existing(self) -> dict[int, Path]:
        """The frame files in the folder, by frame number."""
        pattern = re.compile(re.escape(self.prefix) + r"(\d+)" + re.escape(self.suffix))
        found = {}
        try:
            names = os.listdir(self.folder)
        except OSError:
            return {}
        for name in names:
            match = pattern.fullmatch(name)
            if match and self.name_of(int(match.group(1))) == name:
                found[int(match.group(1))] = self.folder / name
        return dict(sorted(found.items()))

    def __str__(self) -> str:
        return str(self.folder / f"{self.prefix}{'#' * max(self.digits, 1)}{self.suffix}")


_HASHES = re.compile(r"#+")
_FRAME_SPEC = re.compile(r"(?:0(\d+))?d?")


def _frame_files(folder: Path, name: str) -> FrameFiles:
    """FrameFiles from a file name with one `####` run (as many digits as #) or `{frame:04d}`."""
    if "{frame" in name:
        try:
            parts = list(string.Formatter().parse(name))
        except ValueError as exc:
            raise ValueError(f"bad frame pattern {name!r}: {exc}") from None
        fields = [(literal, field, spec) for literal, field, spec, _ in parts if field is not None]
        spec_match = _FRAME_SPEC.fullmatch(fields[0][2] or "") if len(fields) == 1 else None
        if spec_match is None or fields[0][1] != "frame" or "#" in name:
            raise ValueError(f"a frame pattern has one {{frame}} or {{frame:04d}} field, "
                             f"got {name!r}")
        index = next(i for i, part in enumerate(parts) if part[1] is not None)
        prefix = "".join(part[0] for part in parts[:index + 1])
        suffix = "".join(part[0] for part in parts[index + 1:])
        digits = int(spec_match.group(1) or 1)
    else:
        runs = _HASHES.findall(name)
        if len(runs) != 1:
            raise ValueError(f"a frame pattern has one run of # for the frame number, got {name!r}")
        prefix, suffix = name.split(runs[0])
        digits = len(runs[0])
    if not suffix.lower().endswith(PNG_SUFFIX):
        raise ValueError(f"frame files are PNG: the pattern must end in {PNG_SUFFIX}, got {name!r}")
    return FrameFiles(folder, prefix, digits, suffix)


def _is_pattern(text: str) -> bool:
    return "#" in text or "{frame" in text


def parse_output(text: str | None, scene_name: str) -> VideoFile | FrameFiles:
    """What OUT names: an .mp4 file, a folder of frame_0000.png … (an existing folder or a path
    ending in /), or a frame file pattern with #### or {frame:04d}. None: <scene_name>.mp4 here.

    Raises ValueError with a one-line reason for anything else.
    """
    if text is None:
        return VideoFile(Path(f"{scene_name}{VIDEO_SUFFIX}"))
    if not text:
        raise ValueError("OUT must not be empty")
    path = Path(text)
    if text.endswith(("/", os.sep)) or path.is_dir():
        return _frame_files(path, DEFAULT_FRAME_NAME)
    if _is_pattern(str(path.parent)):
        raise ValueError(f"the frame number (#### or {{frame:04d}}) goes in the file name, "
                         f"not the folder: {text!r}")
    if _is_pattern(path.name):
        return _frame_files(path.parent, path.name)
    if path.suffix.lower() == VIDEO_SUFFIX:
        return VideoFile(path)
    what = f"extension {path.suffix!r}" if path.suffix else "OUT without an extension"
    raise ValueError(f"unknown {what} in {text!r}: write to an {VIDEO_SUFFIX} file, a folder "
                     f"(end it in /) or a pattern like frames/####.png")


def check_output(target: VideoFile | FrameFiles) -> None:
    """Raise RastercliError unless the target can be written (checked before any work).

    An MP4's folder must exist; a frame folder is created, so its nearest existing ancestor must
    be a writable folder.
    """
    if isinstance(target, VideoFile):
        check_writable(target.path)
        return
    folder = target.folder
    if folder.exists() and not folder.is_dir():
        raise RastercliError(f"cannot write frames into {str(folder)!r}: it is not a folder")
    ancestor = folder
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise RastercliError(f"cannot write frames into {str(folder)!r}: {str(ancestor)!r} "
                             f"is not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise RastercliError(f"cannot write frames into {str(folder)!r}: folder "
                             f"{str(ancestor)!r} is not writable")


def remove_temporaries(folder: Path, names: Iterable[str]) -> int:
    """Delete the temporaries that a killed run left for these file names; how many there were."""
    wanted = set(names)
    removed = 0
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return 0
    for entry in entries:
        if temporary_target(entry.name) in wanted:
            Path(entry.path).unlink(missing_ok=True)
            removed += 1
    return removed


def is_complete_frame(path: Path, width: int, height: int) -> bool:
    """Whether path holds a whole PNG of this size that decodes (what --resume keeps)."""
    try:
        with Image.open(path) as image:
            if image.format != "PNG" or image.size != (width, height) or image.mode != "RGB":
                return False
            image.load()
        return True
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError):
        return False


def decode_png(data: bytes) -> np.ndarray:
    """An (H, W, 3) uint8 array from PNG bytes."""
    import io

    with Image.open(io.BytesIO(data)) as image:
        return np.asarray(image.convert("RGB"))


# --- Writers ------------------------------------------------------------------------------------

def _lower_priority(thread_id: int | None = None) -> None:
    """Give a thread (default: the calling one) or a new process _HELPER_NICENESS, on Linux."""
    if sys.platform.startswith("linux"):
        try:
            os.setpriority(os.PRIO_PROCESS, thread_id or threading.get_native_id(),
                           _HELPER_NICENESS)
        except OSError:
            pass


class _Writer:
    """A writer used as a context manager: closed (finished) when the block ends normally,
    aborted (nothing left under a final name) when it raises."""

    def close(self) -> None:
        raise NotImplementedError

    def abort(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self.close()
        else:
            self.abort()


class FrameFileWriter(_Writer):
    """Writes frames as PNG files in a small thread pool of low priority, so that the caller
    renders the next frame meanwhile. `on_frame(frame)` is called in the caller's thread once a
    file is complete. Files are only ever written by the pool: a Ctrl-C in the caller's thread
    cannot stop one half-way.

    As a context manager: on an exception (Ctrl-C included) the frames not yet started are
    dropped and those being written are finished, so only whole files remain.
    """

    def __init__(self, files: FrameFiles, on_frame: Callable[[int], None] | None = None):
        self.files = files
        self._on_frame = on_frame
        self._pool = ThreadPoolExecutor(_PNG_THREADS, thread_name_prefix="png-writer",
                                        initializer=_lower_priority)
        self._pending: collections.deque[tuple[int, Future]] = collections.deque()

    def add_image(self, frame: int, image: np.ndarray) -> None:
        self._add(frame, self._pool.submit(self._encode_and_write, frame, image))

    def add_png(self, frame: int, data: bytes) -> None:
        self._add(frame, self._pool.submit(self._write, frame, data))

    def _encode_and_write(self, frame: int, image: np.ndarray) -> None:
        self._write(frame, encode_png_fast(image))

    def _write(self, frame: int, data: bytes) -> None:
        path = self.files.path_of(frame)
        try:
            atomic_write_bytes(path, data)
        except OSError as exc:
            raise RastercliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None

    def _add(self, frame: int, future: Future) -> None:
        self._pending.append((frame, future))
        # Keep a few frames in flight: enough to overlap, few enough to bound memory.
        while self._pending and (self._pending[0][1].done()
                                 or len(self._pending) > 2 * _PNG_THREADS):
            self._finish_oldest()

    def _finish_oldest(self) -> None:
        frame, future = self._pending.popleft()
        future.result()
        if self._on_frame is not None:
            self._on_frame(frame)

    def close(self) -> None:
        """Wait until every frame is written."""
        while self._pending:
            self._finish_oldest()
        self._pool.shutdown()

    def abort(self) -> None:
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pending.clear()


def ffmpeg_executable() -> str:
    """The ffmpeg bundled with imageio-ffmpeg (or the one IMAGEIO_FFMPEG_EXE names)."""
    import imageio_ffmpeg

    try:
        return imageio_ffmpeg.get_ffmpeg_exe()
    except RuntimeError as exc:
        raise RastercliError(f"cannot find ffmpeg: {exc}") from None


def even_size(width: int, height: int) -> tuple[int, int]:
    """The video size for frames of this size: odd sides padded by one (yuv420p needs even)."""
    return width + width % 2, height + height % 2


class VideoWriter(_Writer):
    """Encodes frames into an H.264 MP4 (yuv420p, BT.709) through ffmpeg.

    The video is written to a temporary file beside `path` and renamed to `path` by `close()` once
    ffmpeg has finished it; `abort()` (or an exception inside `with`) stops ffmpeg and deletes the
    temporary, so an earlier file at `path` survives a failed run. Odd widths and heights are
    padded to even by repeating the last column or row. `on_frame(frame)` is called once a frame
    is handed to the encoder.
    """

    def __init__(self, path: Path, width: int, height: int, fps: float, crf: int = DEFAULT_CRF,
                 on_frame: Callable[[int], None] | None = None):
        self.path = path
        self.width, self.height = width, height
        self._on_frame = on_frame
        executable = ffmpeg_executable()
        fd, self._temporary = temporary_file(path)
        os.close(fd)
        video_width, video_height = even_size(width, height)
        self._pad = ((0, video_height - height), (0, video_width - width), (0, 0))
        command = [
            executable, "-hide_banner", "-loglevel", "error", "-y",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{video_width}x{video_height}",
            "-framerate", repr(float(fps)), "-i", "pipe:0",
            "-an", "-vf", _VIDEO_FILTERS, "-c:v", "libx264", "-preset", X264_PRESET,
            "-crf", str(crf), "-movflags", "+faststart", "-f", "mp4", str(self._temporary),
        ]
        # ffmpeg's messages go to an unnamed file (nothing to clean up after a crash); its own
        # session keeps a terminal's Ctrl-C away from it, so that this process decides what stays.
        self._log = tempfile.TemporaryFile()
        self._process: subprocess.Popen | None = None
        try:
            self._process = subprocess.Popen(command, stdin=subprocess.PIPE,
                                             stdout=subprocess.DEVNULL, stderr=self._log,
                                             start_new_session=True)
            _lower_priority(self._process.pid)  # before it starts its encoding threads
            self._queue: queue.Queue[bytes | None] = queue.Queue(maxsize=2)
            self._feed_error: OSError | None = None
            self._feeder = threading.Thread(target=self._feed, name="ffmpeg-feeder", daemon=True)
            self._feeder.start()
        except BaseException as exc:  # Ctrl-C included: leave no process and no temporary
            if self._process is not None:
                self._process.kill()
                self._process.wait()
            self._log.close()
            self._temporary.unlink(missing_ok=True)
            if isinstance(exc, OSError):
                raise RastercliError(f"cannot start ffmpeg ({executable}): {exc}") from None
            raise

    def _feed(self) -> None:
        stdin = self._process.stdin
        while (data := self._queue.get()) is not None:
            try:
                stdin.write(data)
            except OSError as exc:  # ffmpeg died: the error is reported from its own words
                self._feed_error = exc
                return

    def add_image(self, frame: int, image: np.ndarray) -> None:
        if image.shape != (self.height, self.width, 3):
            raise RastercliError(f"frame {frame} is {image.shape[1]}×{image.shape[0]}, but the "
                                 f"video is {self.width}×{self.height}")
        if self._pad != ((0, 0), (0, 0), (0, 0)):
            image = np.pad(image, self._pad, mode="edge")
        self._put(np.ascontiguousarray(image, dtype=np.uint8).tobytes())
        if self._on_frame is not None:
            self._on_frame(frame)

    def add_png(self, frame: int, data: bytes) -> None:
        self.add_image(frame, decode_png(data))

    def _put(self, data: bytes | None) -> None:
        while True:
            if self._feed_error is not None or not self._feeder.is_alive():
                self._process.wait()
                raise self._failure()
            try:
                self._queue.put(data, timeout=0.1)
                return
            except queue.Full:
                continue

    def _failure(self) -> RastercliError:
        self._log.seek(0)
        lines = self._log.read().decode("utf-8", "replace").strip().splitlines()
        why = lines[-1] if lines else f"exit status {self._process.returncode}"
        return RastercliError(f"ffmpeg could not write {str(self.path)!r}: {why}")

    def close(self) -> None:
        """Finish the video and move it into place."""
        try:
            self._put(None)
            self._feeder.join()
            if self._feed_error is None:
                self._process.stdin.close()
            if self._process.wait() != 0 or self._feed_error is not None:
                raise self._failure()
            os.replace(self._temporary, self.path)
        except BaseException:
            self.abort()
            raise
        self._log.close()

    def abort(self) -> None:
        """Stop ffmpeg and delete the unfinished video."""
        self._process.kill()
        self._process.wait()
        while True:
            try:
                self._queue.get_nowait()
            except queue.Empty:
                break
        self._queue.put(None)
        self._feeder.join()
        try:
            self._process.stdin.close()
        except OSError:
            pass
        self._temporary.unlink(missing_ok=True)
        self._log.close()


# --- Rendering ----------------------------------------------------------------------------------

Writer = FrameFileWriter | VideoWriter


def render_frames(renderer: Renderer, plan: FramePlan, frames: list[int], writer: Writer) -> None:
    """Render frames in order on this machine; the writer encodes each while the next renders."""
    for frame in frames:
        writer.add_image(frame, _render(renderer, plan.seconds_of(frame)))


def _render(renderer: Renderer, t: float) -> np.ndarray:
    try:
        return renderer.render(t)
    except SystemError as exc:
        # Ctrl-C while numba calls back into Python (unboxing arguments, unpickling constants)
        # surfaces as a chain of "returned a result with an exception set" caused by the
        # KeyboardInterrupt: raise that instead.
        cause: BaseException | None = exc
        while isinstance(cause, SystemError):
            cause = cause.__cause__
        if isinstance(cause, KeyboardInterrupt):
            raise KeyboardInterrupt from None
        raise


# Dask workers keep one Renderer per scene and process (a few scenes at most), built on first use.
# One lock serialises rendering in a process: a Renderer's buffers are reused by every frame, and
# numba's parallel kernels are not meant to be entered by several threads at once. PNG encoding
# runs outside the lock, so a worker with two threads encodes one frame while it renders the next.
_WORKER_RENDERERS: collections.OrderedDict[Scene, Renderer] = collections.OrderedDict()
_WORKER_RENDERERS_KEPT = 2
_WORKER_LOCK = threading.Lock()


def _worker_renderer(scene: Scene) -> Renderer:
    renderer = _WORKER_RENDERERS.get(scene)
    if renderer is None:
        renderer = Renderer(scene)
        _WORKER_RENDERERS[scene] = renderer
        while len(_WORKER_RENDERERS) > _WORKER_RENDERERS_KEPT:
            _WORKER_RENDERERS.popitem(last=False)
    _WORKER_RENDERERS.move_to_end(scene)
    return renderer


def render_png_chunk(scene: Scene, seconds: list[float]) -> list[bytes]:
    """A Dask task: the frames of the scene at these times, as PNG bytes."""
    encoded = []
    for t in seconds:
        with _WORKER_LOCK:
            image = _render(_worker_renderer(scene), t)
        encoded.append(encode_png_fast(image))
    return encoded


def render_frames_on_cluster(scene: Scene, plan: FramePlan, frames: list[int], writer: Writer,
                             address: str) -> None:
    """Render frames on the Dask cluster at `address`, handing them to the writer in order.

    Frames go out in chunks, a bounded number at a time; a chunk whose worker is lost is computed
    again by the scheduler on another worker.
    """
    try:
        from distributed import Client, KilledWorker, as_completed
    except ImportError:
        raise RastercliError("--scheduler needs Dask's distributed package: "
                             "pip install 'rastercli[distributed]'") from None
    try:
        client = Client(address, timeout="20s", set_as_default=False)
    except (OSError, ValueError) as exc:
        raise RastercliError(f"cannot connect to the Dask scheduler at {address!r}: "
                             f"{exc}") from None
    futures: dict = {}  # distributed futures in flight → their chunk's index
    try:
        threads = max(1, sum(client.nthreads().values()))
        size = max(1, min(_MAX_CHUNK_FRAMES, math.ceil(len(frames) / (4 * threads))))
        chunks = [frames[i:i + size] for i in range(0, len(frames), size)]
        in_flight = 2 * threads + 2
        run = uuid.uuid4().hex[:12]
        completed = as_completed(loop=client.loop)
        submitted = 0

        def submit_more(next_wanted: int) -> None:
            nonlocal submitted
            while submitted < len(chunks) and submitted < next_wanted + in_flight:
                chunk = chunks[submitted]
                future = client.submit(render_png_chunk, scene,
                                       [plan.seconds_of(f) for f in chunk],
                                       key=f"rastercli-frames-{run}-{chunk[0]}")
                futures[future] = submitted
                completed.add(future)
                submitted += 1

        ready: dict[int, list[bytes]] = {}
        next_wanted = 0
        submit_more(next_wanted)
        for future in completed:
            index = futures.pop(future)
            try:
                ready[index] = future.result()
            except KilledWorker:
                chunk = chunks[index]
                raise RastercliError(f"frames {chunk[0]}…{chunk[-1]} killed every worker that "
                                     f"tried them") from None
            future.release()
            while next_wanted in ready:
                for frame, data in zip(chunks[next_wanted], ready.pop(next_wanted)):
                    writer.add_png(frame, data)
                next_wanted += 1
            submit_more(next_wanted)
    finally:
        if futures:
            client.cancel(list(futures))
        client.close()


# --- The whole run ------------------------------------------------------------------------------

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


# --- Progress -----------------------------------------------------------------------------------

class ProgressBar:
    """One self-redrawing line on a terminal: frames done of total, frames per second, time left.

    `update()` after each frame; it redraws at most ten times a second. `close()` ends the line.
    """

    def __init__(self, stream: TextIO, total: int, kept: int = 0, width: int = 28):
        self._stream = stream
        self._total = total
        self._kept = kept
        self._done = kept
        self._width = width
        self._started = time.perf_counter()
        self._drawn_at = 0.0
        self._draw()

    def update(self, count: int = 1) -> None:
        self._done += count
        now = time.perf_counter()
        if now - self._drawn_at >= 0.1 or self._done == self._total:
            self._draw()

    def _draw(self) -> None:
        now = time.perf_counter()
        self._drawn_at = now
        elapsed = now - self._started
        fresh = self._done - self._kept
        rate = fresh / elapsed if elapsed > 0 and fresh else 0.0
        filled = self._width * self._done // max(self._total, 1)
        bar = "█" * filled + "░" * (self._width - filled)
        left = _clock((self._total - self._done) / rate) if rate else "--:--"
        self._stream.write(f"\r{bar} {self._done}/{self._total} frames  {rate:5.1f} fps  "
                           f"{left} left\x1b[K")
        self._stream.flush()

    def close(self) -> None:
        self._draw()
        self._stream.write("\n")
        self._stream.flush()


def _clock(seconds: float) -> str:
    minutes, secs = divmod(int(round(seconds)), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}" if hours else f"{minutes}:{secs:02d}"
