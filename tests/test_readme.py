"""The README's scene-format table shows every key with the default the code has."""

import dataclasses
import re
import tomllib

from pathlib import Path

from rastercli.scene import Part, Scene, Textures
from tests.helpers import REPO


def table_rows():
    text = (REPO / "README.md").read_text()
    section = text.split("## The scene format", 1)[1].split("\n## ", 1)[0]
    table = None
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 4 or not cells[1].startswith("`"):
            continue
        if cells[0]:
            table = cells[0].strip("`[]")
        yield table, cells[1].strip("`"), cells[2]


def test_every_key_is_listed_once_with_its_default():
    listed = {}
    for table, key, default in table_rows():
        assert (table, key) not in listed
        listed[(table, key)] = default
    scene = Scene()
    expected = set()
    for part in ("render", "camera", "vehicle", "light", "shading"):
        for field in dataclasses.fields(getattr(scene, part)):
            if field.name != "textures":
                expected.add((part, field.name))
    expected |= {("vehicle.textures", f.name) for f in dataclasses.fields(Textures)}
    expected |= {("vehicle.parts", f.name) for f in dataclasses.fields(Part)}
    assert set(listed) == expected
    tables = {"vehicle.parts": Part(Path("part.obj")), "vehicle.textures": scene.vehicle.textures}
    for (table, key), shown in listed.items():
        literal = re.fullmatch(r"`([^`]+)`", shown)
        if literal is None:
            continue  # described in words: the embedded vehicle, position + [0, 0, 1]
        value = tomllib.loads(f"x = {literal.group(1)}")["x"]
        actual = getattr(tables[table] if table in tables else getattr(scene, table), key)
        assert (list(actual) if isinstance(actual, tuple) else actual) == value, (table, key)
