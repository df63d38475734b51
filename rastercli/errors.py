"""The library's exception types.

Every error a user can cause is a `RastercliError`; its message is one line that names the file
(and the key or line number) it comes from. The CLI prints it and exits with status 1.
Every type survives pickling (a Dask worker's error reaches the client that way), so each
rebuilds itself from the arguments it was made with.
"""

from __future__ import annotations

from pathlib import Path


class RastercliError(Exception):
    """Base of every error caused by the input rather than by a bug."""


class SceneError(RastercliError):
    """A scene value is wrong: knows the scene file (when there is one) and the dotted key."""

    def __init__(self, key: str | None, message: str, file: str | Path | None = None):
        self.key = key
        self.message = message
        self.file = file
        super().__init__(str(self))

    def with_file(self, file: str | Path | None) -> "SceneError":
        return SceneError(self.key, self.message, file)

    def __reduce__(self):
        return type(self), (self.key, self.message, self.file)

    def __str__(self) -> str:
        parts = [str(p) for p in (self.file, self.key) if p is not None]
        return ": ".join(parts + [self.message])


class MeshError(RastercliError):
    """An OBJ file cannot be read: names the file and, for a malformed statement, the line."""

    def __init__(self, file: str | Path, message: str, line: int | None = None):
        self.file = file
        self.message = message
        self.line = line
        where = f"{file}:{line}" if line is not None else str(file)
        super().__init__(f"{where}: {message}")

    def __reduce__(self):
        return type(self), (self.file, self.message, self.line)


class AssetError(RastercliError):
    """A texture or other input file is missing or unreadable."""


class RenderError(RastercliError):
    """A frame cannot be rendered as asked (for example, buffers that do not fit in memory)."""
