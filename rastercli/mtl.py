"""Wavefront material libraries (.mtl) as an OBJ renderer reads them.

What is read, per `newmtl`: the constants `Kd` (diffuse albedo), `Ks` (specular colour) and `Ns`
(the Phong exponent), and the maps `map_Kd`, `map_Ks`, `map_Ns` (gloss) and a tangent-space normal
map given by `norm`, `map_Bump`, `map_bump` or `bump`; and the opacity `d` (or `Tr` = 1 - d) with
its map `map_d` (read from the red channel), which make the material BLEND
(render spec, "glTF 2.0, STL and PLY, as read"). Where a kind is given twice, the later statement
wins. Map options
are parsed; those that would change what the map means (a scale, an offset, clamping, a bump
multiplier other than 1, ...) are refused with an error naming the file and line, since rendering
the map without them would be silently wrong. Other statements (`Ka`, `Ke`, `Ni`, `illum`,
`map_Ka`, `disp`, ...) do not take part in the shading and are skipped. Map paths are relative to
the .mtl file; backslashes count as folder separators.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from rastercli.errors import MeshError

MAP_STATEMENTS = {"map_Kd": "diffuse", "map_Ks": "specular", "map_Ns": "gloss",
                  "norm": "normal", "map_Bump": "normal", "map_bump": "normal", "bump": "normal"}
COLOUR_STATEMENTS = {"Kd": "diffuse", "Ks": "specular"}

# Each option's argument count and the values that leave the map as it is (None: any value).
_NEUTRAL: dict[str, tuple[int, tuple[float | str, ...] | None]] = {
    "-blendu": (1, ("on",)),
    "-blendv": (1, ("on",)),
    "-cc": (1, ("off",)),
    "-clamp": (1, ("off",)),
    "-mm": (2, (0.0, 1.0)),
    "-o": (3, (0.0, 0.0, 0.0)),
    "-s": (3, (1.0, 1.0, 1.0)),
    "-t": (3, (0.0, 0.0, 0.0)),
    "-bm": (1, (1.0,)),
    "-boost": (1, None),  # sharpens mip-mapped filtering only
    "-texres": (1, None),  # a resolution hint for the map's creator
    "-imfchan": (1, ("r",)),  # the gloss map is read from its red channel
}


@dataclass(frozen=True)
class MtlMaterial:
    """One `newmtl`: its constants and map paths by map kind; `line` is where it starts.

    colours: {"diffuse": Kd, "specular": Ks} as (r, g, b); exponent: Ns or None; maps: paths
    resolved against the .mtl's folder; map_lines: the line of each map's statement.
    """

    name: str
    file: str
    line: int
    colours: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    exponent: float | None = None
    maps: dict[str, Path] = field(default_factory=dict)
    map_lines: dict[str, int] = field(default_factory=dict)
    alpha: float | None = None  # d, or 1 - Tr
    alpha_map: Path | None = None  # map_d; its line is map_lines["alpha"]


def _numbers(path: str, line: int, keyword: str, tokens: list[str], low: int,
             high: int) -> list[float]:
    if not low <= len(tokens) <= high:
        count = f"{low}" if low == high else f"{low} to {high}"
        raise MeshError(path, f"'{keyword}' needs {count} numbers, got {len(tokens)}", line)
    try:
        values = [float(t) for t in tokens]
    except ValueError:
        raise MeshError(path, f"'{keyword}' takes numbers, got {' '.join(tokens)!r} (spectral "
                              f"and xyz colours are not read)", line) from None
    if not all(v == v and abs(v) != float("inf") for v in values):
        raise MeshError(path, f"'{keyword}': numbers must be finite", line)
    return values


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _map_file(path: str, line: int, keyword: str, tokens: list[str]) -> str:
    """The file name after a map statement's options; refuses options that change the map."""
    i = 0
    while i < len(tokens) - 1 and tokens[i].startswith("-"):
        option = tokens[i]
        if option not in _NEUTRAL:
            raise MeshError(path, f"'{keyword}' option {option} is not supported", line)
        count, neutral = _NEUTRAL[option]
        if option in ("-o", "-s", "-t"):
            # 1 to 3 numbers, the missing ones neutral; the last token is the file name.
            count = 0
            while count < 3 and i + 1 + count < len(tokens) - 1 \
                    and _is_number(tokens[i + 1 + count]):
                count += 1
        values = tokens[i + 1:i + 1 + count]
        if count == 0 or i + 1 + count >= len(tokens):
            raise MeshError(path, f"'{keyword}' option {option} needs its value"
                                  f"{'s' if count > 1 else ''} and then a file name", line)
        if neutral is not None:
            if isinstance(neutral[0], float):
                parsed = _numbers(path, line, f"{keyword} {option}", values, count, count)
                unchanged = tuple(parsed) == neutral[:count]
            else:
                unchanged = tuple(v.lower() for v in values) == neutral
            if not unchanged:
                shown = " ".join(f"{v:g}" if isinstance(v, float) else v for v in neutral)
                raise MeshError(path, f"'{keyword}' option {option} {' '.join(values)} is not "
                                      f"supported (only {option} {shown}, which leaves the map "
                                      f"as it is)", line)
        i += 1 + count
    if i >= len(tokens) or (i == len(tokens) - 1 and tokens[i] in _NEUTRAL):
        raise MeshError(path, f"'{keyword}' needs a file name", line)
    return " ".join(tokens[i:]).replace("\\", "/")


