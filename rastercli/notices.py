"""One-line notices on stderr about what a reader did not apply (render spec: "said once").

A notice is printed the first time its text comes up in the process and never again, so a file
read for every frame of an animation, or by every part of a vehicle, says it once.
"""

from __future__ import annotations

import sys

_said: set[str] = set()


def say_once(text: str, key: str | None = None) -> None:
    """Print `text` as one line on stderr, unless this process printed it (or another text
    with the same `key`) already."""
    key = text if key is None else key
    if key in _said:
        return
    _said.add(key)
    print(text, file=sys.stderr)
