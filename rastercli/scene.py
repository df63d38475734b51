"""Scene files (TOML, version 1) to frozen, validated dataclasses.

The dataclasses are the one source of truth for keys, defaults and valid ranges: the loader passes
the TOML values straight to them, and each validates its own fields in `__post_init__`, so a scene
changed through `dataclasses.replace` is checked exactly like one read from a file. Field names are
the TOML keys. No numpy math here.
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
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
DEFAULT_BACKGROUND = (0.392, 0.392, 0.392)  # the course's 100/255 gray
SAMPLE_COUNTS = (1, 4, 16, 64)
MSAA_COUNTS = (1, 2, 4, 8)  # 64 (8×8) is for reference renders, such as the bench's
SAMPLE_GRIDS = ("regular", "rotated")
TEXTURE_FILTERS = ("nearest", "bilinear", "trilinear", "anisotropic")
MAX_ANISOTROPY = 16  # the most probes anisotropic filtering takes, and its default
SPECULAR_AA = ("none", "toksvig")
MAX_LOD_BIAS = 4.0  # |render.lod_bias| at most: 16 times finer or coarser
COMPAT_MODES = ("none", "course")  # rastercli.compat.DIFFERENCES says what each changes
TEXTURE_KINDS = ("diffuse", "normal", "specular", "gloss")
PIVOTS = ("origin", "center")
NORMAL_SOURCES = ("file", "smooth", "flat")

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
    background: Vec3 = DEFAULT_BACKGROUND
    cull: str = "back"
    samples: int = 1  # per pixel, box-filtered; 1 is the render spec's pixel-centre sample
    sample_grid: str = "regular"
    filter: str = "nearest"  # texture sampling; nearest is the render spec's
    max_anisotropy: int = MAX_ANISOTROPY  # the most probes of filter = "anisotropic"
    lod_bias: float = 0.0  # added to the mipmap level of detail (trilinear, anisotropic)
    specular_aa: str = "none"  # "toksvig": the Phong exponent from the filtered normal's length
    # RGBA output with straight alpha; `background = "transparent"` sets it (and leaves the
    # default gray as the colour for formats without alpha).
    transparent: bool = False
    msaa: int = 1  # multisamples: coverage and depth at this many positions, shaded once
    # With msaa: shade a triangle at the mean of the samples it covers, not the pixel centre.
    centroid: bool = False
    compat: str = "none"  # "course": the course framework's differences from the render spec

    def __post_init__(self) -> None:
        _set(self, "width", _integer("render.width", self.width, 1, MAX_IMAGE_SIDE))
        _set(self, "height", _integer("render.height", self.height, 1, MAX_IMAGE_SIDE))
        if self.background == "transparent":
            _set(self, "transparent", True)
            _set(self, "background", DEFAULT_BACKGROUND)
        _set(self, "background", _color("render.background", self.background))
        _set(self, "transparent", _boolean("render.transparent", self.transparent))
        msaa = _integer("render.msaa", self.msaa, 1, max(MSAA_COUNTS))
        if msaa not in MSAA_COUNTS:
            raise SceneError("render.msaa", f"must be 1, 2, 4 or 8, got {msaa}")
        if msaa > 1 and self.samples > 1:
            raise SceneError("render.msaa", f"cannot be combined with render.samples = "
                                            f"{self.samples}: use one or the other")
        _set(self, "msaa", msaa)
        _set(self, "centroid", _boolean("render.centroid", self.centroid))
        _set(self, "cull", _choice("render.cull", self.cull, CULL_MODES))
        samples = _integer("render.samples", self.samples, 1, max(SAMPLE_COUNTS))
        if samples not in SAMPLE_COUNTS:
            raise SceneError("render.samples", f"must be 1, 4, 16 or 64, got {samples}")
        _set(self, "samples", samples)
        _set(self, "sample_grid", _choice("render.sample_grid", self.sample_grid, SAMPLE_GRIDS))
        _set(self, "filter", _choice("render.filter", self.filter, TEXTURE_FILTERS))
        _set(self, "max_anisotropy", _integer("render.max_anisotropy", self.max_anisotropy, 1,
                                              MAX_ANISOTROPY))
        lod_bias = _number("render.lod_bias", self.lod_bias)
        if not -MAX_LOD_BIAS <= lod_bias <= MAX_LOD_BIAS:
            raise SceneError("render.lod_bias", f"must be in [-{MAX_LOD_BIAS:g}, "
                                                f"{MAX_LOD_BIAS:g}], got {lod_bias:g}")
        _set(self, "lod_bias", float(lod_bias))
        _set(self, "specular_aa", _choice("render.specular_aa", self.specular_aa, SPECULAR_AA))
        _set(self, "compat", _choice("render.compat", self.compat, COMPAT_MODES))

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
    frame: bool = False  # true: position, target, near and far are placed to frame the vehicle
    elevation: float = 15.0  # degrees above the vehicle's centre, when framing
    margin: float = 0.1  # share of each half of the frame left free, when framing
    # true: the model stays still and the camera goes round it, about the vertical through
    # vehicle.position, by -rotation_speed × t (the light stays where it is in the world)
    orbit: bool = False

    def __post_init__(self) -> None:
        _set(self, "frame", _boolean("camera.frame", self.frame))
        _set(self, "orbit", _boolean("camera.orbit", self.orbit))
        elevation = _number("camera.elevation", self.elevation)
        if not -90.0 < elevation < 90.0:
            raise SceneError("camera.elevation", f"must be in (-90, 90), got {_show(elevation)}")
        _set(self, "elevation", elevation)
        margin = _number("camera.margin", self.margin)
        if not 0.0 <= margin <= 0.9:
            raise SceneError("camera.margin", f"must be in [0, 0.9], got {_show(margin)}")
        _set(self, "margin", margin)
        _set(self, "position", _vec3("camera.position", self.position))
        if self.target is not None:
            _set(self, "target", _vec3("camera.target", self.target))
        fov = _number("camera.fov", self.fov)
        if not 0.0 < fov < 180.0:
            raise SceneError("camera.fov", f"must be in (0, 180), got {_show(self.fov)}")
        # The projection holds 1/(tan(fov/2)·aspect): finite even for the narrowest image.
        tangent = math.tan(math.radians(fov) / 2.0)
        if tangent == 0.0 or not math.isfinite(MAX_IMAGE_SIDE / tangent):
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


def _map_or_constant(key: str, kind: str, value: Any) -> Path | Vec3:
    """A map's file, or a constant: [r, g, b] or one number for all three (not for normal)."""
    if isinstance(value, (str, Path)):
        return _path(key, value)
    if kind == "normal":
        raise SceneError(key, f"must be an image file, got {_show(value)} (without a normal map, "
                              f"set shading.normal_map = false)")
    if isinstance(value, (list, tuple)):
        rgb = _vec3(key, value)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        rgb = (_number(key, value),) * 3
    else:
        raise SceneError(key, f"must be a file path, [r, g, b] or a number, got {_show(value)}")
    if any(c < 0.0 for c in rgb):
        raise SceneError(key, f"must not be negative, got {_show(value)}")
    return rgb  # type: ignore[return-value]


