"""The command line: parse, call the library, turn errors into exit codes.

Usage errors exit 2 (click's BadParameter); errors in the input (scene, mesh, maps) exit 1 with one
line on stderr. The renderer is imported inside the commands so that `--help` stays instant.
"""

from __future__ import annotations

import atexit
import contextlib
import importlib
import math
import os
import shutil
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Iterator

import click

from rastercli import kernel_cache
from rastercli.errors import RastercliError, SceneError
from rastercli.file_reads import one_read_per_command
from rastercli.scene import DATA_DIR, DEFAULT_SCENE_PATH, HANDOUT_MODES, MAX_IMAGE_SIDE, MODES, \
    Scene, load_scene, override
from rastercli.stages import CommandClock, process_started

if TYPE_CHECKING:
    from rastercli.pipeline import Renderer


def check_output_path(path: Path) -> None:
    """The rule of every command's -o: missing folders are created; a path that cannot be
    written (a file on the way, a folder not writable) is a usage error, exit 2."""
    from rastercli.output import check_writable

    try:
        check_writable(path)
    except RastercliError as exc:
        raise click.BadParameter(str(exc), param_hint="'-o' / '--output'") from None


@contextlib.contextmanager
def library_errors() -> Iterator[None]:
    """Turn the library's errors into click's one-line error and exit status 1."""
    try:
        yield
    except RastercliError as exc:
        raise click.ClickException(str(exc)) from None


def warn_if_never_in_view(renderer: Renderer, times: list[float], consequence: str) -> None:
    """One line on stderr when the model is outside the view at every one of `times`: once for
    a whole sequence, since a turntable may leave the view for a while. The exit status stays 0."""
    if not any(renderer.in_view(t) for t in times):
        click.echo("warning: the model is outside the view (behind the camera, past camera.far "
                   f"or beyond an image edge) {consequence}", err=True)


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


MSAA_OPTION = click.option(
    "--msaa", type=click.Choice(["1", "2", "4", "8"]),
    help="Multisamples per pixel: coverage and depth at this many positions, each triangle "
         "shaded once per pixel (not with --samples > 1). Default: the scene's.")


def parse_map(ctx: click.Context, param: click.Parameter,
              value: str | None) -> Path | tuple[float, float, float] | None:
    """--diffuse/--normal/--specular/--gloss: an image file, or R,G,B (or one number for all
    three) in the map's own units, as [vehicle.textures] takes them."""
    from rastercli.scene import Textures

    if value is None:
        return None
    kind = param.name
    try:
        numbers = tuple(float(v) for v in value.split(","))
    except ValueError:
        numbers = None
    if numbers is None:
        path = Path(value)
        if not path.is_file():
            raise click.BadParameter(f"{value!r} is not a file" + (
                "" if kind == "normal" else ", nor R,G,B such as 0.8,0.2,0.2"))
        return path
    if kind == "normal" or len(numbers) not in (1, 3):
        raise click.BadParameter("must be an image file" + (
            "" if kind == "normal" else f" or R,G,B (or one number), got {value!r}"))
    try:
        return getattr(Textures(**{kind: numbers if len(numbers) == 3 else numbers[0]}), kind)
    except RastercliError as exc:
        raise click.BadParameter(str(exc).split(": ", 1)[-1]) from None


def parse_background(ctx: click.Context, param: click.Parameter,
                     value: str | None) -> str | tuple[float, float, float] | None:
    """--background R,G,B (each in [0, 1]) or transparent."""
    if value is None or value == "transparent":
        return value
    try:
        rgb = tuple(float(v) for v in value.split(","))
    except ValueError:
        rgb = ()
    if len(rgb) != 3 or not all(0.0 <= c <= 1.0 for c in rgb):
        raise click.BadParameter(f"must be R,G,B with each in [0, 1], such as 0,0,1, or "
                                 f"transparent, got {value!r}")
    return rgb


def scene_options(allow_all: bool) -> Callable:
    """The options every rendering command shares: the scene and the flags that override it."""
    modes = MODES + (("all",) if allow_all else ())
    mode_help = ("Shading mode" + ("; 'all' writes the four modes observed-area, diffuse, "
                                   "specular and combined as one labelled 2×2 sheet"
                                   if allow_all else "") + ". Default: the scene's.")

    def map_option(kind: str, what: str) -> Callable:
        constant = "" if kind == "normal" else " or R,G,B (one number: all three)"
        return click.option(f"--{kind}", kind, metavar="FILE" + ("" if kind == "normal"
                                                                 else "|R,G,B"),
                            callback=parse_map,
                            help=f"The {what} of every material: an image file{constant}, "
                                 f"before the scene's and the .mtl's.")

    def decorate(command: Callable) -> Callable:
        options = [
            click.argument("scene_path", metavar="[SCENE]", required=False,
                           type=click.Path(exists=True, dir_okay=False, path_type=Path)),
            click.option("--mode", type=click.Choice(modes), help=mode_help),
            click.option("--normal-map/--no-normal-map", default=None,
                         help="Turn the normal map on or off."),
            click.option("--rotate/--no-rotate", default=None,
                         help="Turn the model's rotation (or, with --orbit, the camera's) on "
                              "or off."),
            click.option("--size", metavar="WxH", callback=parse_size,
                         help="Image size in pixels, e.g. 1920x1080. Default: the scene's."),
            click.option("--samples", type=click.Choice(["1", "4", "16", "64"]),
                         help="Samples per pixel (supersampling: the whole pipeline at each, "
                              "box-filtered). Default: the scene's."),
            click.option("--filter", "texture_filter",
                         type=click.Choice(["nearest", "bilinear", "trilinear", "anisotropic"]),
                         help="Texture filtering. Default: the scene's."),
            click.option("--max-anisotropy", "max_anisotropy", type=click.IntRange(1, 16),
                         help="The most probes of --filter anisotropic along a pixel's "
                              "footprint (render.max_anisotropy). Default: the scene's (16)."),
            click.option("--lod-bias", "lod_bias", metavar="B", callback=finite_float,
                         type=click.FloatRange(-4.0, 4.0),
                         help="Add B to the mipmap level of detail of --filter trilinear and "
                              "anisotropic: < 0 is sharper (render.lod_bias). Default: the "
                              "scene's (0)."),
            click.option("--specular-aa", "specular_aa", type=click.Choice(["none", "toksvig"]),
                         help="Specular anti-aliasing: toksvig widens the Phong highlight where "
                              "the filtered normal map's normals spread (render.specular_aa). "
                              "Default: the scene's (none)."),
            MSAA_OPTION,
            click.option("--centroid/--no-centroid", default=None,
                         help="With --msaa: shade each triangle at the mean of the samples it "
                              "covers in a pixel instead of the pixel centre, so that its "
                              "attributes are never extrapolated past its edges "
                              "(render.centroid). Default: the scene's (off)."),
            map_option("diffuse", "diffuse map (albedo)"),
            map_option("normal", "tangent-space normal map"),
            map_option("specular", "specular map (colour)"),
            map_option("gloss", "gloss map (a factor of shading.shininess)"),
            click.option("--background", metavar="R,G,B|transparent",
                         callback=parse_background,
                         help="Background colour, each channel in [0, 1] as in the scene, or "
                              "transparent (RGBA frames). Default: the scene's."),
            click.option("--elevation", metavar="DEG", callback=finite_float,
                         type=click.FloatRange(-90.0, 90.0, min_open=True, max_open=True),
                         help="Frame the model's whole turn from DEG degrees above its centre "
                              "(camera.frame = true with this camera.elevation), whatever "
                              "camera the scene has."),
            click.option("--orbit/--no-orbit", default=None,
                         help="The camera goes round the still model instead of the model "
                              "turning (camera.orbit): once per turn, at rotation_speed; the "
                              "light stays in the world. Default: the scene's."),
        ]
        for option in reversed(options):
            command = option(command)
        return command

    return decorate


