"""Write the example models of scenes/models/: four models such as users bring, each one command
from a turntable (`rastercli render scenes/models/boxes/boxes.obj`).

Usage: python scenes/models/make_models.py [OUTDIR]      (default: scenes/models)

  boxes/      one OBJ with an .mtl and three materials whose maps and constants differ
  figure/     a figure of three OBJ files put together by figure.toml ([[vehicle.parts]])
  inside_out/ a sphere whose file normals point inwards (render with vehicle.normals = "smooth")
  speck/      a box 2 cm across, far from its file's origin

The generators are tests/models.py's (the tests make the same models); the output is a pure
function of them, and tests/test_models.py checks the committed text files against it.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
REPO = HERE.parent.parent
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))

from tests.models import write_figure, write_materials_model, write_offset_box, \
    write_sphere  # noqa: E402


def write_all(folder: Path) -> None:
    write_materials_model(folder / "boxes")
    write_figure(folder / "figure")
    sphere = write_sphere(folder / "inside_out" / "inside_out.obj", inward_normals=True)
    (sphere.parent / "smooth.toml").write_text(
        '# The file\'s normals point inwards: lit from outside, the model is black. This scene\n'
        '# recomputes them.\n[camera]\nframe = true\n[vehicle]\nmesh = "inside_out.obj"\n'
        'position = [0.0, 0.0, 0.0]\npivot = "center"\nnormals = "smooth"\n'
        '[vehicle.textures]\ndiffuse = [0.8, 0.5, 0.2]\nspecular = 0.3\ngloss = 1.0\n'
        '[shading]\nnormal_map = false\n')
    write_offset_box(folder / "speck" / "speck.obj")


if __name__ == "__main__":
    write_all(Path(sys.argv[1]) if len(sys.argv) > 1 else HERE)
