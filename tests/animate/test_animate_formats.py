"""Shareable outputs: GIF, WebP, APNG and WebM decode to the right frames, frame duration and
loop count; transparent frames keep their alpha in PNG frames and every format that has one."""

import re
import subprocess

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image

from rastercli.animate.writers.video import VIDEO_FORMATS
from tests.animate.support import files_of, run_cli, video_frames

ANIMATED = [".gif", ".webp", ".apng"]
WIDTH, HEIGHT = 48, 36


def pillow_frames(path) -> tuple[list[np.ndarray], list[float], int]:
    """Every frame as Pillow composes it, as RGBA; the durations in ms; the loop count."""
    frames, durations = [], []
    with Image.open(path) as image:
        for index in range(image.n_frames):
            image.seek(index)
            image.load()
            frames.append(np.asarray(image.convert("RGBA")))
            durations.append(image.info["duration"])
        loop = image.info["loop"]
    return frames, durations, loop


def webm_frames(path, alpha: bool) -> list[np.ndarray]:
    """The frames of a WebM decoded by the bundled ffmpeg (libvpx's decoder, which reads the
    alpha channel that ffmpeg's own VP9 decoder drops), as RGBA or RGB."""
    channels = 4 if alpha else 3
    decoded = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-c:v",
                              "libvpx-vp9", "-i", str(path), "-f", "rawvideo", "-pix_fmt",
                              "rgba" if alpha else "rgb24", "pipe:1"],
                             capture_output=True, check=True).stdout
    frame_bytes = WIDTH * HEIGHT * channels
    assert len(decoded) % frame_bytes == 0
    return [np.frombuffer(decoded[i:i + frame_bytes], np.uint8).reshape(HEIGHT, WIDTH, channels)
            for i in range(0, len(decoded), frame_bytes)]


@pytest.mark.parametrize("suffix", ANIMATED)
def test_animated_images_loop_forever_at_the_frame_rate(scenes, tmp_path, suffix):
    out = tmp_path / f"turn{suffix}"
    result = run_cli("animate", scenes["box"], "--seconds", "0.35", "--fps", "20",
                     "--size", f"{WIDTH}x{HEIGHT}", "-o", out)
    assert result.exit_code == 0, result.output
    assert [p.name for p in tmp_path.iterdir()] == [out.name]  # no temporary left
    frames, durations, loop = pillow_frames(out)
    assert len(frames) == 7 and frames[0].shape == (HEIGHT, WIDTH, 4)
    assert durations == [50] * 7 and loop == 0
    assert all((frame[..., 3] == 255).all() for frame in frames)  # opaque background
    assert not np.array_equal(frames[0], frames[6])


def test_webm_is_vp9_at_the_frame_rate(scenes, tmp_path):
    out = tmp_path / "turn.webm"
    result = run_cli("animate", scenes["box"], "--seconds", "0.35", "--fps", "20",
                     "--size", f"{WIDTH}x{HEIGHT}", "-o", out)
    assert result.exit_code == 0, result.output
    meta, frames = video_frames(out)
    assert len(frames) == 7 and meta["size"] == (WIDTH, HEIGHT) and meta["fps"] == 20
    assert meta["codec"].startswith("vp9")
    assert len(webm_frames(out, alpha=False)) == 7


def test_encode_writes_every_format_from_frames(twelve_frames, tmp_path):
    for suffix in VIDEO_FORMATS:
        out = tmp_path / f"joined{suffix}"
        result = run_cli("encode", twelve_frames, "-o", out)
        assert result.exit_code == 0, result.output
        assert "(12 frames, 64×48, 30 fps)" in result.stdout
    # Whole hundredths (GIF: 30 and 40 ms) or milliseconds (WebP: 33 and 34), rounded so that
    # the loop lasts the sequence's 400 ms.
    for suffix, total in ((".gif", 400), (".webp", 400)):
        frames, durations, loop = pillow_frames(tmp_path / f"joined{suffix}")
        assert len(frames) == 12 and loop == 0 and sum(durations) == total, suffix
        assert all(abs(d - 1000 / 30) < 10 for d in durations), (suffix, durations)
    frames, durations, loop = pillow_frames(tmp_path / "joined.apng")
    assert len(frames) == 12 and loop == 0
    # APNG is lossless: the frames themselves, each 1/30 s.
    assert durations == pytest.approx([1000 / 30] * 12)
    for frame, name in zip(frames, sorted(files_of(twelve_frames))):
        reference = np.asarray(Image.open(twelve_frames / name).convert("RGBA"))
        np.testing.assert_array_equal(frame, reference)


# --- Transparent frames -------------------------------------------------------------------------

