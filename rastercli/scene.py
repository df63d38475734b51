"""Scene files (TOML, version 1) to frozen, validated dataclasses.

The dataclasses are the one source of truth for keys, defaults and valid ranges: the loader passes
the TOML values straight to them, and each validates its own fields in `__post_init__`, so a scene
changed through `dataclasses.replace` is checked exactly like one read from a file. Field names are
the TOML keys. No numpy math here.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rastercli.errors import SceneError

DATA_DIR = Path(__file__).resolve().parent / "data"
DEFAULT_SCENE_PATH = DATA_DIR / "default.toml"
EMBEDDED_MESH = DATA_DIR / "vehicle.obj"

SCENE_VERSION = 1
MAX_IMAGE_SIDE = 16384
MODES = ("observed-area", "diffuse", "specular", "combined", "depth")
HANDOUT_MODES = ("observed-area", "diffuse", "specular", "combined")  # the F7 cycle
CULL_MODES = ("back", "front", "none")
SAMPLE_COUNTS = (1, 4, 16, 64)  # 64 (8×8) is for reference renders, such as the bench's
SAMPLE_GRIDS = ("regular", "rotated")
TEXTURE_FILTERS = ("nearest", "bilinear")
TEXTURE_KINDS = ("diffuse", "normal", "specular", "gloss")

Vec3 = tuple[float, float, float]


# Field validators: each checks type and range, returns the normalized value, and raises
# SceneError naming the dotted key. Booleans are rejected where numbers are asked for (TOML keeps
# them apart; Python's bool is an int).

def _show(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return repr(value)
    return str(value)


def _integer(key: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise SceneError(key, f"must be an integer, got {_show(value)}")
    if not lo <= value <= hi:
        raise SceneError(key, f"must be in {lo}…{hi}, got {value}")
    return value


def _number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(key, f"must be a number, got {_show(value)}")
    if not math.isfinite(value):
        raise SceneError(key, f"must be a finite number, got {value}")
    return float(value)


def _positive(key: str, value: Any) -> float:
    number = _number(key, value)
    if number <= 0:
        raise SceneError(key, f"must be > 0, got {_show(value)}")
    return number


def _non_negative(key: str, value: Any) -> float:
    number = _number(key, value)
    if number < 0:
        raise SceneError(key, f"must be ≥ 0, got {_show(value)}")
    return number


def _vec3(key: str, value: Any) -> Vec3:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        raise SceneError(key, f"must be a list of 3 numbers, got {_show(value)}")
    return tuple(_number(f"{key}[{i}]", v) for i, v in enumerate(value))  # type: ignore[return-value]


def _color(key: str, value: Any) -> Vec3:
    rgb = _vec3(key, value)
    if not all(0.0 <= c <= 1.0 for c in rgb):
        raise SceneError(key, f"must have every channel in [0, 1], got {list(value)}")
    return rgb


def _boolean(key: str, value: Any) -> bool:
    if not isinstance(value, bool):
        raise SceneError(key, f"must be true or false, got {_show(value)}")
    return value


def _closest(name: str, valid: tuple[str, ...] | list[str]) -> str:
    match = difflib.get_close_matches(name, list(valid), n=1, cutoff=0.5)
    return f" (did you mean {match[0]!r}?)" if match else ""


def _choice(key: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        hint = _closest(value, choices) if isinstance(value, str) else ""
        listed = ", ".join(repr(c) for c in choices)
        raise SceneError(key, f"must be one of {listed}, got {_show(value)}{hint}")
    return value


def _path(key: str, value: Any) -> Path:
    if not isinstance(value, (str, Path)) or not str(value):
        raise SceneError(key, f"must be a file path, got {_show(value)}")
    if "\x00" in str(value):
        raise SceneError(key, "must be a file path without NUL characters")
    return Path(value)


def _set(obj: Any, name: str, value: Any) -> None:
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class RenderSettings:
    """[render]: the image and the rasterizer's global choices."""

    width: int = 640
    height: int = 480
    background: Vec3 = (0.392, 0.392, 0.392)  # the course's 100/255 gray
    cull: str = "back"
    samples: int = 1  # per pixel, box-filtered; 1 is the render spec's pixel-centre sample
    sample_grid: str = "regular"
    filter: str = "nearest"  # texture sampling; nearest is the render spec's

    def __post_init__(self) -> None:
        _set(self, "width", _integer("render.width", self.width, 1, MAX_IMAGE_SIDE))
        _set(self, "height", _integer("render.height", self.height, 1, MAX_IMAGE_SIDE))
        _set(self, "background", _color("render.background", self.background))
        _set(self, "cull", _choice("render.cull", self.cull, CULL_MODES))
        samples = _integer("render.samples", self.samples, 1, max(SAMPLE_COUNTS))
        if samples not in SAMPLE_COUNTS:
            raise SceneError("render.samples", f"must be 1, 4, 16 or 64, got {samples}")
        _set(self, "samples", samples)
        _set(self, "sample_grid", _choice("render.sample_grid", self.sample_grid, SAMPLE_GRIDS))
        _set(self, "filter", _choice("render.filter", self.filter, TEXTURE_FILTERS))

    def sample_offsets(self) -> list[tuple[float, float]]:
        """Sample positions relative to the pixel centre, in pixels.

        regular: a k×k grid (k² = samples). rotated: k² samples each in a row and a column of
        its own (a rotated grid: (i + (j + ½)/k)/k - ½ across, (j + (i + ½)/k)/k - ½ down).
        """
        k = math.isqrt(self.samples)
        if self.samples == 1:
            return [(0.0, 0.0)]
        if self.sample_grid == "regular":
            return [((i + 0.5) / k - 0.5, (j + 0.5) / k - 0.5) for j in range(k) for i in range(k)]
        return [((i + (j + 0.5) / k) / k - 0.5, (j + (i + 0.5) / k) / k - 0.5)
                for j in range(k) for i in range(k)]


