"""`rastercli compare`: presets, the failure line, the signed heat map, folders, --update, --json
on every exit status, and the pytest helper."""

import dataclasses
import json
import math
import sys

import numba
import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from rastercli.cli import main
from rastercli.compare import PRESETS, Thresholds, assert_matches_golden, compare_images, \
    heat_map, mean_flip
from rastercli.compare.maps import BRIGHTER, DARKER, MARKER
from rastercli.errors import RastercliError
from tests.helpers import write_png

# A textured 32×24 picture (FLIP and PSNR have something to see) and a region to change in it.
HEIGHT, WIDTH = 24, 32
REGION = (slice(8, 16), slice(10, 22))


def picture() -> np.ndarray:
    y, x = np.mgrid[0:HEIGHT, 0:WIDTH]
    return np.stack([x * 7, y * 9, (x + y) * 4 + 20], axis=-1).clip(0, 250).astype(np.uint8)


def brightened(image: np.ndarray, by: int, region=REGION) -> np.ndarray:
    changed = image.astype(np.int16)
    changed[region] += by
    return changed.clip(0, 255).astype(np.uint8)


def compare(*args):
    return CliRunner().invoke(main, ["compare", *[str(a) for a in args]])


def compare_json(*args) -> tuple[int, dict]:
    result = compare(*args, "--json")
    return result.exit_code, json.loads(result.stdout)


@pytest.fixture(params=["with FLIP", "without FLIP"])
def flip_or_not(request, monkeypatch):
    """Both installs: with flip-evaluator, and a plain one where importing it fails."""
    if request.param == "without FLIP":
        monkeypatch.setitem(sys.modules, "flip_evaluator", None)
    return request.param


@pytest.fixture
def without_flip(monkeypatch):
    monkeypatch.setitem(sys.modules, "flip_evaluator", None)


def test_identical_images_pass(tmp_path):
    path = write_png(tmp_path / "a.png", picture())
    result = compare(path, path)
    assert result.exit_code == 0, result.output
    assert result.output.startswith(f"{path}: PASS against {path}: identical")
    code, report = compare_json(path, path)
    assert code == 0
    assert report["metrics"]["max_difference"] == 0 and report["metrics"]["box"] is None
    assert report["metrics"]["psnr_db"] is None  # infinite
    assert report["verdict"] == "PASS" and report["failed"] == []


def breakages(golden: np.ndarray) -> dict[str, np.ndarray]:
    """What the default thresholds must catch, each as the changed image (RGBA: alpha)."""
    height, width = golden.shape[:2]
    square = golden.copy()
    square[10:20, 10:20] = (255, 0, 255)
    shifted = golden.copy()
    shifted[height // 2 + 1] = golden[height // 2]
    truncated = np.floor(np.clip(golden.astype(np.float64) - 0.5, 0, 255)).astype(np.uint8)
    one_pixel = golden.copy()
    one_pixel[3, 4] = golden[3, 4] // 2
    transparent = np.dstack([golden, np.full((height, width), 255, np.uint8)])
    transparent[:5, :5, 3] = 0
    return {"magenta square": square, "a row shifted": shifted, "truncation": truncated,
            "+2/255 everywhere": np.clip(golden.astype(np.int16) + 2, 0, 255).astype(np.uint8),
            "one pixel": one_pixel, "alpha": transparent}


@pytest.mark.parametrize("case", list(breakages(picture())))
def test_the_defaults_fail_every_breakage(tmp_path, flip_or_not, case):
    golden = np.tile(picture(), (20, 20, 1))  # 640×480, the default frame's size
    changed = breakages(golden)[case]
    if case == "alpha":  # a transparent render against the same image made opaque
        golden = np.dstack([golden, np.full(golden.shape[:2], 255, np.uint8)])
    expected = write_png(tmp_path / "golden.png", golden)
    actual = write_png(tmp_path / "actual.png", changed)
    result = compare(expected, actual)
    assert result.exit_code == 1, result.output
    assert ": FAIL against " in result.output


def test_a_rerender_with_another_thread_count_passes_byte_for_byte(tmp_path):
    from rastercli.pipeline import Renderer
    from rastercli.scene import load_scene, override

    scene = override(load_scene(), size=(160, 120))
    before = numba.get_num_threads()
    images = []
    try:
        for threads in (1, 2):
            numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))
            images.append(Renderer(scene).render())
    finally:
        numba.set_num_threads(before)
    assert np.array_equal(images[0], images[1])
    result = compare(write_png(tmp_path / "one.png", images[0]),
                     write_png(tmp_path / "two.png", images[1]))
    assert result.exit_code == 0, result.output


