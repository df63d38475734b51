"""Each file of a scene read and hashed once per command.

A command's stages each ask for the scene's files: a bare model's materials are looked up, its
framing is resolved, the renderer loads it, the provenance hashes it. Within
`one_read_per_command()` the first read of a path records the SHA-256 of its bytes, and a later
request for that path gets the digest without reading again, so that a cache keyed by content
(assets.ContentCache) finds what the first read built, and every stage sees the same version of
the file. Outside it (rastercli as a library), every request reads the file, as before.

No numpy here: the CLI opens the scope before `--help` is parsed.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
from pathlib import Path
from typing import Iterator

_digests: dict[str, bytes] | None = None


@contextlib.contextmanager
def one_read_per_command() -> Iterator[None]:
    """The scope of one command; a nested scope is the outer one."""
    global _digests
    if _digests is not None:
        yield
        return
    _digests = {}
    try:
        yield
    finally:
        _digests = None


def read(path: str | Path) -> tuple[bytes, bytes]:
    """The file's bytes and their SHA-256 (32 bytes). Raises OSError (ValueError for a path
    with a NUL byte)."""
    data = Path(path).read_bytes()
    digest = hashlib.sha256(data).digest()
    if _digests is not None:
        _digests[os.path.abspath(path)] = digest
    return data, digest


def known_digest(path: str | Path) -> bytes | None:
    """The SHA-256 this command recorded when it read the file, or None."""
    return None if _digests is None else _digests.get(os.path.abspath(path))


def digest(path: str | Path) -> bytes:
    """The SHA-256 of the file: recorded by this command, or read now."""
    known = known_digest(path)
    return known if known is not None else read(path)[1]
