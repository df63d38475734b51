"""Video and animated image files through the ffmpeg that imageio-ffmpeg bundles, fed raw frames
by a thread: H.264 MP4, VP9 WebM, GIF and APNG (the last two loop forever); animated WebP, which
loops forever too, has a writer of its own (writers.webp).

Each format is one entry of VIDEO_FORMATS: the ffmpeg muxer, the encoder and its options, and
whether it keeps an alpha channel. RGB frames are fed as rgb24, RGBA frames (straight alpha) as
rgba; a GIF's frames as their palette indices (pal8), which writers.gif maps them to.
"""

from __future__ import annotations

import io
import os
import queue
import re
import subprocess
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from PIL import Image

from rastercli.animate.writers import Writer, lower_priority
from rastercli.animate.writers.gif import PALETTE_ENTRIES, PaletteFrames
from rastercli.errors import RastercliError
from rastercli.output import temporary_file
from rastercli.provenance import parse_frame_text

# x264's "veryfast" preset: at 640×480, 3.6 ms of CPU per frame against 5.0 for the default
# "medium" (the encoder shares the cores with the renderer), and the default turntable came out
# no larger than with "fast" at the same CRF (487 against 498 KiB).
X264_PRESET = "veryfast"
# RGB → Y'CbCr with the BT.709 matrix in limited range, and the stream says so: players that
# would guess BT.601 for an untagged small video show the same colours as those that guess BT.709.
_BT709 = ("scale=out_color_matrix=bt709:out_range=tv,format={pix_fmt},"
          "setparams=color_primaries=bt709:color_trc=bt709:colorspace=bt709:range=tv")
# GIF: one palette for the whole sequence, so colours do not flicker from frame to frame, made by
# palettegen from a sample of the frames (PALETTE_SAMPLE, spread over the sequence: all of them
# when there are no more) before the first frame is encoded, so that each frame is mapped to it
# as it arrives instead of after the last. Floyd–Steinberg error diffusion: it only adds noise
# where a colour is not in the palette, so flat areas stay flat, and it hides the banding of
# smooth shading. Measured on the default 6 s turntable at 640×480 with a palette of every
# frame: Floyd–Steinberg 1660 KiB, PSNR 55.0 dB against the frames, mean |change between frames
# − the frames' own| 0.068; ordered (Bayer, scale 2) 2090 KiB, 34.3 dB, 0.101, with a visible
# crosshatch on the flat background, since it dithers even the colours the palette holds; no
# dithering 1568 KiB, 55.9 dB, 0.063, but bands on gradients a palette cannot cover. Pixels under
# half opacity become the palette's transparent entry; each frame replaces the previous whole.
# Only the rectangle of pixels that changed since the previous frame is mapped and dithered again,
# the rest keeps the previous frame's indices: a still background does not shimmer with the error
# diffused from a moving model. The mapping is writers.gif's (ffmpeg's paletteuse, which made the
# same choices, took 1.5–1.8 times its CPU), and ffmpeg is given palette indices to compress.
PALETTE_SAMPLE = 16
_GIF_PALETTE = "palettegen=stats_mode=full:reserve_transparent={alpha}"


def palette_sample(frames: list[int]) -> list[int]:
    """The frames whose colours make a GIF's palette: PALETTE_SAMPLE of them spread evenly
    over the sequence, first and last included (every frame of a shorter one)."""
    if len(frames) <= PALETTE_SAMPLE:
        return list(frames)
    step = (len(frames) - 1) / (PALETTE_SAMPLE - 1)
    return [frames[round(i * step)] for i in range(PALETTE_SAMPLE)]


@dataclass(frozen=True)
class VideoFormat:
    """How ffmpeg writes one kind of file: its muxer, the output options, whether frames may
    keep an alpha channel, and the --crf range and default (None: no --crf)."""

    muxer: str
    alpha: bool
    crf_range: tuple[int, int] | None = None
    default_crf: int | None = None
    even_size: bool = False  # 4:2:0 chroma needs even sides: odd ones are padded

    def output_options(self, channels: int, crf: int | None) -> list[str]:
        if self.muxer == "mp4":
            return ["-vf", _BT709.format(pix_fmt="yuv420p"), "-c:v", "libx264",
                    "-preset", X264_PRESET, "-crf", str(crf), "-movflags", "+faststart"]
        if self.muxer == "webm":
            # Constant quality (-b:v 0), row-based multithreading. VP9 codes alpha as a second
            # stream at the colour's quality, and a lossy alpha leaves halos (on the default
            # turntable at CRF 31: 10 % of the model's pixels not opaque, 0.8 % of the rest not
            # transparent), so with alpha the video is lossless (about 3.4 times the size).
            pix_fmt = "yuva420p" if channels == 4 else "yuv420p"
            quality = ["-lossless", "1"] if channels == 4 else ["-crf", str(crf), "-b:v", "0"]
            return ["-vf", _BT709.format(pix_fmt=pix_fmt), "-c:v", "libvpx-vp9", *quality,
                    "-row-mt", "1", "-deadline", "good", "-cpu-used", "4"]
        if self.muxer == "gif":  # frames of palette indices (writers.gif)
            return ["-c:v", "gif", "-loop", "0"]
        return ["-c:v", "apng", "-pred", "mixed", "-plays", "0"]  # lossless, every filter tried


