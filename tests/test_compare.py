"""`rastercli compare`: metrics, thresholds, exit codes, the diff and FLIP maps."""

import json
import math
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from rastercli.cli import main
from rastercli.compare import mean_flip
from rastercli.errors import RastercliError
from tests.helpers import write_png

# A textured 32×24 picture (FLIP and PSNR have something to see) and a region to change in it.
HEIGHT, WIDTH = 24, 32
REGION = (slice(8, 16), slice(10, 22))


def picture() -> np.ndarray:
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    return np.stack([x * 7, y * 9, (x + y) * 4], axis=-1).clip(0, 255).astype(np.uint8)


def brightened(image: np.ndarray, by: int) -> np.ndarray:
    changed = image.astype(np.int16)
    changed[REGION] += by
    return changed.clip(0, 255).astype(np.uint8)


def compare(*args):
    return CliRunner().invoke(main, ["compare", *[str(a) for a in args]])


def compare_json(*args) -> tuple[int, dict]:
    result = compare(*args, "--json")
    return result.exit_code, json.loads(result.output)


def test_identical_images_pass_with_no_difference(tmp_path):
    path = write_png(tmp_path / "a.png", picture())
    result = compare(path, path)
    assert result.exit_code == 0, result.output
    assert "max difference 0/255" in result.output and "PSNR inf dB" in result.output
    assert result.output.rstrip().endswith(": PASS")
    code, report = compare_json(path, path)
    assert code == 0
    assert report["metrics"]["max_difference"] == 0
    assert report["metrics"]["psnr_db"] is None  # infinite
    assert report["metrics"]["mean_flip"] == 0.0
    assert report["verdict"] == "PASS" and report["failed"] == []


def test_a_changed_region_fails_and_its_diff_shows_only_that_region(tmp_path):
    expected = write_png(tmp_path / "expected.png", picture())
    actual = write_png(tmp_path / "actual.png", brightened(picture(), 40))
    result = compare(expected, actual, "--diff", tmp_path / "diff.png")
    assert result.exit_code == 1, result.output
    assert "FAIL: above max-over 0.001" in result.output
    diff = np.asarray(Image.open(tmp_path / "diff.png"))
    assert diff.shape == (HEIGHT, WIDTH, 3)
    inside = np.zeros((HEIGHT, WIDTH), bool)
    inside[REGION] = True
    assert not diff[~inside].any()
    assert diff[inside].max(axis=-1).min() > 0
    # The FLIP map is written only with --json.
    assert not (tmp_path / "diff.flip.png").exists()


# Each threshold set so that the 40/255 change passes it, and so that it fails.
LAX = {"max_over": ["--max-over", "1"], "min_psnr": ["--min-psnr", "0"],
       "max_flip": ["--max-flip", "1"]}
STRICT = {"max_over": ["--max-over", "0"], "min_psnr": ["--min-psnr", "99"],
          "max_flip": ["--max-flip", "0"]}


@pytest.mark.parametrize("threshold", sorted(STRICT))
def test_each_threshold_fails_on_its_own(tmp_path, threshold):
    expected = write_png(tmp_path / "expected.png", picture())
    actual = write_png(tmp_path / "actual.png", brightened(picture(), 40))
    all_lax = [option for name in LAX for option in LAX[name]]
    assert compare(expected, actual, *all_lax).exit_code == 0
    options = [option for name in LAX if name != threshold for option in LAX[name]]
    options += STRICT[threshold]
    code, report = compare_json(expected, actual, *options)
    assert code == 1
    assert report["failed"] == [threshold] and report["verdict"] == "FAIL"
    line = compare(expected, actual, *options).output
    assert line.split("FAIL: ")[1].split()[1] == threshold.replace("_", "-")


def test_json_carries_every_metric_with_known_values(tmp_path):
    # One channel of one pixel off by 10 in a 10×10 image: MSE = 10² / 300.
    image = np.full((10, 10, 3), 128, np.uint8)
    off = image.copy()
    off[3, 4, 1] += 10
    expected = write_png(tmp_path / "expected.png", image)
    actual = write_png(tmp_path / "actual.png", off)
    code, report = compare_json(expected, actual, "--diff", tmp_path / "d.png",
                                "--max-over", "0.05")
    assert code == 0
    metrics = report["metrics"]
    assert metrics["max_difference"] == 10
    assert metrics["share_over_tolerance"] == pytest.approx(0.01)
    assert metrics["rmse"] == pytest.approx(math.sqrt(100 / 300))
    assert metrics["psnr_db"] == pytest.approx(10 * math.log10(255 ** 2 * 3))
    assert 0 < metrics["mean_flip"] < 0.02
    assert report["thresholds"] == {"tolerance": 2, "max_over": 0.05, "min_psnr": 36.0,
                                    "max_flip": 0.02}
    assert (report["width"], report["height"]) == (10, 10)
    assert report["diff"] == str(tmp_path / "d.png")
    assert report["flip_map"] == str(tmp_path / "d.flip.png")
    flip_map = np.asarray(Image.open(tmp_path / "d.flip.png"))
    assert flip_map.shape == (10, 10, 3)
    # Brightest where the pixel changed: the magma map grows with the error.
    assert np.unravel_index(flip_map.sum(axis=-1).argmax(), (10, 10)) == (3, 4)


