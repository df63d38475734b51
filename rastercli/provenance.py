"""What made a frame, written into the frame: the scene's content, every option that changes
pixels, and rastercli's version.

A scene's making is its values after the command line's overrides (every field of every table:
size, samples, mode, normal map, rotation, ...) with each file it names replaced by the SHA-256 of
the file's bytes, so that a scene moved to another folder makes the same frames and an edited map
does not. The .mtl files the meshes name, and the maps those name, count as the scene's files.
Its digest is the SHA-256 of that, with rastercli's version, as canonical JSON.

A frame file carries the digest and its scene time in a PNG tEXt chunk with the keyword
"rastercli" (PNG spec, 11.3.4.3), as compact JSON: {"making": "<64 hex digits>", "t": 0.1}.
`--resume` keeps a frame only when its chunk is the one this run would write, and `encode` joins
only frames of one making.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from PIL import Image

from rastercli import file_reads
from rastercli.scene import Scene

KEYWORD = "rastercli"
# Fields of Scene that do not change pixels: what the scene is called and where it was read.
_NOT_PIXELS = ("name", "source")


def _version() -> str:
    from rastercli import __version__

    return __version__


def _file_digest(path: Path) -> str:
    try:
        return "sha256:" + file_reads.digest(path).hex()
    except (OSError, ValueError):
        return "unreadable"  # the Renderer reports it when it needs the file


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Path):
        return _file_digest(value)
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    return value


def scene_making(scene: Scene) -> dict[str, Any]:
    """The scene's values with file contents for file names (see the module's docstring)."""
    from rastercli.assets import material_files

    values = _plain(scene)
    for name in _NOT_PIXELS:
        values.pop(name)
    return {"rastercli": _version(), "scene": values,
            "material_files": [_file_digest(path) for path in material_files(scene)]}


def making_digest(making: dict[str, Any]) -> str:
    """64 hex digits: the SHA-256 of the making as canonical JSON."""
    text = json.dumps(making, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def first_difference(expected: dict[str, Any], actual: dict[str, Any], prefix: str = "") -> str:
    """The dotted key of the first value that differs between two makings ("" when equal)."""
    for key in sorted(set(expected) | set(actual)):
        a, b = expected.get(key), actual.get(key)
        if a == b:
            continue
        if isinstance(a, dict) and isinstance(b, dict):
            return first_difference(a, b, f"{prefix}{key}.")
        return f"{prefix}{key}"
    return ""


def frame_text(digest: str, t: float) -> str:
    """The tEXt chunk's text for the frame at scene time t of a making."""
    return json.dumps({"making": digest, "t": t}, separators=(",", ":"))


def read_frame_text(path: Path) -> str | None:
    """The chunk's text of a frame file (None for an image without one), read from the chunks
    before the pixels, where encode_png_fast writes it; raises OSError and Pillow's errors for a
    file that is not an image."""
    with Image.open(path) as image:
        text = image.info.get(KEYWORD)
    return text if isinstance(text, str) else None


def has_making_record(path: Path) -> bool:
    """Whether the file is an image that records what made it: one that rastercli wrote."""
    try:
        text = read_frame_text(path)
    except (OSError, SyntaxError, ValueError):  # not an image Pillow reads: not one of ours
        return False
    return text is not None and parse_frame_text(text) is not None


def parse_frame_text(text: str) -> tuple[str, float] | None:
    """(digest, t) from a chunk's text; None when it is not one that frame_text writes."""
    try:
        value = json.loads(text)
        digest, t = value["making"], value["t"]
    except (ValueError, TypeError, KeyError):
        return None
    if not isinstance(digest, str) or isinstance(t, bool) or not isinstance(t, (int, float)):
        return None
    return digest, float(t)