def test_a_failure_line_says_how_many_where_the_worst_and_the_bias(tmp_path):
    golden = picture()
    changed = golden.copy()
    changed[5:7, 20:23] = 0  # 6 pixels, darker
    changed[6, 21] = (1, 2, 3)
    expected = write_png(tmp_path / "golden.png", golden)
    actual = write_png(tmp_path / "actual.png", changed)
    diff = tmp_path / "d.png"
    result = compare(expected, actual, "--diff", diff)
    assert result.exit_code == 1
    line = result.output.strip()
    assert "\n" not in line
    worst_x, worst_y = np.unravel_index(
        np.abs(changed.astype(int) - golden).max(-1).argmax(), golden.shape[:2])[::-1]
    bias = (changed.astype(float) - golden).mean()
    assert line.startswith(f"{actual}: FAIL against {expected}: 6 pixels differ (0.781 %)")
    assert "in x 20…22, y 5…6" in line
    assert (f"at ({worst_x}, {worst_y}): expected {tuple(int(v) for v in golden[worst_y, worst_x])}"
            f", actual {tuple(int(v) for v in changed[worst_y, worst_x])}") in line
    assert f"bias {bias:+.3f}/255" in line
    assert line.endswith(f"diff {diff}") or f"diff {diff}, FLIP map" in line
    code, report = compare_json(expected, actual)
    assert code == 1
    assert report["metrics"]["pixels_differing"] == 6
    assert report["metrics"]["box"] == [20, 5, 22, 6]
    assert report["metrics"]["bias"] == pytest.approx(bias)
    assert report["failed"] == ["max_difference", "max_over"]


def test_the_heat_map_is_signed_and_shows_a_single_pixel():
    golden = np.full((60, 80, 3), 100, np.uint8)
    changed = golden.copy()
    changed[10:14, 10:14] += 80  # brighter
    changed[40:44, 50:54] -= 80  # darker
    changed[30, 70] += 1  # one pixel, one step
    heat = heat_map(golden, changed).astype(int)
    assert tuple(heat[12, 12]) == BRIGHTER[1]
    assert tuple(heat[42, 52]) == DARKER[1]
    assert tuple(heat[30, 70]) == BRIGHTER[0]
    # A ring around the single pixel, three pixels out, and nothing bright elsewhere near it.
    assert all(tuple(heat[y, x]) == MARKER for y, x in ((27, 70), (33, 70), (30, 67), (30, 73),
                                                        (27, 67), (33, 73)))
    # Inside the ring only the pixel itself is coloured: the rest is the dimmed golden.
    inside = heat[28:33, 68:73].copy()
    inside[2, 2] = round(100 * 0.25)
    assert (inside == round(100 * 0.25)).all()
    assert heat[0, 0].max() == round(100 * 0.25)  # the golden, dimmed, behind


