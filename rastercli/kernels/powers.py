"""Phong's pow for a run of fragments, as code LLVM vectorizes.

numba's `c ** e` is a call of the C library's pow per element, which no loop around it can
vectorize (numba has no vector maths library here), and in combined mode that call was the
largest part of the lighting. pow_run computes the same function with the arithmetic in the
open: c = 2^E · m with m in [1/√2, √2) from the bits of c, log m = 2·atanh(s) with
s = (m - 1)/(m + 1) as a series in s², log c = E·ln 2 + log m, then e^t for t = e·log c as
2^k · e^r, with k = round(t/ln 2), r = t - k·ln 2 (ln 2 in two parts, so that k·ln 2 is exact),
and e^r a Taylor polynomial. Conversions between int64 and float64 go through the bits (a float
in [2^52, 2^53) holds an integer in its low bits), because the CPUs this targets have no packed
instruction for them. So every loop below is straight-line arithmetic on whole arrays.

Accuracy (render spec, "PixelShading"; tests/test_powers.py): the relative error against the
exact power is within 2^-51 · (4 + |t|), so where the term can be seen at all (a power above
2^-10, |t| < 7) within 22 units in the last place, which moves an 8-bit value only where the
colour lies that close to a rounding tie; pow(1, e) = pow(c, 0) = 1 exactly; a power below
2^-1022 (t below -708.4) is 0.
"""

import math
from decimal import Decimal, getcontext

import numpy as np

from rastercli.kernels import helper


def _ln2_parts() -> tuple[float, float]:
    """ln 2 as hi + lo: hi with its last 32 bits of mantissa zero, so that k·hi is exact for any
    |k| < 2^20, and lo the rest, rounded."""
    hi = np.array([math.log(2.0)]).view(np.int64)
    hi &= ~np.int64(0xFFFFFFFF)
    hi_value = float(hi.view(np.float64)[0])
    getcontext().prec = 60
    return hi_value, float(Decimal(2).ln() - Decimal(hi_value))


LN2_HI, LN2_LO = _ln2_parts()
_INV_LN2 = 1.0 / math.log(2.0)
_MANTISSA = np.uint64((1 << 52) - 1)
_EXPONENT_ZERO = np.uint64(1023 << 52)  # the bits of 1.0: a mantissa in [1, 2)
_EXPONENT_MINUS_ONE = np.uint64(1022 << 52)  # the bits of 0.5: a mantissa in [0.5, 1)
_TWO_52 = 2.0 ** 52
_TWO_52_BITS = np.uint64(1075 << 52)  # the bits of 2^52
_SQRT2_MANTISSA = np.uint64(np.array([math.sqrt(2.0)]).view(np.uint64)[0] & _MANTISSA)
_SHIFT = np.uint64(52)
_SMALLEST_NORMAL = 2.0 ** -1022
_SUBNORMAL_SCALE = 2.0 ** 54
_UNDERFLOW = -1022.0 * math.log(2.0)  # e^t below 2^-1022: 0
_OVERFLOW = 709.0  # e^t near the largest float: inf (no base of Phong's comes near)
# 2·atanh(s) = 2s + s·z·A(z), z = s², A(z) = Σ 2/(2j + 1)·z^(j - 1), j = 1…11: |s| ≤ 0.1716,
# so the first term left out is below 2^-60 of the sum.
A1, A2, A3, A4, A5, A6, A7, A8, A9, A10, A11 = (2.0 / (2 * j + 1) for j in range(1, 12))
# e^r = Σ r^j / j!, j = 0…13: |r| ≤ ln 2 / 2, so the first term left out is below 2^-57.
E0, E1, E2, E3, E4, E5, E6, E7, E8, E9, E10, E11, E12, E13 = (
    1.0 / math.factorial(j) for j in range(14))


@helper(nogil=True, _nrt=False, error_model="numpy")
def pow_run(base, exponent, out, count, bits, floats):
    """out[i] = base[i] ** exponent[i] for i < count, for base > 0 and exponent >= 0, both
    finite (the caller selects other cases away). bits (2, n) uint64 is scratch, and floats
    (2, n) float64 a view of the same memory."""
    a, b = bits[0], bits[1]
    af, bf = floats[0], floats[1]
    for i in range(count):  # subnormal bases scaled to normal ones, their exponent kept aside
        c = base[i]
        small = c < _SMALLEST_NORMAL
        af[i] = c * _SUBNORMAL_SCALE if small else c
        out[i] = -54.0 if small else 0.0
    for i in range(count):  # c = 2^E · m: m's bits into a, E + 1023 as the float 2^52 + E
        x = a[i]
        mantissa = x & _MANTISSA
        high = mantissa > _SQRT2_MANTISSA  # m in [√2, 2): m/2, E + 1
        a[i] = mantissa | (_EXPONENT_MINUS_ONE if high else _EXPONENT_ZERO)
        b[i] = ((x >> _SHIFT) + np.uint64(high)) | _TWO_52_BITS
    for i in range(count):  # e^(e·log c) = 2^k · e^r: e^r into out, 2^52 + 1023 + k into b
        m = af[i]
        e = (bf[i] - _TWO_52) - 1023.0 + out[i]
        s = (m - 1.0) / (m + 1.0)
        z = s * s
        z2 = z * z  # the polynomials by Estrin's scheme: short chains of dependent steps
        z4 = z2 * z2
        p = (((A1 + A2 * z) + (A3 + A4 * z) * z2) + ((A5 + A6 * z) + (A7 + A8 * z) * z2) * z4
             + ((A9 + A10 * z) + A11 * z2) * (z4 * z4))
        log_c = e * LN2_HI + (e * LN2_LO + (2.0 * s + s * (z * p)))
        t = exponent[i] * log_c
        under = t < _UNDERFLOW
        over = t > _OVERFLOW
        t = 0.0 if under | over else t
        k = np.floor(t * _INV_LN2 + 0.5)
        r = (t - k * LN2_HI) - k * LN2_LO
        r2 = r * r
        r4 = r2 * r2
        q = ((((E0 + E1 * r) + (E2 + E3 * r) * r2) + ((E4 + E5 * r) + (E6 + E7 * r) * r2) * r4)
             + (((E8 + E9 * r) + (E10 + E11 * r) * r2) + (E12 + E13 * r) * r4) * (r4 * r4))
        out[i] = 0.0 if under else (math.inf if over else q)
        bf[i] = (k + 1023.0) + _TWO_52
    for i in range(count):  # 2^k from its biased exponent
        a[i] = (b[i] & _MANTISSA) << _SHIFT
    for i in range(count):
        out[i] *= af[i]
