"""The command line: parse, call the library, turn errors into exit codes.

Usage errors exit 2 (click's BadParameter); errors in the input (scene, mesh, maps) exit 1 with one
line on stderr. The renderer is imported inside the commands so that `--help` stays instant.
"""

from __future__ import annotations

import contextlib
import math
import shutil
import sys
import time
from pathlib import Path
from typing import Callable, Iterator

import click

from rastercli.animate import DEFAULT_CRF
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
def bench(scene_path: Path | None, frames: int, error_frames: int, size: tuple[int, int] | None,
          json_path: Path | None, plot_path: Path | None, scaling: bool, startup: bool,
          llvmpipe_path: Path | None) -> None:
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

    scene = build_scene(scene_path, None, None, None, size)
    with library_errors():
        for path in (json_path, plot_path):
            if path is not None:
                check_writable(path)
        if plot_path is not None:
            require_matplotlib()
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


class _Progress:
    """The progress bar on stderr when it is a terminal (and not --quiet); otherwise nothing."""

    def __init__(self, quiet: bool):
        self.enabled = not quiet and sys.stderr.isatty()
        self.bar = None

    def start(self, kept: int, total: int) -> None:
        if self.enabled:
            from rastercli.animate import ProgressBar

            self.bar = ProgressBar(sys.stderr, total, kept)

    def frame(self, frame: int) -> None:
        if self.bar is not None:
            self.bar.update()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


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


@main.command()
@scene_options(allow_all=False)
@click.option("--seconds", type=float, required=True, callback=positive_finite,
              help="Length of the whole sequence: round(seconds × fps) frames, frame i at "
                   "t = i / fps.")
@click.option("--fps", type=float, default=30.0, show_default=True, callback=positive_finite,
              help="Frames per second.")
@click.option("-o", "--output", metavar="OUT",
              help="An .mp4 file (H.264, yuv420p; odd widths and heights are padded to even by "
                   "repeating the last column or row); a folder, or a path ending in /, for "
                   "frame_0000.png, frame_0001.png, …; or a PNG pattern with #### or "
                   "{frame:04d} for the frame number, e.g. renders/car_####.png. "
                   "Default: <scene name>.mp4 in the current folder.")
@click.option("--frames", "frame_range", metavar="START:END[:STEP]",
              help="Render only these frames of the sequence, END excluded. Numbers are global, "
                   "so runs of 0:90 and 90:180 make the same files as one run.")
@click.option("--resume", is_flag=True,
              help="Keep the frame files that already exist and decode; render the rest "
                   "(PNG frames only).")
@click.option("--crf", type=click.IntRange(0, 51),
              help=f"H.264 quality, 0 (lossless) … 51 (worst); MP4 only.  "
                   f"[default: {DEFAULT_CRF}]")