def build_scene(scene_path: Path | None, mode: str | None, normal_map: bool | None,
                rotate: bool | None, size: tuple[int, int] | None, samples: str | None = None,
                texture_filter: str | None = None, msaa: str | None = None,
                compat: str | None = None, sheet: bool = False,
                **model_options) -> tuple[Scene, list[str]]:
    """Load the scene (or the default, or a scene made for a bare model file), apply the command-line
    overrides and resolve what needs the mesh (a "center" pivot, a framed camera); with it, the
    notes on what the materials lack and what lies beside a bare model, for say_notes once the
    command's checks have passed. `sheet`: for the four modes of --mode all; model_options: the
    map flags, background, elevation and orbit."""
    from rastercli.assets import resolve_scene, scene_for_mesh
    from rastercli.model_files import beside_hints, material_notes_for
    from rastercli.model_formats import is_model_file, unsupported
    from rastercli.scene import TEXTURE_KINDS, Textures

    textures = {kind: value for kind in TEXTURE_KINDS
                if (value := model_options.pop(kind, None)) is not None}
    with library_errors():
        if scene_path is not None and not is_model_file(scene_path) \
                and scene_path.suffix.lower() not in ("", ".toml"):
            raise SceneError(None, unsupported(scene_path), scene_path)
        if scene_path is not None and is_model_file(scene_path):
            scene, notes = scene_for_mesh(scene_path, Textures(**textures))
            overridden = {"mode": mode if not sheet else "all", "normal_map": normal_map}
            said = [note for what, note in notes.items() if overridden[what] is None]
            said += beside_hints(scene_path, scene)
        else:
            scene, said = load_scene(scene_path), []
        scene = override(scene, mode=mode, normal_map=normal_map, rotate=rotate, size=size,
                          samples=int(samples) if samples else None, filter=texture_filter,
                          msaa=int(msaa) if msaa else None, compat=compat, textures=textures,
                          **model_options)
        said += material_notes_for(scene, HANDOUT_MODES if sheet else (scene.shading.mode,))
        return resolve_scene(scene), [f"{scene_path or 'default scene'}: {note}" for note in said]


def say_notes(scene: Scene, notes: list[str], modes: tuple[str, ...]) -> None:
    """Say build_scene's notes on stderr, when the maps that rendering the scene in these modes
    reads can all be read: a command that fails on one says its error alone, not notes about a
    scene it did not render. The maps read here stay in the assets' caches for the renderer."""
    from rastercli.assets import load_vehicle
    from rastercli.model_files import maps_needed_in

    if not notes:
        return
    with library_errors():  # in a Renderer's order of kinds: the same first error
        load_vehicle(scene, maps_needed_in(scene, modes))
    # On a terminal, over the line of the loading stage (_Progress).
    erase = "\r\x1b[K" if sys.stderr.isatty() else ""
    for note in notes:
        click.echo(f"{erase}{note}", err=True)
        erase = ""


# When the command is a process of its own (run), its clock starts with the process.
_PROCESS_STARTED: float | None = None


def run() -> None:
    """The `rastercli` command and `python -m rastercli`: main, in a process of its own."""
    global _PROCESS_STARTED
    _PROCESS_STARTED = process_started()
    _skip_numba_blas_probe()
    try:
        main()
    except SystemExit as exc:
        status = exc.code
    else:
        status = 0
    _exit_without_finalizing(status)


def _exit_without_finalizing(status: int | str | None) -> None:
    """End the process as SystemExit(status) would, but without Python's finalization: freeing
    every module's objects (numba's and LLVM's among them) took 0.5-1 s after the summary line
    on a busy 2-core host, time the summary could not count. Exit handlers still run."""
    if status is not None and not isinstance(status, int):
        click.echo(status, err=True)
        status = 1
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(status or 0)