@dataclass(frozen=True)
class Camera:
    """[camera]: a pinhole camera; `fov` is the vertical field of view in degrees."""

    position: Vec3 = (0.0, 0.0, 0.0)
    target: Vec3 | None = None  # None: position + (0, 0, 1)
    fov: float = 45.0
    near: float = 0.1
    far: float = 100.0

    def __post_init__(self) -> None:
        _set(self, "position", _vec3("camera.position", self.position))
        if self.target is not None:
            _set(self, "target", _vec3("camera.target", self.target))
        fov = _number("camera.fov", self.fov)
        if not 0.0 < fov < 180.0:
            raise SceneError("camera.fov", f"must be in (0, 180), got {_show(self.fov)}")
        if math.tan(math.radians(fov) / 2.0) == 0.0:
            raise SceneError("camera.fov", f"is too small to project, got {_show(self.fov)}")
        _set(self, "fov", fov)
        _set(self, "near", _positive("camera.near", self.near))
        far = _number("camera.far", self.far)
        if not far > self.near:
            raise SceneError("camera.far", f"must be > camera.near ({self.near}), got {_show(self.far)}")
        if not math.isfinite(far * self.near / (far - self.near)):
            raise SceneError("camera.far", f"camera.near × camera.far overflows, got {_show(self.far)}")
        _set(self, "far", far)
        forward = [t - p for t, p in zip(self.look_at, self.position)]
        length = math.sqrt(sum(c * c for c in forward))
        if length == 0.0:
            raise SceneError("camera.target", "must differ from camera.position")
        # The view basis takes right = cross(+y, forward): undefined when looking straight up or down.
        if math.hypot(forward[0], forward[2]) <= 1e-9 * length:
            raise SceneError("camera.target", "must not be straight above or below camera.position")

    @property
    def look_at(self) -> Vec3:
        """The point looked at: `target`, or one unit along +z from the position."""
        if self.target is not None:
            return self.target
        x, y, z = self.position
        return (x, y, z + 1.0)


@dataclass(frozen=True)
class Textures:
    """[vehicle.textures]: image files; None where the scene gives none."""

    diffuse: Path | None = None
    normal: Path | None = None
    specular: Path | None = None
    gloss: Path | None = None

    def __post_init__(self) -> None:
        for kind in TEXTURE_KINDS:
            value = getattr(self, kind)
            if value is not None:
                _set(self, kind, _path(f"vehicle.textures.{kind}", value))