@click.option("--scheduler", metavar="ADDRESS",
              help="Render on the Dask cluster of this scheduler, e.g. tcp://10.0.0.5:8786 "
                   "(needs rastercli[distributed]; workers must see the scene's files at the "
                   "same paths).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def animate(scene_path: Path | None, mode: str | None, normal_map: bool | None,
            rotate: bool | None, size: tuple[int, int] | None, samples: str | None,
            texture_filter: str | None, seconds: float, fps: float,
            output: str | None, frame_range: str | None, resume: bool, crf: int | None,
            scheduler: str | None, quiet: bool) -> None:
    """Render SCENE over time into an MP4 or a sequence of PNG frames.

    Frame i is exactly `rastercli render --time i/fps`. Every frame file is written whole or not
    at all, and an MP4 is moved into place only when complete: Ctrl-C (exit 130) or a crash
    leaves complete frames only, and --resume finishes the sequence. A progress bar shows on a
    terminal; a one-line summary ends every run.

    Without SCENE, the embedded default: --seconds 6 gives 180 frames of its turning vehicle.
    """
    from rastercli.animate import FrameFiles, VideoFile, animate as run_animation, \
        check_output, parse_output, plan_frames

    scene = build_scene(scene_path, mode, normal_map, rotate, size, samples, texture_filter)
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
        raise click.BadParameter("needs PNG frames: an MP4 is written whole or not at all",
                                 param_hint="'--resume'")
    if isinstance(target, FrameFiles) and crf is not None:
        raise click.BadParameter("applies to MP4 output only", param_hint="'--crf'")
    if scheduler is not None and not scheduler.strip():
        raise click.BadParameter("must be a scheduler address like tcp://host:8786",
                                 param_hint="'--scheduler'")
    try:
        check_output(target)
    except RastercliError as exc:
        raise click.BadParameter(str(exc), param_hint="'-o' / '--output'") from None

    progress = _Progress(quiet)
    written = []

    def remains() -> str:
        if isinstance(target, VideoFile):
            return f"{target} was not written"
        return (f"{len(written)} new frames written to {target}; "
                f"run again with --resume to finish")

    def frame_done(frame: int) -> None:
        written.append(frame)
        progress.frame(frame)

    with _interruptible(progress, remains), library_errors():
        result = run_animation(scene, plan, target, resume=resume,
                               crf=DEFAULT_CRF if crf is None else crf, scheduler=scheduler,
                               on_start=progress.start, on_frame=frame_done)
    count = len(plan.frames)
    kept = f", {result.kept} kept from before" if result.kept else ""
    rate = f", {result.rendered / result.seconds:.1f} frames/s" if result.rendered else ""
    where = f" on {scheduler}" if scheduler else ""
    click.echo(f"wrote {target} ({count} frame{'s' if count != 1 else ''}{kept}, "
               f"{scene.render.width}×{scene.render.height}, {scene.shading.mode}, {fps:g} fps) "
               f"in {result.seconds:.2f} s{rate}{where}")


@main.command()
@click.argument("frames", metavar="FRAMES")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="The .mp4 to write. Default: <folder name>.mp4 in the current folder.")
@click.option("--fps", type=float, default=30.0, show_default=True, callback=positive_finite,
              help="Frames per second.")
@click.option("--crf", type=click.IntRange(0, 51), default=DEFAULT_CRF, show_default=True,
              help="H.264 quality, 0 (lossless) … 51 (worst).")
@click.option("-q", "--quiet", is_flag=True, help="No progress bar.")
def encode(frames: str, output: Path | None, fps: float, crf: int, quiet: bool) -> None:
    """Join a finished PNG sequence into an H.264 MP4.

    FRAMES is a folder of frame_0000.png, frame_0001.png, … (what `animate -o FOLDER/` writes)
    or a pattern such as renders/car_####.png. The numbers must be consecutive; odd widths and
    heights are padded to even by repeating the last column or row.
    """
    from rastercli.animate import FrameFiles, VideoFile, check_output, encode_frames, \
        parse_output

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
    if out.suffix.lower() != ".mp4":
        raise click.BadParameter(f"must end in .mp4, got {str(out)!r}",
                                 param_hint="'-o' / '--output'")
    try:
        check_output(VideoFile(out))
    except RastercliError as exc:
        raise click.BadParameter(str(exc), param_hint="'-o' / '--output'") from None
    progress = _Progress(quiet)
    with _interruptible(progress, lambda: f"{out} was not written"), library_errors():
        result = encode_frames(files, out, fps, crf, on_start=progress.start,
                               on_frame=progress.frame)
    click.echo(f"wrote {out} ({result.frames} frames, {result.width}×{result.height}, "
               f"{fps:g} fps) in {result.seconds:.2f} s")