def disk(t: float) -> np.ndarray:
    """A synthetic RGBA frame as the Renderer gives one for a transparent background: a disk
    that moves with t, alpha 255 inside and 0 outside, colour 0 where alpha is 0."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    inside = (x - 12 - 40 * t) ** 2 + (y - 18) ** 2 <= 9 ** 2
    image = np.zeros((HEIGHT, WIDTH, 4), np.uint8)
    image[inside] = (200, 60 + int(100 * t), 30, 255)
    return image


class TransparentRenderer:
    """Stands in for Renderer with render.background = "transparent"."""

    def __init__(self, scene):
        self.scene = scene

    def render(self, t: float = 0.0) -> np.ndarray:
        return disk(t)


@pytest.fixture
def transparent(monkeypatch):
    monkeypatch.setattr("rastercli.animate.run.Renderer", TransparentRenderer)
    monkeypatch.setattr("rastercli.animate.run.frame_channels", lambda scene: 4)


@pytest.mark.parametrize("suffix", ["/", *ANIMATED, ".webm"])
def test_transparent_frames_keep_their_alpha(scenes, tmp_path, transparent, suffix):
    out = f"{tmp_path}/frames/" if suffix == "/" else tmp_path / f"turn{suffix}"
    result = run_cli("animate", scenes["box"], "--seconds", "0.35", "--fps", "20",
                     "--size", f"{WIDTH}x{HEIGHT}", "-o", out)
    assert result.exit_code == 0, result.output
    if suffix == "/":
        paths = sorted((tmp_path / "frames").iterdir())
        frames = [np.asarray(Image.open(p)) for p in paths]
        assert all(Image.open(p).mode == "RGBA" for p in paths)
    elif suffix == ".webm":
        frames = webm_frames(out, alpha=True)
    else:
        frames = pillow_frames(out)[0]
    assert len(frames) == 7
    for index, frame in enumerate(frames):
        expected = disk(index / 20)
        inside = expected[..., 3] == 255
        assert (frame[..., 3][inside] == 255).all() and (frame[..., 3][~inside] == 0).all()
        if suffix in ("/", ".apng"):  # lossless
            np.testing.assert_array_equal(frame, expected)
        else:
            # Lossy colour, and WebM's 4:2:0 chroma mixes the model's edge with the zero colour
            # outside: compare the colour two pixels in from the edge.
            core = inside.copy()
            for axis in (0, 1):
                for shift in (-2, 2):
                    core &= np.roll(inside, shift, axis)
            assert core.sum() > 100
            assert np.abs(frame[core][:, :3].astype(int) - expected[core][:, :3]).max() <= 24


def test_mp4_refuses_transparent_frames(scenes, tmp_path, transparent):
    result = run_cli("animate", scenes["box"], "--seconds", "0.1", "-o", tmp_path / "x.mp4")
    assert result.exit_code == 2
    assert ".mp4 has no alpha channel" in result.output
    assert list(tmp_path.iterdir()) == []


def test_encode_keeps_the_alpha_of_frames_and_refuses_it_for_mp4(scenes, tmp_path, transparent):
    result = run_cli("animate", scenes["box"], "--seconds", "0.35", "--fps", "20",
                     "--size", f"{WIDTH}x{HEIGHT}", "-o", f"{tmp_path}/frames/")
    assert result.exit_code == 0, result.output
    result = run_cli("encode", tmp_path / "frames", "-o", tmp_path / "x.mp4")
    assert result.exit_code == 2 and ".mp4 has no alpha channel" in result.output
    result = run_cli("encode", tmp_path / "frames", "-o", tmp_path / "x.apng")
    assert result.exit_code == 0, result.output
    frames, durations, _ = pillow_frames(tmp_path / "x.apng")
    assert durations == [50] * 7
    for index, frame in enumerate(frames):
        np.testing.assert_array_equal(frame, disk(index / 20))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["frames", "x.apng"]


@pytest.mark.parametrize("suffix", ["/", ".apng", ".webp", ".gif"])
def test_a_transparent_scene_has_alpha_zero_exactly_outside_the_model(scenes, tmp_path, suffix):
    """The real Renderer end to end: alpha is 0 exactly where no sample of the pixel is covered,
    255 where every sample is, in frames and in each animated format."""
    from rastercli import Renderer, load_scene
    from rastercli.scene import override

    scene_file = tmp_path / "clear.toml"
    text = scenes["vehicle"].read_text()
    text = re.sub(r"(?m)^transparent = .*$", "", text)  # false beside it would contradict it
    scene_file.write_text(re.sub(r"(?m)^background = .*$", 'background = "transparent"', text))
    out = f"{tmp_path}/frames/" if suffix == "/" else tmp_path / f"turn{suffix}"
    result = run_cli("animate", scene_file, "--seconds", "0.2", "--fps", "20", "-o", out)
    assert result.exit_code == 0, result.output
    if suffix == "/":
        frames = [np.asarray(Image.open(p)) for p in sorted((tmp_path / "frames").iterdir())]
    else:
        frames = pillow_frames(out)[0]
    renderer = Renderer(override(load_scene(scene_file), mode="depth"))
    assert len(frames) == 4
    for index, frame in enumerate(frames):
        covered = renderer.render_frame(index / 20).triangle_ids >= 0
        assert covered.sum() > 100 and (~covered).sum() > 100
        assert (frame[..., 3][~covered] == 0).all()
        assert (frame[..., 3][covered] == 255).all()


# --- Frames that change in part ------------------------------------------------------------------

def rendered_frames(scene_file, count: int, fps: float) -> list[np.ndarray]:
    from rastercli import Renderer, load_scene

    renderer = Renderer(load_scene(scene_file))
    return [renderer.render(index / fps) for index in range(count)]


def changed_box(previous: np.ndarray, image: np.ndarray) -> tuple[slice, slice]:
    rows, columns = np.nonzero((previous != image).any(axis=2))
    return slice(rows.min(), rows.max() + 1), slice(columns.min(), columns.max() + 1)


def gradient(t: float) -> np.ndarray:
    """A synthetic RGB frame: a moving disk over a gradient of more colours than a GIF has."""
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    image = np.stack([x * 5, y * 7, 255 - x * 2 - y * 3], axis=-1).astype(np.uint8)
    image[(x - 12 - 40 * t) ** 2 + (y - 12) ** 2 <= 6 ** 2] = (250, 240, 20)
    return image


class GradientRenderer(TransparentRenderer):
    def render(self, t: float = 0.0) -> np.ndarray:
        return gradient(t)


def test_a_gif_changes_only_the_rectangle_where_the_frames_change(scenes, tmp_path, monkeypatch):
    """The dithering of a frame stays inside the rectangle of pixels that changed since the
    previous frame, so the still background does not shimmer from frame to frame."""
    monkeypatch.setattr("rastercli.animate.run.Renderer", GradientRenderer)
    out = tmp_path / "turn.gif"
    result = run_cli("animate", scenes["box"], "--seconds", "0.35", "--fps", "20",
                     "--size", f"{WIDTH}x{HEIGHT}", "-o", out)
    assert result.exit_code == 0, result.output
    decoded = pillow_frames(out)[0]
    assert len(decoded) == 7
    for index in range(1, 7):
        rows, columns = changed_box(gradient((index - 1) / 20), gradient(index / 20))
        outside = np.ones((HEIGHT, WIDTH), bool)
        outside[rows, columns] = False
        assert outside.sum() > 500
        np.testing.assert_array_equal(decoded[index][outside], decoded[index - 1][outside])


def test_a_webp_frame_holds_the_rectangle_that_changed(scenes, tmp_path):
    """Each frame after the first is the rectangle of pixels that changed (its corner moved to
    even coordinates, as the format wants), encoded once; the canvas keeps the rest."""
    from rastercli.animate.writers.webp import changed_rectangle

    out = tmp_path / "turn.webp"
    result = run_cli("animate", scenes["vehicle"], "--seconds", "0.2", "--fps", "20", "-o", out)
    assert result.exit_code == 0, result.output
    data = out.read_bytes()
    assert data[:4] == b"RIFF" and int.from_bytes(data[4:8], "little") == len(data) - 8
    rectangles, offset = [], 12
    while offset < len(data):
        kind, size = data[offset:offset + 4], int.from_bytes(data[offset + 4:offset + 8], "little")
        if kind == b"ANMF":
            fields = [int.from_bytes(data[offset + 8 + 3 * i:offset + 11 + 3 * i], "little")
                      for i in range(4)]
            rectangles.append((2 * fields[0], 2 * fields[1], fields[2] + 1, fields[3] + 1))
        offset += 8 + size + size % 2
    source = rendered_frames(scenes["vehicle"], 4, 20)
    height, width = source[0].shape[:2]
    assert rectangles[0] == (0, 0, width, height)
    for index in range(1, 4):
        rows, columns = changed_box(source[index - 1], source[index])
        x, y = columns.start & ~1, rows.start & ~1
        expected = (x, y, columns.stop - x, rows.stop - y)
        assert rectangles[index] == expected == changed_rectangle(source[index - 1],
                                                                  source[index])
        assert expected[2] * expected[3] < width * height
    decoded = pillow_frames(out)[0]
    for frame, image in zip(decoded, source):
        assert np.abs(frame[..., :3].astype(int) - image).mean() < 4  # lossy, the same picture


def test_a_frame_like_the_one_before_is_a_corner_of_the_canvas():
    from rastercli.animate.writers.webp import changed_rectangle

    image = np.zeros((5, 7, 3), np.uint8)
    assert changed_rectangle(None, image) == (0, 0, 7, 5)
    assert changed_rectangle(image, image) == (0, 0, 2, 2)
    changed = image.copy()
    changed[3, 5, 2] = 1
    assert changed_rectangle(image, changed) == (4, 2, 2, 2)


def test_a_pillow_without_webp_is_a_one_line_error(scenes, tmp_path, monkeypatch):
    monkeypatch.setattr("rastercli.animate.writers.webp.features.check", lambda name: False)
    result = run_cli("animate", scenes["box"], "--seconds", "0.1", "-o", tmp_path / "x.webp")
    assert result.exit_code == 1
    assert result.output.splitlines()[-1] == (f"Error: cannot write '{tmp_path}/x.webp': this "
                                              f"Pillow was built without WebP (libwebp)")
    assert list(tmp_path.iterdir()) == []