def test_presets_set_the_bar(tmp_path, without_flip):
    golden = np.tile(picture(), (20, 20, 1))
    expected = write_png(tmp_path / "golden.png", golden)
    one_step = golden.copy()
    one_step[3, 4, 0] += 1
    small = write_png(tmp_path / "small.png", one_step)
    plus2 = write_png(tmp_path / "plus2.png", np.clip(golden.astype(int) + 2, 0, 255)
                      .astype(np.uint8))
    assert compare(expected, small).exit_code == 0  # same-renderer: 1/255 on one pixel
    assert compare(expected, small, "--preset", "exact").exit_code == 1
    assert compare(expected, plus2, "--preset", "cross-renderer").exit_code == 0
    assert compare(expected, plus2, "--preset", "cross-renderer",
                   "--tolerance", "1").exit_code == 1
    assert Thresholds() == PRESETS["same-renderer"]
    preset_option = next(p for p in main.commands["compare"].params if p.name == "preset")
    assert list(preset_option.type.choices) == list(PRESETS)
    code, report = compare_json(expected, small, "--preset", "exact", "--max-difference", "1")
    assert report["thresholds"] == {"tolerance": 0, "max_over": 0.0, "max_difference": 1,
                                    "min_psnr": None, "max_flip": None}
    assert report["failed"] == ["max_over"] and code == 1


# Each threshold of the cross-renderer preset, set so that the 40/255 change passes it, and
# so that it fails.
LAX = {"max_over": ["--max-over", "1"], "min_psnr": ["--min-psnr", "0"],
       "max_flip": ["--max-flip", "1"], "max_difference": ["--max-difference", "255"]}
STRICT = {"max_over": ["--max-over", "0"], "min_psnr": ["--min-psnr", "99"],
          "max_flip": ["--max-flip", "0"], "max_difference": ["--max-difference", "39"]}


@pytest.mark.parametrize("threshold", sorted(STRICT))
def test_each_threshold_fails_on_its_own(tmp_path, threshold):
    expected = write_png(tmp_path / "expected.png", picture())
    actual = write_png(tmp_path / "actual.png", brightened(picture(), 40))
    preset = ["--preset", "cross-renderer"]
    all_lax = [option for name in LAX for option in LAX[name]]
    assert compare(expected, actual, *preset, *all_lax).exit_code == 0
    options = [option for name in LAX if name != threshold for option in LAX[name]]
    options += STRICT[threshold]
    code, report = compare_json(expected, actual, *preset, *options)
    assert code == 1
    assert report["failed"] == [threshold] and report["verdict"] == "FAIL"
    line = compare(expected, actual, *preset, *options).output
    assert line.split("; fails ")[1].split()[0] == threshold.replace("_", "-")


def test_json_carries_every_metric_with_known_values(tmp_path):
    # One channel of one pixel off by 10 in a 10×10 image: MSE = 10² / 300.
    image = np.full((10, 10, 3), 128, np.uint8)
    off = image.copy()
    off[3, 4, 1] += 10
    expected = write_png(tmp_path / "expected.png", image)
    actual = write_png(tmp_path / "actual.png", off)
    code, report = compare_json(expected, actual, "--diff", tmp_path / "d.png",
                                "--preset", "cross-renderer", "--max-over", "0.05")
    assert code == 0
    metrics = report["metrics"]
    assert metrics["max_difference"] == 10
    assert metrics["share_over_tolerance"] == pytest.approx(0.01)
    assert metrics["rmse"] == pytest.approx(math.sqrt(100 / 300))
    assert metrics["psnr_db"] == pytest.approx(10 * math.log10(255 ** 2 * 3))
    assert metrics["worst"] == {"x": 4, "y": 3, "expected": [128, 128, 128],
                                "actual": [128, 138, 128]}
    assert 0 < metrics["mean_flip"] < 0.02
    assert (report["width"], report["height"]) == (10, 10)
    assert report["diff"] == str(tmp_path / "d.png")
    assert report["flip_map"] == str(tmp_path / "d.flip.png")
    flip_map = np.asarray(Image.open(tmp_path / "d.flip.png"))
    # Brightest where the pixel changed: the magma map grows with the error.
    assert np.unravel_index(flip_map.sum(axis=-1).argmax(), (10, 10)) == (3, 4)


def test_flip_is_zero_for_identical_images_and_grows_with_the_difference():
    image = picture()
    means = [mean_flip(image, brightened(image, by)) for by in (0, 2, 8, 32, 128)]
    assert means[0] == 0.0
    assert all(a < b for a, b in zip(means, means[1:])), means