@dataclass(frozen=True)
class Textures:
    """[vehicle.textures]: per kind an image file, a constant (r, g, b) in the map's own units,
    or None where the scene gives neither. They apply to every material of the vehicle."""

    diffuse: Path | Vec3 | None = None
    normal: Path | None = None
    specular: Path | Vec3 | None = None
    gloss: Path | Vec3 | None = None

    def __post_init__(self) -> None:
        for kind in TEXTURE_KINDS:
            value = getattr(self, kind)
            if value is not None:
                _set(self, kind, _map_or_constant(f"vehicle.textures.{kind}", kind, value))

    def given(self) -> dict[str, Path | Vec3]:
        """The kinds this table gives, with their values."""
        return {k: getattr(self, k) for k in TEXTURE_KINDS if getattr(self, k) is not None}


EMBEDDED_TEXTURES = Textures(**{kind: DATA_DIR / f"vehicle_{kind}.png" for kind in TEXTURE_KINDS})


@dataclass(frozen=True)
class Part:
    """One [[vehicle.parts]] entry: a mesh moved by `offset` (in the OBJ file's own coordinates,
    so z as the file has it) with maps that override its materials' for this part only."""

    mesh: Path
    offset: Vec3 = (0.0, 0.0, 0.0)
    textures: Textures = field(default_factory=Textures)

    def __post_init__(self) -> None:
        _set(self, "mesh", _path("vehicle.parts.mesh", self.mesh))
        _set(self, "offset", _vec3("vehicle.parts.offset", self.offset))
        if not isinstance(self.textures, Textures):
            raise SceneError("vehicle.parts.textures",
                             f"must be a table, got {_show(self.textures)}")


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
    # The point the vehicle turns about: "origin" (the file's), "center" (of its bounding box,
    # found when the mesh is read) or a point in the OBJ file's own coordinates.
    pivot: str | Vec3 = "origin"
    normals: str = "file"  # "file" (smooth where the file has none), "smooth" or "flat"
    parts: tuple[Part, ...] = ()  # several meshes instead of `mesh`

    def __post_init__(self) -> None:
        _set(self, "mesh", _path("vehicle.mesh", self.mesh))
        if isinstance(self.pivot, str):
            _set(self, "pivot", _choice("vehicle.pivot", self.pivot, PIVOTS))
        elif isinstance(self.pivot, (list, tuple)):
            _set(self, "pivot", _vec3("vehicle.pivot", self.pivot))
        else:
            raise SceneError("vehicle.pivot", f"must be \"origin\", \"center\" or [x, y, z], "
                                              f"got {_show(self.pivot)}")
        _set(self, "normals", _choice("vehicle.normals", self.normals, NORMAL_SOURCES))
        if not isinstance(self.parts, (list, tuple)) or \
                not all(isinstance(p, Part) for p in self.parts):
            raise SceneError("vehicle.parts", "must be an array of tables ([[vehicle.parts]])")
        _set(self, "parts", tuple(self.parts))
        _set(self, "position", _vec3("vehicle.position", self.position))
        _set(self, "yaw", _number("vehicle.yaw", self.yaw))
        _set(self, "scale", _positive("vehicle.scale", self.scale))
        _set(self, "rotation_speed", _number("vehicle.rotation_speed", self.rotation_speed))
        _set(self, "rotate", _boolean("vehicle.rotate", self.rotate))
        _set(self, "turns", _integer("vehicle.turns", self.turns, -10000, 10000))
        if not isinstance(self.textures, Textures):
            raise SceneError("vehicle.textures", f"must be a table, got {_show(self.textures)}")

    def pieces(self) -> tuple[Part, ...]:
        """The meshes the vehicle is made of: its parts, or `mesh` as the one part."""
        return self.parts or (Part(self.mesh),)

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
        """The image file [vehicle.textures] names for a kind; None for a constant or nothing."""
        value = getattr(self.vehicle.textures, kind)
        return value if isinstance(value, Path) else None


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