def _skip_numba_blas_probe() -> None:
    """numba's first compile or cache load imports scipy.linalg, where scipy is installed, only
    to learn whether it may offer linear algebra in compiled code: 0.12 s of a 0.95 s warm
    render. rastercli's kernels use none, so in the command's own process that probe is made to
    fail at once (scipy.linalg is hidden while numba's module makes it, then importable again).
    Not done for rastercli as a library: numba would lose linear algebra in the caller's process.
    """
    if "scipy.linalg" in sys.modules:
        return
    sys.modules["scipy.linalg"] = None  # an import of it now fails at once
    try:
        importlib.import_module("numba.np.arraymath")  # its probe runs on import
    finally:
        del sys.modules["scipy.linalg"]


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="rastercli")
@click.pass_context
def main(ctx: click.Context) -> None:
    """rastercli: render TOML scenes with an exact software rasterizer.

    A scene names a camera, a vehicle mesh (OBJ, glTF, STL or PLY) with its diffuse, normal,
    specular and gloss maps, a directional light and a shading mode; see the README for every
    key. Frames follow the render spec to the pixel and do not depend on the number of threads
    (NUMBA_NUM_THREADS).
    """
    ctx.with_resource(one_read_per_command())
    ctx.meta["rastercli.started"] = _PROCESS_STARTED or time.perf_counter()


def command_clock() -> CommandClock:
    """The clock of the command being run, started with its process (or with main)."""
    meta = click.get_current_context().meta
    return CommandClock(meta.get("rastercli.started", time.perf_counter()))


@main.command()
@scene_options(allow_all=True)
@click.option("-o", "--output", type=click.Path(path_type=Path),
              help="PNG file to write; missing folders are created. Default: <scene name>.png "
                   "in the current folder.")
@click.option("--time", "t", type=float, default=0.0, show_default=True, callback=finite_float,
              help="Time in seconds: the model (or, with --orbit, the camera) has turned by "
                   "rotation_speed × time.")
@click.option("--buffers", "buffers_dir", metavar="DIR", type=click.Path(path_type=Path),
              help="Also write the frame's buffers into DIR as .npy files: depth, triangle, "
                   "coverage, and for what the mode interpolates normal, uv, tangent, and color "
                   "(float, after MaxToOne, before rounding). Shapes and dtypes: README, "
                   "\"Inside a frame\". Not with --mode all.")
@click.option("--compat", type=click.Choice(["none", "course"]),
              help="course: the course framework's four differences from the render spec "
                   "(truncating 8-bit, the binormal without handedness, per-face tangents, "
                   "culling at the near plane instead of clipping), to match a render made the "
                   "handout's way. Default: the scene's render.compat, \"none\".")
def render(scene_path: Path | None, mode: str | None, normal_map: bool | None,
           rotate: bool | None, size: tuple[int, int] | None, samples: str | None,
           texture_filter: str | None, msaa: str | None, output: Path | None, t: float,
           buffers_dir: Path | None, compat: str | None, **model_options) -> None:
    """Render one frame of SCENE to a PNG.

    Without SCENE, the embedded default: the course's final-result scene and vehicle. SCENE may
    be a model (.obj, .gltf, .glb, .stl, .ply) instead: it is shown with its materials, framed at
    every angle of its turn, in the richest mode its materials allow (`rastercli init DIR --mesh
    MODEL` writes that scene out to edit). A render never replaces a file it reads, and the
    default output name never replaces a file that rastercli did not make.
    """
    from rastercli.assets import input_files
    from rastercli.output import PNG_SUFFIX, check_default_replaceable, check_not_an_input, \
        check_writable, contact_sheet, write_png
    from rastercli.pipeline import Renderer, check_buffer_memory
    from rastercli.provenance import KEYWORD, frame_text, making_digest, scene_making

    progress = _Progress(False, command_clock())
    progress.stage("load", f"loading {scene_path or 'the default scene'}…")
    sheet = mode == "all"
    scene, notes = build_scene(scene_path, None if sheet else mode, normal_map, rotate, size,
                               samples, texture_filter, msaa, compat, sheet=sheet,
                               **model_options)
    out = output if output is not None else Path(f"{scene.name}{PNG_SUFFIX}")
    if out.suffix.lower() != PNG_SUFFIX:
        raise click.BadParameter(f"must end in {PNG_SUFFIX}, got {str(out)!r}",
                                 param_hint="'-o' / '--output'")
    check_output_path(out)
    try:
        check_not_an_input([out], input_files(scene))
        if output is None:
            check_default_replaceable(out)
    except RastercliError as exc:
        raise click.BadParameter(str(exc), param_hint="'-o' / '--output'") from None
    if buffers_dir is not None:
        if sheet:
            raise click.BadParameter("needs one mode, not --mode all", param_hint="'--buffers'")
        try:
            check_writable(buffers_dir / "depth.npy")
        except RastercliError as exc:
            raise click.BadParameter(str(exc), param_hint="'--buffers'") from None
    say_notes(scene, notes, HANDOUT_MODES if sheet else (scene.shading.mode,))
    with library_errors():
        if sheet:
            check_buffer_memory(scene.render.width, scene.render.height, images=len(HANDOUT_MODES))
            scenes = [override(scene, mode=m) for m in HANDOUT_MODES]
            renderers = [Renderer(s) for s in scenes]
            progress.stage("render", "rendering (kernels compile on first use)…")
            image = contact_sheet([r.render(t) for r in renderers], list(HANDOUT_MODES))
            # What made the sheet: the making of each of its four frames.
            making = {"sheet": [scene_making(s) for s in scenes]}
            text = {KEYWORD: frame_text(making_digest(making), t)}
        else:
            renderers = [Renderer(scene)]
            progress.stage("render", "rendering (kernels compile on first use)…")
            if buffers_dir is None:
                image = renderers[0].render(t)
            else:
                from rastercli.buffers import frame_buffers, write_buffers

                frame = renderers[0].render_frame(t, count_coverage=True, float_color=True)
                image = frame.image
                write_buffers(buffers_dir, frame_buffers(renderers[0], frame, t))
            # As the frame at t of `animate` carries it (rastercli.provenance).
            text = {KEYWORD: frame_text(making_digest(scene_making(scene)), t)}
        progress.stage("write", f"writing {out}…")
        write_png(out, image, text)
    progress.close()
    height, width = image.shape[:2]
    what = "observed-area, diffuse, specular and combined" if sheet else scene.shading.mode
    warn_if_never_in_view(renderers[0], [t], f"at t = {t:g} s: {out} shows only the background")
    clock = progress.clock
    click.echo(f"wrote {out} ({width}×{height}, {what}, t = {t:g} s) "
               f"in {clock.seconds():.2f} s ({clock.breakdown()})")


