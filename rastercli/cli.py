"""The command line: parse, call the library, turn errors into exit codes.

Usage errors exit 2 (click's BadParameter); errors in the input (scene, mesh, maps) exit 1 with one
line on stderr. The renderer is imported inside the commands so that `--help` stays instant.
"""

from __future__ import annotations

import contextlib
import math
import shutil
import time
from pathlib import Path
from typing import Callable, Iterator

import click

from rastercli.errors import RastercliError
from rastercli.scene import DATA_DIR, DEFAULT_SCENE_PATH, HANDOUT_MODES, MAX_IMAGE_SIDE, MODES, \
    Scene, load_scene, override

@contextlib.contextmanager
def library_errors() -> Iterator[None]:
    """Turn the library's errors into click's one-line error and exit status 1."""
    try:
        yield
    except RastercliError as exc:
        raise click.ClickException(str(exc)) from None


def parse_size(ctx: click.Context | None, param: click.Parameter | None,
               value: str | None) -> tuple[int, int] | None:
    """--size WxH → (width, height)."""
    if value is None:
        return None
    try:
        width_text, height_text = value.lower().split("x")
        width, height = int(width_text), int(height_text)
    except ValueError:
        raise click.BadParameter(f"must look like 640x480, got {value!r}") from None
    if not (1 <= width <= MAX_IMAGE_SIDE and 1 <= height <= MAX_IMAGE_SIDE):
        raise click.BadParameter(f"each side must be in 1…{MAX_IMAGE_SIDE}, got {value!r}")
    return width, height


def finite_float(ctx: click.Context | None, param: click.Parameter | None,
                 value: float | None) -> float | None:
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"must be a finite number, got {value}")
    return value


def scene_options(allow_all: bool) -> Callable:
    """The options every rendering command shares: the scene and the flags that override it."""
    modes = MODES + (("all",) if allow_all else ())
    mode_help = ("Shading mode (the handout's F7)"
                 + ("; 'all' writes the four handout modes as one labelled 2×2 sheet" if allow_all
                    else "") + ". Default: the scene's.")

    def decorate(command: Callable) -> Callable:
        options = [
            click.argument("scene_path", metavar="[SCENE]", required=False,
                           type=click.Path(exists=True, dir_okay=False, path_type=Path)),
            click.option("--mode", type=click.Choice(modes), help=mode_help),
            click.option("--normal-map/--no-normal-map", default=None,
                         help="Turn the normal map on or off (the handout's F6)."),
            click.option("--rotate/--no-rotate", default=None,
                         help="Turn the vehicle's rotation on or off (the handout's F5)."),
            click.option("--size", metavar="WxH", callback=parse_size,
                         help="Image size in pixels, e.g. 1920x1080. Default: the scene's."),
            click.option("--samples", type=click.Choice(["1", "4", "16"]),
                         help="Samples per pixel (anti-aliasing). Default: the scene's."),
            click.option("--filter", "texture_filter", type=click.Choice(["nearest", "bilinear"]),
                         help="Texture filtering. Default: the scene's."),
        ]
        for option in reversed(options):
            command = option(command)
        return command

    return decorate


def build_scene(scene_path: Path | None, mode: str | None, normal_map: bool | None,
                rotate: bool | None, size: tuple[int, int] | None, samples: str | None = None,
                texture_filter: str | None = None) -> Scene:
    """Load the scene (or the default) and apply the command-line overrides."""
    with library_errors():
        scene = load_scene(scene_path)
        return override(scene, mode=mode, normal_map=normal_map, rotate=rotate, size=size,
                        samples=int(samples) if samples else None, filter=texture_filter)


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="rastercli")
def main() -> None:
    """rastercli: render TOML scenes with an exact software rasterizer.

    A scene names a camera, a vehicle mesh (OBJ) with its diffuse, normal, specular and gloss
    maps, a directional light and a shading mode; see the README for every key. Frames follow the
    render spec to the pixel and do not depend on the number of threads (NUMBA_NUM_THREADS).
    """


@main.command()
@scene_options(allow_all=True)
@click.option("-o", "--output", type=click.Path(path_type=Path),
              help="PNG file to write. Default: <scene name>.png in the current folder.")
@click.option("--time", "t", type=float, default=0.0, show_default=True, callback=finite_float,
              help="Time in seconds: the vehicle has turned by rotation_speed × time.")
def render(scene_path: Path | None, mode: str | None, normal_map: bool | None,
           rotate: bool | None, size: tuple[int, int] | None, samples: str | None,
           texture_filter: str | None, output: Path | None, t: float) -> None:
    """Render one frame of SCENE to a PNG.

    Without SCENE, the embedded default: the course's final-result scene and vehicle.
    """
    from rastercli.output import PNG_SUFFIX, check_writable, contact_sheet, write_png
    from rastercli.pipeline import Renderer, check_buffer_memory

    sheet = mode == "all"
    scene = build_scene(scene_path, None if sheet else mode, normal_map, rotate, size, samples,
                        texture_filter)
    out = output if output is not None else Path(f"{scene.name}{PNG_SUFFIX}")
    if out.suffix.lower() != PNG_SUFFIX:
        raise click.BadParameter(f"must end in {PNG_SUFFIX}, got {str(out)!r}",
                                 param_hint="'-o' / '--output'")
    started = time.perf_counter()
    with library_errors():
        check_writable(out)
        if sheet:
            check_buffer_memory(scene.render.width, scene.render.height, images=len(HANDOUT_MODES))
            images = [Renderer(override(scene, mode=m)).render(t) for m in HANDOUT_MODES]
            image = contact_sheet(images, list(HANDOUT_MODES))
        else:
            image = Renderer(scene).render(t)
        write_png(out, image)
    height, width = image.shape[:2]
    what = "the four handout modes" if sheet else scene.shading.mode
    click.echo(f"wrote {out} ({width}×{height}, {what}, t = {t:g} s) "
               f"in {time.perf_counter() - started:.2f} s")


@main.command()
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
@click.option("--force", is_flag=True, help="Overwrite files of the same names in FOLDER.")
def init(folder: Path, force: bool) -> None:
    """Write the default scene (scene.toml) and its vehicle into FOLDER, to edit."""
    assets = sorted(p for p in DATA_DIR.iterdir() if p.name.startswith("vehicle") and p.is_file())
    targets = [folder / "scene.toml"] + [folder / p.name for p in assets]
    existing = [str(p) for p in targets if p.exists()]
    if existing and not force:
        raise click.ClickException(f"{existing[0]} exists already; use --force to overwrite")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for source, target in zip([DEFAULT_SCENE_PATH] + assets, targets):
            shutil.copyfile(source, target)
    except OSError as exc:
        raise click.ClickException(f"cannot write into {str(folder)!r}: {exc.strerror or exc}")
    click.echo(f"wrote {targets[0]} and {len(assets)} vehicle files; "
               f"render it with: rastercli render {targets[0]}")

