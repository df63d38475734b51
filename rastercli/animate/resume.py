"""What a run finds already on disk: temporaries a killed run left, and frames --resume keeps."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Iterable

from PIL import Image

from rastercli.output import temporary_target
from rastercli.provenance import read_frame_text

_MODES = {3: "RGB", 4: "RGBA"}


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


def is_made_as(path: Path, width: int, height: int, channels: int, text: str) -> bool:
    """Whether path holds a whole PNG of this size and number of channels that decodes and
    carries exactly this provenance text (what --resume keeps; see rastercli.provenance)."""
    try:
        if read_frame_text(path) != text:
            return False
        with Image.open(path) as image:
            if (image.format != "PNG" or image.size != (width, height)
                    or image.mode != _MODES[channels]):
                return False
            image.load()
        return True
    except (OSError, SyntaxError, ValueError, Image.DecompressionBombError):
        return False