@main.command()
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
@click.option("--mesh", "mesh_path", metavar="MODEL",
              type=click.Path(exists=True, dir_okay=False, path_type=Path),
              help="Write a scene.toml for this model (.obj with its .mtl and maps, .gltf, "
                   ".glb, .stl or .ply, where they are) "
                   "instead of the default scene and vehicle; no file of the model is copied.")
@click.option("--force", is_flag=True,
              help="Replace FOLDER/scene.toml if it exists. init never replaces any other "
                   "file: a vehicle.obj or vehicle_*.png already in FOLDER that differs from "
                   "the template's is refused, with or without --force.")
def init(folder: Path, mesh_path: Path | None, force: bool) -> None:
    """Write a scene to edit into FOLDER: the default scene (scene.toml) with a copy of its
    vehicle, or with --mesh a scene.toml that shows MODEL framed.

    Every file is checked before any is written, and all are written or none.
    """
    from rastercli.output import temporary_file

    scene_file = folder / "scene.toml"
    if mesh_path is None:
        assets = sorted(p for p in DATA_DIR.iterdir()
                        if p.name.startswith("vehicle") and p.is_file())
        files = {scene_file: DEFAULT_SCENE_PATH.read_bytes()}
        files.update({folder / p.name: p.read_bytes() for p in assets})
    else:
        from rastercli.model_files import init_scene_text

        with library_errors():
            text = init_scene_text(mesh_path, folder.resolve() if folder.exists() else
                                   Path.cwd() / folder)
        files = {scene_file: text.encode()}
    # The template's own files already there are left as they are; anything else of theirs is
    # the user's, and is never replaced.
    kept = [p for p in files if p != scene_file and p.is_file() and p.read_bytes() == files[p]]
    theirs = [p for p in files if p != scene_file and p.exists() and p not in kept]
    replaced = [scene_file] if scene_file.exists() else []
    if theirs:
        named = ", ".join(str(p) for p in replaced + theirs)
        raise click.ClickException(
            f"{named} exist already; init never replaces "
            f"{', '.join(p.name for p in theirs)}, which differ from the template's files: "
            f"use another folder")
    if replaced and (not force or scene_file.is_dir()):
        raise click.ClickException(f"{scene_file} exists already; use --force to overwrite")
    for path in kept:
        del files[path]
    created = not folder.exists()
    temporaries: list[Path] = []
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for path, data in files.items():
            fd, temporary = temporary_file(path)
            temporaries.append(temporary)
            with open(fd, "wb") as handle:
                handle.write(data)
        for temporary, path in zip(temporaries, files):
            temporary.replace(path)
    except OSError as exc:
        for temporary in temporaries:
            temporary.unlink(missing_ok=True)
        if created:
            shutil.rmtree(folder, ignore_errors=True)
        raise click.ClickException(f"cannot write into {str(folder)!r}: {exc.strerror or exc}")
    what = (f"for {mesh_path}" if mesh_path is not None
            else f"and {len(files) - 1} vehicle files" if len(files) > 1 else "")
    click.echo(f"wrote {scene_file} {what}".rstrip()
               + f"; render it with: rastercli render {scene_file}")


@main.command()
@click.argument("scene_path", metavar="[SCENE]", required=False,
                type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--frames", type=click.IntRange(2, 10000), default=60, show_default=True,
              help="Frames timed per configuration (each at a distinct time, 1/30 s apart).")
@click.option("--error-frames", type=click.IntRange(1, 1000), default=8, show_default=True,
              help="Frames whose error against the ground truth is measured.")
@click.option("--size", metavar="WxH", callback=parse_size, help="Image size. Default: the scene's.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write every number (and the machine, threads, versions) as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False, path_type=Path),
              help="Write time against error as a PNG, the Pareto front marked (needs matplotlib).")
@click.option("--scaling", is_flag=True,
              help="Also time against triangle count (subdivided to about 1M) and resolution.")
@click.option("--startup", is_flag=True,
              help="Also time whole processes: a cold render, warm renders, the import floor.")
@click.option("--llvmpipe", "llvmpipe_path", type=click.Path(exists=True, dir_okay=False,
                                                             path_type=Path),
              help="Add the OpenGL (Mesa llvmpipe) comparison written by "
                   "`python tests/gl_timing.py --json FILE` to the table and the JSON.")
@MSAA_OPTION
def bench(scene_path: Path | None, frames: int, error_frames: int, size: tuple[int, int] | None,
          json_path: Path | None, plot_path: Path | None, scaling: bool, startup: bool,
          llvmpipe_path: Path | None, msaa: str | None) -> None:
    """Measure speed against error for SCENE (default: the embedded scene).

    For 1, 4 and 16 samples per pixel and multisampling 2, 4 and 8, with each texture filter
    (and each precision, where there is a choice): the median and minimum ms per frame (steady
    state), the error against a ground truth of 64 samples, bilinear, float64 (RMSE, PSNR, mean
    FLIP when flip-evaluator is installed) and the temporal error (RMSE of the frame-to-frame
    change against the truth's); then the time per stage and per shading mode of the default
    configuration. A missing map or matplotlib (for --plot) fails before any work.
    """
    from rastercli.bench import (format_table, require_matplotlib, run_bench, write_json,
                                 write_plot)
    from rastercli.output import check_writable

    scene, notes = build_scene(scene_path, None, None, None, size, msaa=msaa)
    with library_errors():
        for path in (json_path, plot_path):
            if path is not None:
                check_writable(path)
        if plot_path is not None:
            require_matplotlib()
    say_notes(scene, notes, (scene.shading.mode,))
    with library_errors():
        result = run_bench(scene, frames=frames, error_frames=error_frames, scaling=scaling,
                           startup=startup, llvmpipe=llvmpipe_path,
                           progress=lambda line: click.echo(line, err=True))
        click.echo(format_table(result))
        if json_path is not None:
            write_json(result, json_path)
            click.echo(f"wrote {json_path}")
        if plot_path is not None:
            write_plot(result, plot_path)
            click.echo(f"wrote {plot_path}")