def _build_textures(raw: Any, key: str, base: Path) -> dict[str, Path | Vec3]:
    """A textures table's values: files taken from `base`, constants as they are."""
    if not isinstance(raw, dict):
        raise SceneError(key, f"must be a table, got {_show(raw)}")
    _check_keys(raw, _keys_of(Textures), key)
    values = {k: _map_or_constant(f"{key}.{k}", k, v) for k, v in raw.items()}
    return {k: base / v if isinstance(v, Path) else v for k, v in values.items()}


def _build_part(raw: Any, index: int, base: Path) -> Part:
    key = f"vehicle.parts[{index}]"
    if not isinstance(raw, dict):
        raise SceneError(key, f"must be a table, got {_show(raw)}")
    _check_keys(raw, _keys_of(Part), key)
    if "mesh" not in raw:
        raise SceneError(f"{key}.mesh", "is required: the part's OBJ file")
    values = dict(raw)
    textures = Textures(**_build_textures(values.pop("textures", {}), f"{key}.textures", base))
    try:
        return Part(mesh=base / _path(f"{key}.mesh", values.pop("mesh")),
                    textures=textures, **values)
    except SceneError as exc:
        raise SceneError(str(exc.key).replace("vehicle.parts", key, 1), exc.message) from None


def _build_vehicle(table: dict[str, Any], base: Path) -> Vehicle:
    values = dict(table)
    resolved = _build_textures(values.pop("textures", {}), "vehicle.textures", base)
    raw_parts = values.pop("parts", [])
    if not isinstance(raw_parts, list):
        raise SceneError("vehicle.parts", "must be an array of tables ([[vehicle.parts]])")
    if raw_parts and "mesh" in values:
        raise SceneError("vehicle.mesh", "cannot be given with [[vehicle.parts]]: name each "
                                         "mesh in its part")
    parts = tuple(_build_part(raw, i, base) for i, raw in enumerate(raw_parts))
    if "mesh" in values:
        values["mesh"] = base / _path("vehicle.mesh", values["mesh"])
    # The embedded maps go with the embedded mesh only: another mesh has none unless named.
    mesh_is_embedded = not parts and \
        Path(values.get("mesh", EMBEDDED_MESH)).resolve() == EMBEDDED_MESH
    if mesh_is_embedded:
        textures = dataclasses.replace(EMBEDDED_TEXTURES, **resolved)
    else:
        textures = Textures(**resolved)
    return Vehicle(**values, textures=textures, parts=parts)


# Placed by camera.frame = true: giving them as well would be contradictory.
_FRAMED_KEYS = ("position", "target", "near", "far")


def _build_camera(table: dict[str, Any]) -> Camera:
    if table.get("frame") is True:
        given = [k for k in _FRAMED_KEYS if k in table]
        if given:
            raise SceneError(f"camera.{given[0]}", "is placed by camera.frame = true: give "
                                                   "either camera.frame or " +
                             ", ".join(f"camera.{k}" for k in given))
    return Camera(**table)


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
        elif cls is Camera:
            _check_keys(table, _keys_of(Camera), "camera")
            parts[table_name] = _build_camera(table)
        else:
            _check_keys(table, _keys_of(cls), table_name)
            if table_name == "render" and table.get("background") == "transparent" \
                    and table.get("transparent") is False:
                raise SceneError("render.transparent", 'is false, but render.background = '
                                                       '"transparent": remove one of the two')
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


