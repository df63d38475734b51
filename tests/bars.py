"""The bars an image is held to against another: golden images, the independent reference, OpenGL.

Each bar is set just outside what today's renders achieve (the numbers are beside each), and
tests/test_bars.py shows that each rejects a deliberately broken render: a uniform +2/255 or
+1/255, one row shifted, a perturbed shininess.

A bar bounds four things, because each alone lets a broken renderer through: the share of pixels
within `tolerance` (307 pixels of 640×480 at 0.1 % could be anything), the largest difference,
the PSNR (a uniform +2/255 is 42 dB with no pixel over 2/255), and the bias: the mean signed
difference (actual - expected) of each channel over every pixel, which a few pixels off by a texel
keep near 0 and any systematic shift does not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rastercli.compare import ImageDifference, difference


@dataclass(frozen=True)
class Bar:
    name: str
    tolerance: int  # in 1/255: a pixel is within it when every channel is
    min_share_within: float
    min_psnr_db: float
    max_abs_bias: float  # in 1/255, per channel
    max_difference: int = 255  # in 1/255

    def failures(self, expected: np.ndarray, actual: np.ndarray) -> list[str]:
        """What of this bar `actual` breaks against `expected` (both (H, W, 3) uint8); [] passes."""
        result = difference(expected, actual, tolerance=self.tolerance)
        bias = channel_bias(expected, actual)
        failed = []
        if 1.0 - result.share_over_tolerance < self.min_share_within:
            failed.append(f"{100 * (1 - result.share_over_tolerance):.4f} % within "
                          f"{self.tolerance}/255 < {100 * self.min_share_within:g} %")
        if result.max_difference > self.max_difference:
            failed.append(f"max difference {result.max_difference}/255 > {self.max_difference}")
        if result.psnr_db < self.min_psnr_db:
            failed.append(f"PSNR {result.psnr_db:.2f} dB < {self.min_psnr_db:g} dB")
        if np.abs(bias).max() > self.max_abs_bias:
            failed.append(f"bias {format_bias(bias)} beyond ±{self.max_abs_bias:g}/255")
        return failed

    def judge(self, expected: np.ndarray, actual: np.ndarray) -> tuple[bool, str]:
        """(passes, one line with every metric and what fails)."""
        result = difference(expected, actual, tolerance=self.tolerance)
        failed = self.failures(expected, actual)
        line = f"{summary(result, channel_bias(expected, actual))}"
        return not failed, line + (f"; fails the {self.name} bar: " + "; ".join(failed)
                                   if failed else "")

    def check(self, expected: np.ndarray, actual: np.ndarray) -> None:
        """Raise AssertionError naming what fails."""
        ok, line = self.judge(expected, actual)
        assert ok, line


def channel_bias(expected: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """(3,) float64: the mean of actual - expected per channel, in 1/255."""
    delta = actual.astype(np.float64) - expected.astype(np.float64)
    return delta.reshape(-1, delta.shape[-1]).mean(axis=0)


def format_bias(bias: np.ndarray) -> str:
    return "(" + ", ".join(f"{b:+.5f}" for b in bias) + ")/255"


def summary(result: ImageDifference, bias: np.ndarray) -> str:
    return f"{result.summary()}, bias {format_bias(bias)}"


# Golden images against today's renders: 8 of 15 byte for byte, the worst (diffuse-t0) 7
# pixels off by 1/255: 99.3 dB, bias ≤ 1e-5. 90 dB is ~60 channel values off by one step at
# 640×480, room for another CPU's libm in the last bit, and far above a uniform +1/255 (48 dB).
GOLDEN = Bar("golden", tolerance=1, min_share_within=1.0, min_psnr_db=90.0,
             max_abs_bias=0.001, max_difference=1)

# The independent reference against rastercli, every case of tests/test_against_reference.py:
# today no pixel is over 1/255, the worst PSNR is 81.7 dB (the blob from inside, diffuse), most
# cases are byte for byte, the worst bias 0.00017/255. The README claims ≥ 80 dB.
REFERENCE = Bar("reference", tolerance=1, min_share_within=0.9999, min_psnr_db=80.0,
                max_abs_bias=0.001)

# OpenGL (llvmpipe) against rastercli, tests/test_gl_crosscheck.py. Default scene, every mode:
# today ≥ 99.9945 % within 2/255 (17 pixels over, texel-boundary pixels, up to 188/255), PSNR
# ≥ 52.95 dB, bias ≤ 0.0029/255; the README claims ≥ 99.99 %. The blob, outside and inside: ≥
# 99.935 % within 2/255, PSNR ≥ 56.29 dB, bias ≤ 0.0023/255. A uniform +2/255 has bias 2.
GL_DEFAULT = Bar("OpenGL default scene", tolerance=2, min_share_within=0.9999, min_psnr_db=50.0,
                 max_abs_bias=0.01)
GL_BLOB = Bar("OpenGL blob", tolerance=2, min_share_within=0.999, min_psnr_db=54.0,
              max_abs_bias=0.01)

# OpenGL's trilinear (glGenerateMipmap, GL_LINEAR_MIPMAP_LINEAR) against the reference's, which
# follows the spec exactly: llvmpipe takes λ from finite differences over 2×2 pixel quads, not
# analytic derivatives, and filters with its own fixed-point weights, so the two differ over
# whole minified regions by a step or two. Measured (combined mode, t = 0.5): the default scene
# at 640×480 99.593 % within 2/255, 59.56 dB, bias ≤ 0.0047/255; the textured scene at 640×360
# (its 8-texel wheel checker minified) 98.206 %, 52.50 dB, bias ≤ 0.0184/255. A rastercli that
# follows the spec as the reference does (its bilinear is within 2/255 of the reference's at
# ≥ 89 dB) lands where the reference does; bilinear instead of trilinear is 22-34 dB away.
GL_TRILINEAR_DEFAULT = Bar("OpenGL trilinear, default scene", tolerance=2, min_share_within=0.995,
                           min_psnr_db=57.0, max_abs_bias=0.01)
GL_TRILINEAR_TEXTURED = Bar("OpenGL trilinear, textured scene", tolerance=2,
                            min_share_within=0.975, min_psnr_db=50.0, max_abs_bias=0.03)

# OpenGL's anisotropic filtering (GL_TEXTURE_MAX_ANISOTROPY 16 on glGenerateMipmap's mipmaps)
# against rastercli's, which follows the spec's N trilinear probes along the footprint's longer
# axis. llvmpipe (Mesa 22.3) filters with its own elliptical weighted average, Gaussian weights
# over the texels of the footprint's ellipse, from per-quad finite differences: a different
# filter by design, so the pictures agree in the large and part at minified high-frequency detail
# (the textured scene's 8-texel tyre checker, where the spec's probes at level log2(ρmax/N) keep
# more of the pattern than llvmpipe's ellipse does). Measured (combined mode, t = 0.5), share
# within 2/255, PSNR, largest |bias|: default scene 640×480 98.195 %, 38.84 dB, 0.163/255;
# 1920×1080 99.280 %, 45.67 dB, 0.042/255; textured scene 640×480 90.318 %, 29.22 dB,
# 0.867/255; 1920×1080 94.923 %, 33.01 dB, 0.484/255. rastercli's bilinear against the same GL
# frames: 97.938 % / 33.85 dB / 0.277, 99.215 % / 42.61 dB / 0.049, 89.244 % / 22.15 dB / 2.455,
# 94.623 % / 27.56 dB / 0.938, which each bar rejects. rastercli's trilinear lands as close
# to llvmpipe's anisotropic as its own anisotropic does (llvmpipe's ellipse keeps about
# trilinear's detail), so these bars do not tell the two apart: the reference does.
GL_ANISOTROPIC = {
    ("default", (640, 480)): Bar("OpenGL anisotropic, default scene, 640×480", tolerance=2,
                                 min_share_within=0.978, min_psnr_db=38.0, max_abs_bias=0.2),
    ("default", (1920, 1080)): Bar("OpenGL anisotropic, default scene, 1920×1080", tolerance=2,
                                   min_share_within=0.99, min_psnr_db=45.0, max_abs_bias=0.06),
    ("textured", (640, 480)): Bar("OpenGL anisotropic, textured scene, 640×480", tolerance=2,
                                  min_share_within=0.90, min_psnr_db=28.5, max_abs_bias=1.0),
    ("textured", (1920, 1080)): Bar("OpenGL anisotropic, textured scene, 1920×1080",
                                    tolerance=2, min_share_within=0.945, min_psnr_db=32.5,
                                    max_abs_bias=0.6),
}

# The ordinary OpenGL program of tests/gl_ordinary.py (the speed comparison's other side) against
# rastercli, tests/test_gl_ordinary.py, at 640×480, t = 0.5: not exact by design (GL's own
# sampling, a 24-bit depth buffer, float32, no fallbacks), so these only say it draws the same
# picture. Measured: the default scene 99.997 % within 3/255, 59.99 dB, bias ≤ 0.0005/255; the
# textured scene 99.979 %, 44.26 dB, bias ≤ 0.0015/255; the textured scene with trilinear and
# msaa 4 (GL's per-quad LOD and sample positions) 98.798 %, 44.57 dB, bias ≤ 0.023/255.
GL_ORDINARY = Bar("ordinary OpenGL program", tolerance=3, min_share_within=0.999,
                  min_psnr_db=42.0, max_abs_bias=0.01)
GL_ORDINARY_FILTERED = Bar("ordinary OpenGL program, trilinear and msaa", tolerance=3,
                           min_share_within=0.98, min_psnr_db=42.0, max_abs_bias=0.05)