def positive_finite(ctx: click.Context | None, param: click.Parameter | None,
                    value: float | None) -> float | None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise click.BadParameter(f"must be a number > 0, got {value:g}")
    return value


# A terminal's line while the kernels compile: the first render after an install, and after a
# change of rastercli or numba; numba's cache has them for every later run.
COMPILING = "compiling the kernels for this machine (once: numba's cache keeps them)…"


class _Progress:
    """What a terminal shows on stderr while a command runs (nothing on a pipe, nor with
    --quiet), and the clock of the command's stages. Each stage's line replaces the one before;
    click's bar shows the frames this run renders, the frames per second and the time left, and
    once the last frame is in, what is still being finished."""

    def __init__(self, quiet: bool, clock: CommandClock, frames_stage: str = "render"):
        self.hidden = quiet or not sys.stderr.isatty()
        self.clock = clock
        self._frames_stage = frames_stage  # what the frames' bar times
        self.bar: click.progressbar | None = None
        self._started = 0.0
        self._line = False  # a stage's line is on the terminal
        self._finishing = ""
        # An error ends the command anywhere: the terminal's line is cleared before its message.
        click.get_current_context().call_on_close(self.close)
        kernel_cache.when_compiling(self.compiling)

    def _write(self, text: str) -> None:
        sys.stderr.write(text)
        sys.stderr.flush()

    def stage(self, name: str, message: str) -> None:
        """Begin a stage; on a terminal, its message replaces the previous stage's."""
        self.clock.begin(name)
        if not self.hidden:
            # The first message starts where the cursor is, so that a bar's first \r returns
            # to the start of that same line. \x1b[K erases what a longer message left.
            self._write(("\r" if self._line else "") + message + "\x1b[K")
            self._line = True

    def compiling(self) -> None:
        """On a terminal, while the kernels compile (the first run on a machine), say so: over
        a stage's line, or over the frames' bar (a GIF's kernel compiles as its first frame is
        encoded), which the next frame draws again."""
        if not self.hidden:
            self._write(("\r" if self._line or self.bar is not None else "") + COMPILING
                        + "\x1b[K")
            self._line = self.bar is None

    def start(self, kept: int, total: int) -> None:
        self.clock.begin(self._frames_stage)
        if self._line and not self.hidden:
            self._write("\x1b[2K")  # the bar's \r then draws on an empty line
            self._line = False
        label = f"{kept} kept, rendering" if kept else "rendering"
        self._started = time.perf_counter()
        self.bar = click.progressbar(length=total - kept, label=label, show_pos=True,
                                     show_eta=False, item_show_func=self._info, info_sep=" ",
                                     bar_template="%(label)s [%(bar)s] %(info)s", width=28,
                                     file=sys.stderr, hidden=self.hidden)
        self.bar.__enter__()

    def _info(self, _item: object) -> str:
        """After the position: frames per second so far, and click's estimate of the time left;
        then what is being finished."""
        bar = self.bar
        elapsed = time.perf_counter() - self._started
        rate = bar.pos / elapsed if bar is not None and elapsed > 0 else 0.0
        left = bar.format_eta() if bar is not None and bar.eta_known else "--:--:--"
        return f"frames  {rate:5.1f} fps  {left} left{self._finishing}"

    def frame(self, frame: int) -> None:
        if self.bar is not None:
            self.bar.update(1)

    def finishing(self, what: object) -> None:
        """Every frame is in; `what` (a file or folder) is being finished."""
        self.clock.begin("finish")
        if self.bar is not None:
            self._finishing = f", finishing {what}…"
            self.bar.render_progress()

    def close(self) -> None:
        kernel_cache.when_compiling(None)
        if self.bar is not None:
            self.bar.__exit__(None, None, None)
            self.bar = None
        if self._line and not self.hidden:
            self._write("\r\x1b[K")
            self._line = False


@contextlib.contextmanager
def _interruptible(progress: _Progress, what_remains: Callable[[], str]) -> Iterator[None]:
    """Ctrl-C: end the progress line, say what remains, exit 130 (the shell's 128 + SIGINT)."""
    try:
        yield
    except KeyboardInterrupt:
        progress.close()
        click.echo(f"interrupted: {what_remains()}", err=True)
        raise click.exceptions.Exit(130) from None
    finally:
        progress.close()


def check_crf(crf: int | None, suffix: str | None) -> None:
    """--crf applies to MP4 (x264's 0…51) and WebM (VP9's 0…63) only."""
    from rastercli.animate.writers.video import VIDEO_FORMATS

    if crf is None:
        return
    video_format = VIDEO_FORMATS.get(suffix or "")
    if video_format is None or video_format.crf_range is None:
        raise click.BadParameter("applies to MP4 and WebM output only", param_hint="'--crf'")
    low, high = video_format.crf_range
    if not low <= crf <= high:
        raise click.BadParameter(f"must be in {low}…{high} for {suffix}, got {crf}",
                                 param_hint="'--crf'")


_VIDEO_HELP = ("a video: .mp4 (H.264, yuv420p, no alpha), .webm (VP9, with alpha when the "
               "background is transparent), or an animated .gif (one palette for the whole "
               "sequence, Floyd–Steinberg dithering), .webp or .apng, which loop forever; odd sides of "
               "an .mp4 or .webm are padded to even by repeating the last column or row")


@main.command()
@scene_options(allow_all=False)
@click.option("--seconds", type=float, required=True, callback=positive_finite,
              help="Length of the whole sequence: round(seconds × fps) frames, frame i at "
                   "t = i / fps.")