VIDEO_FORMATS = {
    # x264's CRF: 0 lossless … 51 worst; 18 is visually lossless for most content. VP9's: 0 … 63,
    # 31 is the quality libvpx's documentation suggests for constant-quality encoding.
    ".mp4": VideoFormat("mp4", alpha=False, crf_range=(0, 51), default_crf=18, even_size=True),
    ".webm": VideoFormat("webm", alpha=True, crf_range=(0, 63), default_crf=31, even_size=True),
    ".gif": VideoFormat("gif", alpha=True),
    ".webp": VideoFormat("webp", alpha=True),  # written by writers.webp, not by ffmpeg
    ".apng": VideoFormat("apng", alpha=True),
}


def video_writer(path: Path, width: int, height: int, fps: float, channels: int = 3,
                 crf: int | None = None, on_frame: Callable[[int], None] | None = None,
                 sample: list[np.ndarray] | None = None, record: str | None = None) -> Writer:
    """The writer of a VIDEO_FORMATS file (by the path's extension): VideoWriter's arguments;
    an animated WebP is written by WebPWriter, every other format by ffmpeg."""
    if path.suffix.lower() == ".webp":
        from rastercli.animate.writers.webp import WebPWriter

        return WebPWriter(path, width, height, fps, channels, on_frame)
    return VideoWriter(path, width, height, fps, channels, crf, on_frame, sample, record)


def has_video_record(path: Path) -> bool:
    """Whether path is a video whose comment is a making record (provenance.parse_frame_text):
    one that rastercli wrote (VideoWriter's `record`). Asks ffmpeg for the file's tags."""
    try:
        made = subprocess.run([ffmpeg_executable(), "-v", "error", "-i", str(path), "-f",
                               "ffmetadata", "-"], capture_output=True, stdin=subprocess.DEVNULL,
                              start_new_session=True)
    except (OSError, RastercliError):
        return False
    for line in made.stdout.decode("utf-8", "replace").splitlines():
        if line.startswith("comment="):
            # ffmetadata escapes = ; # \ and newlines with a backslash.
            text = re.sub(r"\\(.)", r"\1", line.removeprefix("comment="))
            return made.returncode == 0 and parse_frame_text(text) is not None
    return False


def decode_png(data: bytes) -> np.ndarray:
    """An (H, W, 3) RGB or (H, W, 4) RGBA uint8 array from PNG bytes."""
    with Image.open(io.BytesIO(data)) as image:
        return np.asarray(image.convert("RGBA" if "A" in image.mode else "RGB"))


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