EMBEDDED_TEXTURES = Textures(**{kind: DATA_DIR / f"vehicle_{kind}.png" for kind in TEXTURE_KINDS})


@dataclass(frozen=True)
class Vehicle:
    """[vehicle]: the mesh, where it stands and how it turns (yaw in radians about +y)."""

    mesh: Path = EMBEDDED_MESH
    position: Vec3 = (0.0, 0.0, 50.0)
    yaw: float = 0.0
    scale: float = 1.0
    rotation_speed: float = 1.0  # radians per second
    rotate: bool = True  # the handout's F5
    turns: int = 0  # whole turns over an animated sequence (negative: the other way); 0: none
    textures: Textures = field(default=EMBEDDED_TEXTURES)

    def __post_init__(self) -> None:
        _set(self, "mesh", _path("vehicle.mesh", self.mesh))
        _set(self, "position", _vec3("vehicle.position", self.position))
        _set(self, "yaw", _number("vehicle.yaw", self.yaw))
        _set(self, "scale", _positive("vehicle.scale", self.scale))
        _set(self, "rotation_speed", _number("vehicle.rotation_speed", self.rotation_speed))
        _set(self, "rotate", _boolean("vehicle.rotate", self.rotate))
        _set(self, "turns", _integer("vehicle.turns", self.turns, -10000, 10000))
        if not isinstance(self.textures, Textures):
            raise SceneError("vehicle.textures", f"must be a table, got {_show(self.textures)}")

    def yaw_at(self, t: float) -> float:
        """The yaw in radians at time t seconds (render spec, "Spaces and matrices")."""
        return self.yaw + self.rotation_speed * t if self.rotate else self.yaw


@dataclass(frozen=True)
class Light:
    """[light]: one directional light; `direction` points from the light into the scene."""

    direction: Vec3 = (0.577, -0.577, 0.577)
    intensity: float = 7.0

    def __post_init__(self) -> None:
        direction = _vec3("light.direction", self.direction)
        if not any(direction):
            raise SceneError("light.direction", "must not be the zero vector")
        _set(self, "direction", direction)
        _set(self, "intensity", _non_negative("light.intensity", self.intensity))

    @property
    def unit_direction(self) -> Vec3:
        # Scaled by the largest component first, so that neither a tiny nor a huge direction
        # under- or overflows on the way to length 1.
        largest = max(abs(c) for c in self.direction)
        scaled = [c / largest for c in self.direction]
        length = math.sqrt(sum(c * c for c in scaled))
        return tuple(c / length for c in scaled)  # type: ignore[return-value]


@dataclass(frozen=True)
class Shading:
    """[shading]: what PixelShading outputs (the handout's F7 mode and F6 normal map)."""

    mode: str = "combined"
    normal_map: bool = True
    shininess: float = 25.0
    ambient: Vec3 = (0.025, 0.025, 0.025)

    def __post_init__(self) -> None:
        _set(self, "mode", _choice("shading.mode", self.mode, MODES))
        _set(self, "normal_map", _boolean("shading.normal_map", self.normal_map))
        _set(self, "shininess", _non_negative("shading.shininess", self.shininess))
        _set(self, "ambient", _vec3("shading.ambient", self.ambient))


@dataclass(frozen=True)
class Scene:
    """A whole scene. `source` is the file it was read from, as named (None when built in code)."""

    render: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera = field(default_factory=Camera)
    vehicle: Vehicle = field(default_factory=Vehicle)
    light: Light = field(default_factory=Light)
    shading: Shading = field(default_factory=Shading)
    name: str = "scene"
    source: Path | None = None

    def texture_path(self, kind: str) -> Path | None:
        return getattr(self.vehicle.textures, kind)


_TABLES: dict[str, type] = {
    "render": RenderSettings,
    "camera": Camera,
    "vehicle": Vehicle,
    "light": Light,
    "shading": Shading,
}


def _keys_of(cls: type) -> list[str]:
    return [f.name for f in dataclasses.fields(cls)]