def test_flip_is_zero_for_identical_images_and_grows_with_the_difference():
    image = picture()
    means = [mean_flip(image, brightened(image, by)) for by in (0, 2, 8, 32, 128)]
    assert means[0] == 0.0
    assert all(a < b for a, b in zip(means, means[1:])), means


def test_images_of_any_mode_compare_as_rgb(tmp_path):
    gray = (np.arange(64, dtype=np.uint8).reshape(8, 8) * 4)
    as_l = tmp_path / "gray.png"
    Image.fromarray(gray, "L").save(as_l)
    as_rgba = tmp_path / "rgba.png"
    Image.fromarray(np.dstack([gray] * 3 + [np.full_like(gray, 255)]), "RGBA").save(as_rgba)
    result = compare(as_l, as_rgba)
    assert result.exit_code == 0, result.output


def test_usage_errors_exit_2(tmp_path):
    image = write_png(tmp_path / "a.png", picture())
    smaller = write_png(tmp_path / "small.png", picture()[:10, :10])
    not_an_image = tmp_path / "notes.png"
    not_an_image.write_text("not a PNG")

    missing = compare(image, tmp_path / "missing.png")
    assert missing.exit_code == 2 and "missing.png" in missing.output
    sizes = compare(image, smaller)
    assert sizes.exit_code == 2 and "32×24" in sizes.output and "10×10" in sizes.output
    unreadable = compare(not_an_image, image)
    assert unreadable.exit_code == 2 and "'EXPECTED'" in unreadable.output
    assert compare(image, image, "--diff", tmp_path / "d.jpg").exit_code == 2
    # The rule of every output: missing folders are created, a file on the way is refused.
    in_the_way = compare(image, image, "--diff", tmp_path / "notes.png" / "d.png")
    assert in_the_way.exit_code == 2 and "is a file, not a folder" in in_the_way.output
    assert compare(image, image, "--max-flip", "nan").exit_code == 2
    assert not list(tmp_path.glob("d*"))


@pytest.fixture
def without_flip(monkeypatch):
    """A plain install: importing flip_evaluator fails."""
    monkeypatch.setitem(sys.modules, "flip_evaluator", None)


def test_without_flip_every_other_metric_still_judges(tmp_path, without_flip):
    same = write_png(tmp_path / "a.png", picture())
    result = compare(same, same)
    assert result.exit_code == 0, result.output
    assert result.output.strip().splitlines() == [
        f"{same}: max difference 0/255, 0.000 % of pixels over 2/255, RMSE 0.000/255, "
        "PSNR inf dB, mean FLIP not computed (no flip-evaluator): PASS"]

    changed = write_png(tmp_path / "b.png", brightened(picture(), 40))
    result = compare(same, changed, "--diff", tmp_path / "d.png")
    assert result.exit_code == 1, result.output
    assert "FAIL: above max-over 0.001" in result.output
    assert (tmp_path / "d.png").exists()

    code, report = compare_json(same, changed, "--diff", tmp_path / "j.png")
    assert code == 1
    assert report["metrics"]["mean_flip"] is None
    assert report["metrics"]["max_difference"] == 40
    assert report["thresholds"]["max_flip"] is None
    assert report["failed"] == ["max_over", "min_psnr"]
    assert report["flip_map"] is None and not (tmp_path / "j.flip.png").exists()


def test_without_flip_asking_for_it_is_not_exit_1(tmp_path, without_flip):
    image = write_png(tmp_path / "a.png", picture())
    result = compare(image, image, "--max-flip", "0.05")
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        "Error: --max-flip: the FLIP metric needs the flip-evaluator package: "
        "pip install 'rastercli[compare]'"]


def test_a_diff_that_cannot_be_written_is_not_exit_1(tmp_path, monkeypatch):
    import rastercli.output

    def full_disk(path, image):
        raise RastercliError(f"cannot write {str(path)!r}: No space left on device")

    monkeypatch.setattr(rastercli.output, "write_png", full_disk)
    image = write_png(tmp_path / "a.png", picture())
    result = compare(image, image, "--diff", tmp_path / "d.png")
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        f"Error: cannot write {str(tmp_path / 'd.png')!r}: No space left on device"]