def test_alpha_counts_and_an_image_without_it_is_opaque(tmp_path):
    gray = (np.arange(64, dtype=np.uint8).reshape(8, 8) * 4)
    as_l = tmp_path / "gray.png"
    Image.fromarray(gray, "L").save(as_l)
    rgba = np.dstack([gray] * 3 + [np.full_like(gray, 255)])
    as_rgba = write_png(tmp_path / "rgba.png", rgba)
    assert compare(as_l, as_rgba).exit_code == 0
    rgba[2, 2, 3] = 254
    code, report = compare_json(as_l, write_png(tmp_path / "alpha.png", rgba), "--preset",
                                "exact")
    assert code == 1 and report["metrics"]["worst"]["actual"][3] == 254


def test_errors_are_one_line_exit_2_and_json_too(tmp_path):
    image = write_png(tmp_path / "a.png", picture())
    smaller = write_png(tmp_path / "small.png", picture()[:10, :10])
    not_an_image = tmp_path / "notes.png"
    not_an_image.write_text("not a PNG")
    cases = {
        "missing.png": (image, tmp_path / "missing.png"),
        "is 32×24": (image, smaller),
        "not an image": (not_an_image, image),
        "must be a .png": (image, image, "--diff", tmp_path / "d.jpg"),
        "is a file, not a folder": (image, image, "--diff", tmp_path / "notes.png" / "d.png"),
        "both be files or both be folders": (tmp_path, image),
    }
    for words, args in cases.items():
        result = compare(*args)
        assert result.exit_code == 2, (words, result.output)
        assert result.output.count("\n") == 1 and words in result.output, result.output
        code, report = compare_json(*args)
        assert code == 2 and report["verdict"] == "ERROR" and words in report["error"]
    code, report = compare_json(image, image, "--max-flip", "nan")
    assert code == 2 and "finite" in report["error"]
    assert not list(tmp_path.glob("d*"))


def test_without_flip_asking_for_it_is_not_exit_1(tmp_path, without_flip):
    image = write_png(tmp_path / "a.png", picture())
    result = compare(image, image, "--max-flip", "0.05")
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        "Error: --max-flip: the FLIP metric needs the flip-evaluator package: "
        "pip install 'rastercli[compare]'"]
    line = compare(image, image).output
    assert "mean FLIP not computed (no flip-evaluator)" in line


def test_a_diff_that_cannot_be_written_is_not_exit_1(tmp_path, monkeypatch):
    import rastercli.compare.files

    def full_disk(path, image):
        raise RastercliError(f"cannot write {str(path)!r}: No space left on device")

    monkeypatch.setattr(rastercli.compare.files, "write_png", full_disk)
    image = write_png(tmp_path / "a.png", picture())
    result = compare(image, image, "--diff", tmp_path / "d.png")
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        f"Error: cannot write {str(tmp_path / 'd.png')!r}: No space left on device"]


def golden_folders(tmp_path):
    """golden/ and out/: same.png equal, sub/changed.png differs, gone.png has no render and
    new.png no golden."""
    golden, out = tmp_path / "golden", tmp_path / "out"
    for folder in (golden / "sub", out / "sub"):
        folder.mkdir(parents=True)
    for folder in (golden, out):
        write_png(folder / "same.png", picture())
    write_png(golden / "sub" / "changed.png", picture())
    write_png(out / "sub" / "changed.png", brightened(picture(), 40))
    write_png(golden / "gone.png", picture())
    write_png(out / "new.png", brightened(picture(), 9))
    return golden, out