@click.option("--fps", type=float, default=30.0, show_default=True, callback=positive_finite,
              help="Frames per second.")
@click.option("--turns", type=click.IntRange(-10000, 10000),
              help="Whole turns of the model (or, with --orbit, of the camera) over the sequence, for a seamless loop: the "
                   "rotation speed becomes 2π·N·fps / frames, so the frame after the last would "
                   "be the first (negative: the other way). Replaces rotation_speed; with "
                   "--no-rotate (rotate = false) nothing turns. 0: use rotation_speed. "
                   "Default: the scene's vehicle.turns.")
@click.option("-o", "--output", metavar="OUT",
              help=f"Where the frames go: {_VIDEO_HELP}; a folder, or a path ending in /, for "
                   "frame_0000.png, frame_0001.png, …; or a PNG pattern with #### or "
                   "{frame:04d} for the frame number, e.g. renders/car_####.png. Missing "
                   "folders are created. Default: <scene name>.mp4 in the current folder.")
@click.option("--frames", "frame_range", metavar="START:END[:STEP]",
              help="Render only these frames of the sequence, END excluded. Numbers are global, "
                   "so runs of 0:90 and 90:180 make the same files as one run. A video of every "
                   "STEP-th frame plays at fps / STEP: as long as the whole sequence, at the "
                   "vehicle's real speed.")
@click.option("--resume", is_flag=True,
              help="Keep the frame files that are whole and were made exactly as this run "
                   "would make them (same scene content, options and rastercli version, which "
                   "every frame records); render the rest again. PNG frames only: a video is "
                   "written whole or not at all, so render frames with --resume and join them "
                   "with `rastercli encode`.")
@click.option("--crf", type=int,
              help="Quality of an .mp4 (x264, 0 lossless … 51 worst, default 18) or a .webm "
                   "(VP9, 0 … 63, default 31; a WebM with alpha is lossless).")
@click.option("--scheduler", metavar="ADDRESS",
              help="Render on the Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786 "
                   "(needs rastercli[distributed]; workers must see the scene's files at the "
                   "same paths, and a worker whose files differ is refused).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def animate(scene_path: Path | None, mode: str | None, normal_map: bool | None,
            rotate: bool | None, size: tuple[int, int] | None, samples: str | None,
            texture_filter: str | None, msaa: str | None, seconds: float, fps: float,
            turns: int | None,
            output: str | None, frame_range: str | None, resume: bool, crf: int | None,
            scheduler: str | None, quiet: bool, **model_options) -> None:
    """Render SCENE over time into a video or a sequence of PNG frames.

    Frame i is exactly `rastercli render --time i/fps` (with --turns or vehicle.turns, of the
    scene whose rotation_speed is the one the summary names). Every frame file is written whole
    or not at all and records what made it, and a video is moved into place only when complete:
    Ctrl-C (exit 130) or a crash leaves complete frames only, and --resume finishes the sequence.
    A progress bar shows on a terminal; a one-line summary ends every run.

    Without SCENE, the embedded default: --seconds 6 gives 180 frames of its turning vehicle.
    SCENE may be a model (.obj, .gltf, .glb, .stl, .ply), shown as `rastercli render MODEL`
    shows it. The default output name never replaces a file that rastercli did not make.
    """
    import dataclasses

    from rastercli.animate import VideoFile, animate as run_animation, check_output, \
        parse_output, plan_frames, video_fps
    from rastercli.animate.run import frame_channels

    progress = _Progress(quiet, command_clock())
    progress.stage("load", f"loading {scene_path or 'the default scene'}…")
    scene, notes = build_scene(scene_path, mode, normal_map, rotate, size, samples,
                               texture_filter, msaa, **model_options)
    if turns is not None:
        scene = dataclasses.replace(scene, vehicle=dataclasses.replace(scene.vehicle,
                                                                       turns=turns))
    try:
        plan = plan_frames(seconds, fps)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'--seconds'") from None
    if frame_range is not None:
        try:
            plan = plan_frames(seconds, fps, frame_range)
        except ValueError as exc:
            raise click.BadParameter(str(exc).removeprefix("--frames: "),
                                     param_hint="'--frames'") from None
    try:
        target = parse_output(output, scene.name)
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="'-o' / '--output'") from None
    if isinstance(target, VideoFile) and resume:
        raise click.BadParameter("needs PNG frames: a video is written whole or not at all",
                                 param_hint="'--resume'")
    check_crf(crf, target.path.suffix.lower() if isinstance(target, VideoFile) else None)
    if isinstance(target, VideoFile) and frame_channels(scene) == 4:
        if not target.has_alpha:
            raise click.BadParameter(f"{target.path.suffix} has no alpha channel, and the "
                                     f"scene's background is transparent: write .webm, .webp, "
                                     f".apng, .gif or PNG frames",
                                     param_hint="'-o' / '--output'")
        if crf is not None:
            raise click.BadParameter("a WebM with alpha is lossless", param_hint="'--crf'")
    if scheduler is not None and not scheduler.strip():
        raise click.BadParameter("must be a scheduler address like tcp://host:8786",
                                 param_hint="'--scheduler'")
    from rastercli.animate.writers.video import has_video_record
    from rastercli.assets import input_files
    from rastercli.output import check_default_replaceable, check_not_an_input

    try:
        check_output(target)
        check_not_an_input([target.path] if isinstance(target, VideoFile)
                           else [target.path_of(f) for f in plan.frames], input_files(scene))
        if output is None:  # <scene name>.mp4 here, as render's <scene name>.png
            check_default_replaceable(target.path, has_video_record)
    except RastercliError as exc:
        raise click.BadParameter(str(exc), param_hint="'-o' / '--output'") from None

    def remains() -> str:
        if isinstance(target, VideoFile):
            return f"{target} was not written"
        # Counted on disk: frames kept from before, and those finished after the interrupt.
        done = sum(target.path_of(f).is_file() for f in plan.frames)
        return (f"{done} of {len(plan.frames)} frames are in {target}; run again with --resume "
                f"to finish")

    say_notes(scene, notes, (scene.shading.mode,))
    with _interruptible(progress, remains), library_errors():
        result = run_animation(scene, plan, target, resume=resume, crf=crf, scheduler=scheduler,
                               on_start=progress.start, on_frame=progress.frame,
                               on_finish=lambda: progress.finishing(target))
    count = len(plan.frames)
    from rastercli.pipeline import Renderer

    progress.clock.begin("view check")
    with library_errors():  # the geometry alone: depth mode reads no map
        geometry = Renderer(override(result.scene, mode="depth"))
    warn_if_never_in_view(geometry, [plan.seconds_of(frame) for frame in plan.frames],
                          "in every frame: each shows only the background")
    kept = f", {result.kept} kept from before" if result.kept else ""
    clock = progress.clock
    rendering = clock.stage_seconds("render")
    rate = f", {result.rendered / rendering:.1f} frames/s" if result.rendered and rendering else ""
    where = f" on {scheduler}" if scheduler else ""
    vehicle = result.scene.vehicle
    turning = (f", {vehicle.turns} turn{'s' if abs(vehicle.turns) != 1 else ''} at "
               f"rotation_speed {vehicle.rotation_speed:.6g}"
               if vehicle.turns and vehicle.rotate else "")
    played = f", plays at {video_fps(plan):g} fps" if (
        isinstance(target, VideoFile) and plan.frames.step > 1) else ""
    click.echo(f"wrote {target} ({count} frame{'s' if count != 1 else ''}{kept}, "
               f"{scene.render.width}×{scene.render.height}, {scene.shading.mode}, {fps:g} fps"
               f"{played}{turning}) in {clock.seconds():.2f} s{rate} ({clock.breakdown()}){where}")