class VideoWriter(Writer):
    """Encodes frames into one file of a VIDEO_FORMATS format (by the path's extension) through
    ffmpeg, at `fps` frames per second.

    The file is written to a temporary file beside `path` and renamed to `path` by `close()` once
    ffmpeg has finished it; `abort()` (or an exception inside `with`) stops ffmpeg and deletes the
    temporary, so an earlier file at `path` survives a failed run. Frames are (height, width,
    channels) uint8; in formats that need even sides, odd widths and heights are padded by
    repeating the last column or row. `on_frame(frame)` is called once a frame is handed to the
    encoder. A GIF needs `sample`, the frames of palette_sample, for its palette. `record`: the
    making record of the first frame (provenance.frame_text), kept as the video's comment where
    the format has one (MP4, WebM), so that has_video_record knows the file as rastercli's.
    """

    def __init__(self, path: Path, width: int, height: int, fps: float, channels: int = 3,
                 crf: int | None = None, on_frame: Callable[[int], None] | None = None,
                 sample: list[np.ndarray] | None = None, record: str | None = None):
        self.path = path
        self.width, self.height, self.channels = width, height, channels
        self._on_frame = on_frame
        video_format = VIDEO_FORMATS[path.suffix.lower()]
        if channels == 4 and not video_format.alpha:
            raise RastercliError(f"{path.suffix} has no alpha channel: cannot write "
                                 f"transparent frames to {str(path)!r}")
        executable = ffmpeg_executable()
        try:
            fd, self._temporary = temporary_file(path)
        except OSError as exc:
            raise RastercliError(f"cannot write {str(path)!r}: {exc.strerror or exc}") from None
        os.close(fd)
        video_width, video_height = (even_size(width, height) if video_format.even_size
                                     else (width, height))
        self._pad = ((0, video_height - height), (0, video_width - width), (0, 0))
        crf = video_format.default_crf if crf is None else crf
        size = ["-s", f"{video_width}x{video_height}"]
        raw = ["-f", "rawvideo", "-pix_fmt", "rgba" if channels == 4 else "rgb24", *size]
        self._to_palette: PaletteFrames | None = None
        if video_format.muxer == "gif":
            try:
                self._to_palette = PaletteFrames(
                    _make_palette(executable, raw, sample or [], channels, path), channels)
            except BaseException:
                self._temporary.unlink(missing_ok=True)
                raise
            raw = ["-f", "rawvideo", "-pix_fmt", "pal8", *size]
        command = [
            executable, "-hide_banner", "-loglevel", "error", "-y",
            *raw, "-framerate", repr(float(fps)), "-i", "pipe:0",
            "-an", *video_format.output_options(channels, crf),
            *(["-metadata", f"comment={record}"] if record is not None else []),
            "-f", video_format.muxer, str(self._temporary),
        ]
        # ffmpeg's messages go to an unnamed file (nothing to clean up after a crash); its own
        # session keeps a terminal's Ctrl-C away from it, so that this process decides what stays.
        self._log = tempfile.TemporaryFile()
        self._process: subprocess.Popen | None = None
        try:
            self._process = subprocess.Popen(command, stdin=subprocess.PIPE,
                                             stdout=subprocess.DEVNULL, stderr=self._log,
                                             start_new_session=True)
            lower_priority(self._process.pid)  # before it starts its encoding threads
            self._queue: queue.Queue[bytes | np.ndarray | None] = queue.Queue(maxsize=2)
            self._feed_error: BaseException | None = None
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
        if self._to_palette is not None:
            lower_priority()  # mapping to the palette is encoding: it runs as ffmpeg does
        while (data := self._queue.get()) is not None:
            try:
                if self._to_palette is not None:
                    data = self._to_palette.frame(data)
                stdin.write(data)
            except OSError as exc:  # ffmpeg died: the error is reported from its own words
                self._feed_error = exc
                return
            except BaseException as exc:  # a failure here: ffmpeg must not wait for more
                self._feed_error = exc
                self._process.kill()
                return

    def add_image(self, frame: int, image: np.ndarray) -> None:
        if image.shape != (self.height, self.width, self.channels):
            raise RastercliError(f"frame {frame} is {image.shape[1]}×{image.shape[0]}×"
                                 f"{image.shape[2]}, but the video is {self.width}×{self.height}×"
                                 f"{self.channels}")
        if self._pad != ((0, 0), (0, 0), (0, 0)):
            image = np.pad(image, self._pad, mode="edge")
        if self._to_palette is not None:  # mapped in the feeder thread: a copy of its own
            self._put(np.array(image, dtype=np.uint8, order="C", copy=True))
        else:
            self._put(np.ascontiguousarray(image, dtype=np.uint8).tobytes())
        if self._on_frame is not None:
            self._on_frame(frame)

    def add_png(self, frame: int, data: bytes) -> None:
        self.add_image(frame, decode_png(data))

    def _put(self, data: bytes | None) -> None:
        while True:
            if self._feed_error is not None or not self._feeder.is_alive():
                self._process.wait()
                if not isinstance(self._feed_error, (OSError, type(None))):
                    raise self._feed_error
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


def _make_palette(executable: str, raw: list[str], sample: list[np.ndarray], channels: int,
                  path: Path) -> np.ndarray:
    """A GIF palette, its 256 entries (256, 4) RGBA uint8, made by palettegen from the sample
    frames, (H, W, channels) uint8 each, given to ffmpeg as `raw` says; ffmpeg writes the
    palette's 16×16 image to a pipe, so there is no file to clean up."""
    if not sample:
        raise ValueError("a GIF needs a sample of its frames for the palette")
    command = [executable, "-hide_banner", "-loglevel", "error", "-y", *raw, "-i", "pipe:0",
               "-vf", _GIF_PALETTE.format(alpha=int(channels == 4)), "-frames:v", "1",
               "-f", "rawvideo", "-pix_fmt", "rgba", "pipe:1"]
    frames = b"".join(np.ascontiguousarray(frame, dtype=np.uint8).tobytes() for frame in sample)
    try:
        made = subprocess.run(command, input=frames, capture_output=True, start_new_session=True)
    except OSError as exc:
        raise RastercliError(f"cannot start ffmpeg ({executable}): {exc}") from None
    if made.returncode != 0 or len(made.stdout) != PALETTE_ENTRIES * 4:
        lines = made.stderr.decode("utf-8", "replace").strip().splitlines()
        why = lines[-1] if lines else (f"exit status {made.returncode}" if made.returncode
                                       else f"{len(made.stdout)} bytes of palette, not "
                                            f"{PALETTE_ENTRIES * 4}")
        raise RastercliError(f"ffmpeg could not make the palette of {str(path)!r}: {why}")
    return np.frombuffer(made.stdout, np.uint8).reshape(PALETTE_ENTRIES, 4).copy()