def _toml_value(value: Any, folder: Path) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, Path):
        # Relative to the scene where the two share a folder below the root; else absolute.
        target, base = os.path.abspath(value), os.path.abspath(folder)
        common = Path(os.path.commonpath([target, base]))
        shared = common != Path(common.anchor)
        return json.dumps(Path(os.path.relpath(target, base) if shared else target).as_posix())
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v, folder) for v in value) + "]"
    return repr(float(value)) if isinstance(value, float) else str(value)


def scene_to_toml(scene: Scene, folder: Path, header: str = "",
                  commented: dict[str, dict[str, Any]] | None = None) -> str:
    """The scene as a TOML file in `folder` that loads back to the same scene: every key with its
    value (a framing camera without the keys it places), paths relative to the folder. `header`
    goes first, as comment lines; `commented` gives keys by table to write, after the table's
    own, as commented-out lines."""
    lines = [f"# {line}".rstrip() for line in header.splitlines()] + [f"version = {SCENE_VERSION}"]

    def table(name: str, obj: Any, skip: tuple[str, ...] = ()) -> None:
        lines.extend(["", f"[{name}]"])
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            if f.name not in skip and value is not None:
                lines.append(f"{f.name} = {_toml_value(value, folder)}")
        lines.extend(f"# {key} = {_toml_value(value, folder)}"
                     for key, value in (commented or {}).get(name, {}).items())

    for name in _TABLES:
        part = getattr(scene, name)
        if name == "camera" and part.frame:
            table(name, part, skip=_FRAMED_KEYS)
            continue
        if name != "vehicle":
            table(name, part)
            continue
        table(name, part, skip=("textures", "parts") + (("mesh",) if part.parts else ()))
        if part.textures.given():
            table("vehicle.textures", part.textures)
        for piece in part.parts:
            lines.extend(["", "[[vehicle.parts]]"])
            lines.append(f"mesh = {_toml_value(piece.mesh, folder)}")
            lines.append(f"offset = {_toml_value(piece.offset, folder)}")
            if piece.textures.given():
                lines.append("textures = { " + ", ".join(
                    f"{k} = {_toml_value(v, folder)}" for k, v in piece.textures.given().items())
                    + " }")
    return "\n".join(lines) + "\n"


def _given(**values):
    """The keyword arguments that are not None."""
    return {name: value for name, value in values.items() if value is not None}


def override(scene: Scene, *, mode: str | None = None, normal_map: bool | None = None,
             rotate: bool | None = None, size: tuple[int, int] | None = None,
             samples: int | None = None, filter: str | None = None,
             msaa: int | None = None, compat: str | None = None,
             max_anisotropy: int | None = None, specular_aa: str | None = None,
             lod_bias: float | None = None, centroid: bool | None = None,
             background: Vec3 | str | None = None,
             elevation: float | None = None, orbit: bool | None = None,
             textures: dict[str, Path | Vec3] | None = None) -> Scene:
    """The scene with command-line overrides applied; None leaves a value as the scene has it.

    background: (r, g, b) or "transparent"; elevation frames the camera from that many degrees
    (camera.frame = true); textures: maps or constants by kind for every material of every part,
    before anything the scene or the .mtl files give.
    """
    shading, vehicle, render, camera = scene.shading, scene.vehicle, scene.render, scene.camera
    transparent = None if background is None else background == "transparent"
    width, height = size if size is not None else (None, None)
    # One replace per table: each validates its fields once, on the values they end up with.
    render = dataclasses.replace(render, **_given(
        samples=samples, msaa=msaa, filter=filter, max_anisotropy=max_anisotropy,
        specular_aa=specular_aa, lod_bias=lod_bias, centroid=centroid, compat=compat,
        background=background,
        transparent=transparent, width=width, height=height))
    shading = dataclasses.replace(shading, **_given(mode=mode, normal_map=normal_map))
    camera = dataclasses.replace(camera, **_given(
        frame=True if elevation is not None else None, elevation=elevation, orbit=orbit))
    if rotate is not None:
        vehicle = dataclasses.replace(vehicle, rotate=rotate)
    if textures:
        vehicle = dataclasses.replace(
            vehicle, textures=dataclasses.replace(vehicle.textures, **textures),
            parts=tuple(dataclasses.replace(part, textures=dataclasses.replace(
                part.textures, **dict.fromkeys(textures))) for part in vehicle.parts))
    return dataclasses.replace(scene, shading=shading, vehicle=vehicle, render=render,
                               camera=camera)