@main.command()
@click.argument("frames", metavar="FRAMES")
@click.option("-o", "--output", type=click.Path(path_type=Path),
              help=f"The file to write: {_VIDEO_HELP}. Missing folders are created. Default: "
                   "<folder name>.mp4 in the current folder.")
@click.option("--fps", type=float, callback=positive_finite,
              help="Frames per second of the sequence. Default: the rate the frames record "
                   "(frames that `animate` or `render` wrote), else 30.")
@click.option("--crf", type=int,
              help="Quality of an .mp4 (x264, 0 lossless … 51 worst, default 18) or a .webm "
                   "(VP9, 0 … 63, default 31).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def encode(frames: str, output: Path | None, fps: float | None, crf: int | None,
           quiet: bool) -> None:
    """Join a finished PNG sequence into a video.

    FRAMES is a folder of frame_0000.png, frame_0001.png, … (what `animate -o FOLDER/` writes)
    or a pattern such as renders/car_####.png. The numbers follow one step with none missing:
    0, 1, 2, … or, as `animate --frames 0:180:10` writes them, 0, 10, 20, …, which plays at
    fps / 10, as long as the whole sequence. Frames that record what made them must all have
    been made the same way (one scene, one set of options, one rastercli version); the first
    that differs is named. The default output name never replaces a file that rastercli did
    not make.
    """
    from rastercli.animate import FrameFiles, encode_frames, parse_output
    from rastercli.animate.writers.video import VIDEO_FORMATS

    if any(c in frames for c in "*?["):
        raise click.BadParameter(f"wildcards are not read, got {frames!r}: give the folder of "
                                 f"the frames, or a pattern with #### for the frame number "
                                 f"such as renders/car_####.png", param_hint="FRAMES")
    try:
        files = parse_output(frames, "frames")
    except ValueError as exc:
        raise click.BadParameter(str(exc), param_hint="FRAMES") from None
    if not isinstance(files, FrameFiles):
        raise click.BadParameter(f"must be a folder of PNG frames or a pattern with ####, "
                                 f"got {frames!r}", param_hint="FRAMES")
    if not files.folder.is_dir():
        raise click.BadParameter(f"folder {str(files.folder)!r} does not exist",
                                 param_hint="FRAMES")
    out = output if output is not None else Path(f"{files.folder.resolve().name}.mp4")
    if out.suffix.lower() not in VIDEO_FORMATS:
        raise click.BadParameter(f"must be a .mp4, .webm, .gif, .webp or .apng file, got "
                                 f"{str(out)!r}", param_hint="'-o' / '--output'")
    check_crf(crf, out.suffix.lower())
    first = next(iter(files.existing().values()), None)
    if first is not None and not VIDEO_FORMATS[out.suffix.lower()].alpha:
        from PIL import Image

        with contextlib.suppress(OSError, SyntaxError, ValueError), Image.open(first) as image:
            if "A" in image.mode:
                raise click.BadParameter(f"{out.suffix} has no alpha channel, and the frames "
                                         f"have one: write .webm, .webp, .apng or .gif",
                                         param_hint="'-o' / '--output'")
    check_output_path(out)
    if output is None:
        from rastercli.animate.writers.video import has_video_record
        from rastercli.output import check_default_replaceable

        try:
            check_default_replaceable(out, has_video_record)
        except RastercliError as exc:
            raise click.BadParameter(str(exc), param_hint="'-o' / '--output'") from None
    progress = _Progress(quiet, command_clock(), frames_stage="encode")
    progress.stage("read", f"reading {frames}…")
    with _interruptible(progress, lambda: f"{out} was not written"), library_errors():
        result = encode_frames(files, out, fps, crf, on_start=progress.start,
                               on_frame=progress.frame, on_finish=lambda: progress.finishing(out))
    clock = progress.clock
    click.echo(f"wrote {out} ({result.frames} frames, {result.width}×{result.height}, "
               f"{result.fps:g} fps) in {clock.seconds():.2f} s ({clock.breakdown()})")


class CannotJudge(click.ClickException):
    """compare could not judge the images (its environment, not the images, is at fault): exit 2,
    since 1 means that the images differ."""

    exit_code = 2