def _check_keys(table: dict[str, Any], valid: list[str], prefix: str,
                extra: tuple[str, ...] = ()) -> None:
    valid = valid + list(extra)
    for key in table:
        if key not in valid:
            what = "unknown key" if prefix or key in extra or not isinstance(table[key], dict) \
                else "unknown table"
            raise SceneError(f"{prefix}.{key}" if prefix else key, what + _closest(key, valid))


def _build_vehicle(table: dict[str, Any], base: Path) -> Vehicle:
    values = dict(table)
    raw_textures = values.pop("textures", {})
    if not isinstance(raw_textures, dict):
        raise SceneError("vehicle.textures", f"must be a table, got {_show(raw_textures)}")
    _check_keys(raw_textures, _keys_of(Textures), "vehicle.textures")
    if "mesh" in values:
        values["mesh"] = base / _path("vehicle.mesh", values["mesh"])
    resolved = {k: base / _path(f"vehicle.textures.{k}", v) for k, v in raw_textures.items()}
    # The embedded maps go with the embedded mesh only: another mesh has none unless named.
    mesh_is_embedded = Path(values.get("mesh", EMBEDDED_MESH)).resolve() == EMBEDDED_MESH
    if mesh_is_embedded:
        textures = dataclasses.replace(EMBEDDED_TEXTURES, **resolved)
    else:
        textures = Textures(**resolved)
    return Vehicle(**values, textures=textures)


def parse_scene(document: dict[str, Any], base: Path, name: str) -> Scene:
    """Build a Scene from a parsed TOML document; relative paths are taken from `base`."""
    version = document.get("version", SCENE_VERSION)
    if isinstance(version, bool) or version != SCENE_VERSION:
        raise SceneError("version", f"must be {SCENE_VERSION}, got {_show(version)}")
    _check_keys(document, list(_TABLES), "", extra=("version",))
    parts: dict[str, Any] = {}
    for table_name, cls in _TABLES.items():
        table = document.get(table_name, {})
        if not isinstance(table, dict):
            raise SceneError(table_name, f"must be a table, got {_show(table)}")
        if cls is Vehicle:
            _check_keys(table, _keys_of(Vehicle), "vehicle")
            parts[table_name] = _build_vehicle(table, base)
        else:
            _check_keys(table, _keys_of(cls), table_name)
            parts[table_name] = cls(**table)
    return Scene(**parts, name=name)


def load_scene(path: str | Path | None = None) -> Scene:
    """Read and validate a scene file; None gives the embedded default scene.

    Raises SceneError (a RastercliError) naming the file and key of anything wrong.
    """
    scene_path = DEFAULT_SCENE_PATH if path is None else Path(path)
    shown = scene_path.name if path is None else str(path)
    try:
        text = scene_path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise SceneError(None, f"cannot read the scene: {reason}", shown) from None
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(None, f"invalid TOML: {exc}", shown) from None
    name = "default" if path is None else scene_path.stem
    try:
        scene = parse_scene(document, scene_path.resolve().parent, name)
    except SceneError as exc:
        raise exc.with_file(shown) from None
    return dataclasses.replace(scene, source=scene_path)


def override(scene: Scene, *, mode: str | None = None, normal_map: bool | None = None,
             rotate: bool | None = None, size: tuple[int, int] | None = None,
             samples: int | None = None, filter: str | None = None) -> Scene:
    """The scene with command-line overrides applied; None leaves a value as the scene has it."""
    shading, vehicle, render = scene.shading, scene.vehicle, scene.render
    if samples is not None:
        render = dataclasses.replace(render, samples=samples)
    if filter is not None:
        render = dataclasses.replace(render, filter=filter)
    if mode is not None:
        shading = dataclasses.replace(shading, mode=mode)
    if normal_map is not None:
        shading = dataclasses.replace(shading, normal_map=normal_map)
    if rotate is not None:
        vehicle = dataclasses.replace(vehicle, rotate=rotate)
    if size is not None:
        render = dataclasses.replace(render, width=size[0], height=size[1])
    return dataclasses.replace(scene, shading=shading, vehicle=vehicle, render=render)