def parse_mtl(data: bytes, path: str | Path) -> dict[str, MtlMaterial]:
    """A .mtl file's bytes to its materials by name; raises MeshError naming file and line."""
    shown = str(path)
    folder = Path(path).parent
    materials: dict[str, MtlMaterial] = {}
    current: MtlMaterial | None = None
    text = data.decode("latin-1").replace("\r\n", "\n").replace("\r", "\n")
    for number, raw in enumerate(text.split("\n"), start=1):
        tokens = raw.split("#", 1)[0].split()
        if not tokens:
            continue
        keyword, rest = tokens[0], tokens[1:]
        if keyword == "newmtl":
            if not rest:
                raise MeshError(shown, "'newmtl' needs a name", number)
            current = MtlMaterial(" ".join(rest), shown, number)
            materials[current.name] = current
            continue
        read = keyword in COLOUR_STATEMENTS or keyword in MAP_STATEMENTS or \
            keyword in ("Ns", "d", "Tr", "map_d")
        if not read:
            continue
        if current is None:
            raise MeshError(shown, f"'{keyword}' before any 'newmtl'", number)
        if keyword in COLOUR_STATEMENTS:
            values = _numbers(shown, number, keyword, rest, 1, 3)
            rgb = values + [values[0]] * (3 - len(values))  # "Kd r" means r r r
            current.colours[COLOUR_STATEMENTS[keyword]] = (rgb[0], rgb[1], rgb[2])
        elif keyword == "Ns":
            (exponent,) = _numbers(shown, number, keyword, rest, 1, 1)
            if exponent < 0:
                raise MeshError(shown, f"'Ns' must be ≥ 0, got {exponent:g}", number)
            object.__setattr__(current, "exponent", exponent)
        elif keyword in ("d", "Tr"):
            # "d -halo 0.5" is a view-dependent opacity: read as the plain one.
            values = rest[1:] if rest[:1] == ["-halo"] else rest
            (value,) = _numbers(shown, number, keyword, values, 1, 1)
            if not 0.0 <= value <= 1.0:
                raise MeshError(shown, f"'{keyword}' must be in 0…1, got {value:g}", number)
            object.__setattr__(current, "alpha", value if keyword == "d" else 1.0 - value)
        elif keyword == "map_d":
            object.__setattr__(current, "alpha_map",
                               folder / _map_file(shown, number, keyword, rest))
            current.map_lines["alpha"] = number
        else:
            kind = MAP_STATEMENTS[keyword]
            if keyword != "map_Ns" and "-imfchan" in rest[:-1]:
                raise MeshError(shown, f"'{keyword}' option -imfchan is not supported: the map "
                                       f"is read as RGB", number)
            current.maps[kind] = folder / _map_file(shown, number, keyword, rest)
            current.map_lines[kind] = number
    return materials