def _json_error(message: str) -> None:
    import json

    click.echo(json.dumps({"verdict": "ERROR", "error": message}, indent=2))


class _JsonOnEveryExit(click.Command):
    """With --json, a usage error prints {"verdict": "ERROR", "error": ...} too, so that
    stdout is JSON on every exit status."""

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        as_json = "--json" in args  # before parsing, which consumes args
        try:
            return super().parse_args(ctx, args)
        except click.UsageError as exc:
            if as_json:
                _json_error(exc.format_message())
            raise


@main.command(cls=_JsonOnEveryExit)
@click.argument("expected_path", metavar="GOLDEN", type=click.Path(path_type=Path))
@click.argument("actual_path", metavar="ACTUAL", type=click.Path(path_type=Path))
@click.option("--preset", type=click.Choice(["exact", "same-renderer", "cross-renderer"]),
              default="same-renderer", show_default=True,
              help="The thresholds: exact (every byte), same-renderer (a golden made by "
                   "rastercli: at most 1/255 on at most 0.05 % of the pixels), cross-renderer "
                   "(another renderer: tolerance 2, max-over 0.001, min-psnr 36, max-flip 0.02). "
                   "The options below change one threshold of it.")
@click.option("--diff", "diff_path", metavar="DIFF", type=click.Path(path_type=Path),
              help="Write a signed heat map of the difference (actual brighter: red to yellow, "
                   "darker: blue to cyan, a green ring around each differing pixel) and the FLIP "
                   "map beside it as DIFF.flip.png when FLIP is installed. For folders: a "
                   "folder, with a heat map for each file that fails.")
@click.option("--tolerance", type=click.IntRange(0, 255),
              help="A pixel is over the tolerance when any channel differs by more (in 1/255).")
@click.option("--max-over", type=click.FloatRange(0.0, 1.0), callback=finite_float,
              help="Fail when a larger share of the pixels (0…1) is over the tolerance.")
@click.option("--max-difference", type=click.IntRange(0, 255),
              help="Fail when any channel differs by more (in 1/255).")
@click.option("--min-psnr", type=click.FloatRange(min=0.0), callback=finite_float,
              help="Fail when the PSNR (dB, over every channel) is lower.")
@click.option("--max-flip", type=click.FloatRange(0.0, 1.0), callback=finite_float,
              help="Fail when the mean FLIP error (NVIDIA ꟻLIP, 0…1) is higher. Without the "
                   "flip-evaluator package giving this exits 2.")
@click.option("--update", is_flag=True,
              help="Accept on purpose: copy each render that fails (or has no golden, or "
                   "another size) over its golden. Passing goldens are left as they are.")
@click.option("--json", "as_json", is_flag=True,
              help="Print every metric, the thresholds and the verdict as JSON, on every exit "
                   "status (an error: {\"verdict\": \"ERROR\", \"error\": ...}).")
def compare(expected_path: Path, actual_path: Path, preset: str, diff_path: Path | None,
            tolerance: int | None, max_over: float | None, max_difference: int | None,
            min_psnr: float | None, max_flip: float | None, update: bool,
            as_json: bool) -> None:
    """Compare the image ACTUAL with its golden image GOLDEN, or every PNG of the folder ACTUAL
    with the one of the same name in the folder GOLDEN, as a golden-image check in CI.

    A line per file: PASS or FAIL, both paths, how many pixels differ and where, the worst
    pixel with both values, the bias (signed mean), RMSE, PSNR, the mean FLIP error, and the
    thresholds that failed; for folders a summary after them. Images with alpha compare it
    too (an image without alpha counts as opaque). FLIP needs the flip-evaluator package
    (pip install 'rastercli[compare]'); the default preset does not need it.

    Exit status: 0 when every file passes (or was accepted with --update), 1 when one fails,
    a render has no golden or a golden has no render (only the images can cause it), 2 when an image could not be judged:
    a missing or unreadable file, different sizes, --max-flip without flip-evaluator, or an
    output not written.
    """
    import json

    from rastercli.compare import EXIT_STATUS, FLIP_MISSING, CannotCompare, Thresholds, \
        compare_files, compare_folders, flip_available
    from rastercli.output import check_not_an_input

    try:
        if max_flip is not None and not flip_available():
            raise CannotCompare(f"--max-flip: {FLIP_MISSING}")
        if diff_path is not None and not diff_path.is_dir():
            try:  # the heat map never replaces an image it compares
                check_not_an_input([diff_path], [(expected_path, "GOLDEN"),
                                                 (actual_path, "ACTUAL")], flag="--diff")
            except RastercliError as exc:
                raise CannotCompare(f"--diff: {exc}") from None
        thresholds = Thresholds.preset(preset, tolerance=tolerance, max_over=max_over,
                                       max_difference=max_difference, min_psnr=min_psnr,
                                       max_flip=max_flip)
        for path in (actual_path, expected_path) if not update else (actual_path,):
            if not path.exists():
                raise CannotCompare(f"{str(path)!r} does not exist")
        # A first --update of a folder of renders creates the folder of goldens.
        new_goldens = update and not expected_path.exists()
        if actual_path.is_dir() and (expected_path.is_dir() or new_goldens):
            result = compare_folders(expected_path, actual_path, thresholds, diff_path, update)
            lines = [f.line() for f in result.files] + [result.summary()]
            verdict = result.as_dict()["verdict"]
        elif expected_path.is_dir() or actual_path.is_dir():
            raise CannotCompare(f"{str(expected_path)!r} and {str(actual_path)!r} must both be "
                                f"files or both be folders")
        else:
            result = compare_files(expected_path, actual_path, thresholds, diff_path, update)
            lines, verdict = [result.line()], result.status
    except CannotCompare as exc:
        if as_json:
            _json_error(str(exc))
        raise CannotJudge(str(exc)) from None
    if as_json:
        click.echo(json.dumps(result.as_dict(), indent=2, allow_nan=False))
    else:
        for line in lines:
            click.echo(line)
    click.get_current_context().exit(EXIT_STATUS[verdict])
