"""Where frames go: one video or animated image file, or one PNG file per frame named by a
pattern."""

from __future__ import annotations

import os
import re
import string
from dataclasses import dataclass
from pathlib import Path

from rastercli.animate.writers.video import VIDEO_FORMATS
from rastercli.output import PNG_SUFFIX, check_writable

VIDEO_SUFFIX = ".mp4"  # the default output
DEFAULT_FRAME_NAME = "frame_####.png"


@dataclass(frozen=True)
class VideoFile:
    """One file holding the whole sequence: .mp4, .webm, .gif, .webp or .apng (VIDEO_FORMATS)."""

    path: Path

    @property
    def has_alpha(self) -> bool:
        """Whether the format keeps an alpha channel (all but MP4)."""
        return VIDEO_FORMATS[self.path.suffix.lower()].alpha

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
    """What OUT names: a video file (an extension of VIDEO_FORMATS), a folder of
    frame_0000.png … (an existing folder or a path ending in /), or a frame file pattern with
    #### or {frame:04d}. None: <scene_name>.mp4 here.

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
    if path.suffix.lower() in VIDEO_FORMATS:
        return VideoFile(path)
    what = f"extension {path.suffix!r}" if path.suffix else "OUT without an extension"
    raise ValueError(f"unknown {what} in {text!r}: write to a {'/'.join(VIDEO_FORMATS)} file, "
                     f"a folder (end it in /) or a pattern like frames/####.png")


def check_output(target: VideoFile | FrameFiles) -> None:
    """Raise RastercliError unless the target can be written (checked before any work): the
    rule of output.check_writable, for the video file or for the frame files' folder."""
    check_writable(target.path if isinstance(target, VideoFile)
                   else target.path_of(0))