@main.command()
@click.argument("expected_path", metavar="EXPECTED",
                type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.argument("actual_path", metavar="ACTUAL",
                type=click.Path(exists=True, dir_okay=False, path_type=Path))
@click.option("--diff", "diff_path", metavar="DIFF.png", type=click.Path(path_type=Path),
              help="Write a heat map of the difference: black where equal, then dark red through "
                   "yellow to white at 64/255 and more. With --json also the FLIP error map "
                   "(magma colours) beside it, as DIFF.flip.png.")
@click.option("--tolerance", type=click.IntRange(0, 255), default=2, show_default=True,
              help="A pixel is over the tolerance when any channel differs by more (in 1/255).")
@click.option("--max-over", type=click.FloatRange(0.0, 1.0), default=0.001, show_default=True,
              callback=finite_float,
              help="Fail when a larger share of the pixels (0…1) is over the tolerance.")
@click.option("--min-psnr", type=click.FloatRange(min=0.0), default=36.0, show_default=True,
              callback=finite_float, help="Fail when the PSNR (dB, over every channel) is lower.")
@click.option("--max-flip", type=click.FloatRange(0.0, 1.0), default=0.02, show_default=True,
              callback=finite_float,
              help="Fail when the mean FLIP error (NVIDIA ꟻLIP, 0…1) is higher.")
@click.option("--json", "as_json", is_flag=True,
              help="Print every metric, the thresholds and the verdict as JSON (PSNR null when "
                   "the images are identical).")
def compare(expected_path: Path, actual_path: Path, diff_path: Path | None, tolerance: int,
            max_over: float, min_psnr: float, max_flip: float, as_json: bool) -> None:
    """Compare the image ACTUAL with the reference EXPECTED, as a golden-image check in CI.

    Prints one line: the worst channel difference, the share of pixels over the tolerance, RMSE,
    PSNR, the mean FLIP error, and PASS or FAIL with the thresholds that failed. Images of any
    mode are compared as 8-bit RGB (alpha is dropped). FLIP needs the flip-evaluator package
    (pip install 'rastercli[compare]').

    Exit status: 0 when every threshold holds, 1 when one fails, 2 on usage errors (a missing or
    unreadable file, different sizes). Other errors (flip-evaluator missing, DIFF.png not
    written) exit 1 with one line on stderr.
    """
    import json

    from rastercli.compare import Thresholds, compare_images, heat_map
    from rastercli.errors import AssetError
    from rastercli.output import PNG_SUFFIX, check_writable, write_png
    from rastercli.textures import load_texture

    flip_path = None
    if diff_path is not None:
        if diff_path.suffix.lower() != PNG_SUFFIX:
            raise click.BadParameter(f"must end in {PNG_SUFFIX}, got {str(diff_path)!r}",
                                     param_hint="'--diff'")
        flip_path = diff_path.with_suffix(f".flip{PNG_SUFFIX}") if as_json else None
        try:
            for path in (diff_path, flip_path or diff_path):
                check_writable(path)
        except RastercliError as exc:
            raise click.BadParameter(str(exc), param_hint="'--diff'") from None
    images = []
    for path, hint in ((expected_path, "'EXPECTED'"), (actual_path, "'ACTUAL'")):
        try:
            images.append(load_texture(path))
        except AssetError as exc:
            raise click.BadParameter(str(exc), param_hint=hint) from None
    expected, actual = images
    if expected.shape != actual.shape:
        (expected_height, expected_width), (actual_height, actual_width) = \
            expected.shape[:2], actual.shape[:2]
        raise click.UsageError(f"the images differ in size: {str(expected_path)!r} is "
                               f"{expected_width}×{expected_height}, {str(actual_path)!r} is "
                               f"{actual_width}×{actual_height}")

    with library_errors():
        comparison = compare_images(expected, actual,
                                    Thresholds(tolerance, max_over, min_psnr, max_flip))
        if diff_path is not None:
            write_png(diff_path, heat_map(expected, actual))
        if flip_path is not None:
            write_png(flip_path, comparison.flip_map)
    if as_json:
        height, width = expected.shape[:2]
        report = {"expected": str(expected_path), "actual": str(actual_path),
                  "width": width, "height": height, **comparison.as_dict(),
                  "diff": None if diff_path is None else str(diff_path),
                  "flip_map": None if flip_path is None else str(flip_path)}
        click.echo(json.dumps(report, indent=2, allow_nan=False))
    else:
        click.echo(f"{actual_path}: {comparison.summary()}")
    if not comparison.passed:
        click.get_current_context().exit(1)