def test_folders_a_line_each_and_a_summary(tmp_path):
    golden, out = golden_folders(tmp_path)
    result = compare(golden, out, "--diff", tmp_path / "diffs")
    assert result.exit_code == 1, result.output
    lines = result.output.strip().splitlines()
    assert lines[0] == f"{golden / 'gone.png'}: MISSING: no {out / 'gone.png'} (delete the " \
                       f"golden by hand if it is gone for good)"
    assert lines[1] == f"{out / 'new.png'}: NEW: no golden {golden / 'new.png'}"
    assert lines[2].startswith(f"{out / 'same.png'}: PASS against {golden / 'same.png'}")
    assert lines[3].startswith(f"{out / 'sub/changed.png'}: FAIL against "
                               f"{golden / 'sub/changed.png'}: 96 pixels differ")
    assert lines[4] == ("4 files: 1 passed, 1 failed, 1 missing from "
                        f"{out}, 1 without a golden (accept renders as goldens with --update)")
    assert sorted(p.relative_to(tmp_path / "diffs").as_posix()
                  for p in (tmp_path / "diffs").rglob("*.png"))[-1] == "sub/changed.png"
    code, report = compare_json(golden, out)
    assert code == 1 and report["verdict"] == "FAIL"
    assert [f["status"] for f in report["files"]] == ["MISSING", "NEW", "PASS", "FAIL"]
    assert report["counts"]["FAIL"] == 1


def test_update_accepts_what_differs_and_nothing_else(tmp_path):
    golden, out = golden_folders(tmp_path)
    same_before = (golden / "same.png").stat()
    result = compare(golden, out, "--update")
    assert result.exit_code == 1, result.output  # gone.png is still missing
    assert "2 updated" in result.output.strip().splitlines()[-1]
    assert (golden / "sub" / "changed.png").read_bytes() == \
        (out / "sub" / "changed.png").read_bytes()
    assert (golden / "new.png").read_bytes() == (out / "new.png").read_bytes()
    assert (golden / "same.png").stat().st_mtime_ns == same_before.st_mtime_ns
    assert (golden / "gone.png").exists()
    (golden / "gone.png").unlink()
    assert compare(golden, out).exit_code == 0
    # A first --update creates the folder of goldens.
    first = tmp_path / "first"
    assert compare(first, out).exit_code == 2 and not first.exists()
    assert compare(first, out, "--update").exit_code == 0
    assert (first / "sub" / "changed.png").read_bytes() == \
        (out / "sub" / "changed.png").read_bytes()
    # One file: a missing golden is written only with --update.
    fresh = tmp_path / "fresh.png"
    assert compare(fresh, out / "new.png").exit_code == 2 and not fresh.exists()
    result = compare(fresh, out / "new.png", "--update")
    assert result.exit_code == 0 and result.output.startswith(f"{fresh}: UPDATED")
    assert fresh.read_bytes() == (out / "new.png").read_bytes()


def test_the_pytest_helper_fails_with_one_short_paragraph(tmp_path, monkeypatch):
    golden = write_png(tmp_path / "car.png", picture())
    assert_matches_golden(picture(), golden)
    assert not (tmp_path / "car.actual.png").exists()
    with pytest.raises(AssertionError) as failure:
        assert_matches_golden(brightened(picture(), 40), golden)
    message = str(failure.value)
    assert "\n" not in message and len(message) < 700, message
    assert "FAIL against" in message and str(tmp_path / "car.diff.png") in message
    assert "RASTERCLI_UPDATE_GOLDEN=1" in message
    assert (tmp_path / "car.actual.png").exists()
    monkeypatch.setenv("RASTERCLI_UPDATE_GOLDEN", "1")
    assert_matches_golden(brightened(picture(), 40), golden)
    monkeypatch.delenv("RASTERCLI_UPDATE_GOLDEN")
    assert_matches_golden(brightened(picture(), 40), golden)
    with pytest.raises(AssertionError, match="no golden image"):
        assert_matches_golden(picture(), tmp_path / "none.png")


def test_thresholds_replace_checks_names_and_a_comparison_prints_short():
    assert dataclasses.replace(Thresholds(), tolerance=3).tolerance == 3
    with pytest.raises(ValueError, match="unknown preset"):
        Thresholds.preset("close")
    comparison = compare_images(picture(), brightened(picture(), 40))
    assert "flip_map" not in repr(comparison) and len(repr(comparison)) < 1000
