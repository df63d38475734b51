"""Phong's pow for a run of fragments, as code LLVM vectorizes.

numba's `c ** e` is a call of the C library's pow per element, which no loop around it can
vectorize (numba has no vector maths library here), and in combined mode that call was the
largest part of the lighting. pow_run computes the same function with the arithmetic in the
open: c = 2^E · m with m in [1/√2, √2) from the bits of c, log m = 2·atanh(s) with
s = (m - 1)/(m + 1) as a series in s², log c = E·ln 2 + log m, then e^t for t = e·log c as
2^k · e^r, with k = round(t/ln 2), r = t - k·ln 2 (ln 2 in two parts, so that k·ln 2 is exact),
and e^r a Taylor polynomial. The bits are read and written by bitcasts in registers (_bits,
_float), and integers become floats through them (a float in [2^52, 2^53) holds an integer in
its low bits): the CPUs this targets have no packed instruction for a conversion between
int64 and float64. So the loop is straight-line arithmetic, and LLVM vectorizes it.

Accuracy (render spec, "PixelShading"; tests/test_powers.py): the relative error against the
exact power is within 2^-51 · (4 + |t|), so where the term can be seen at all (a power above
2^-10, |t| < 7) within 22 units in the last place, which moves an 8-bit value only where the
colour lies that close to a rounding tie; pow(1, e) = pow(c, 0) = 1 exactly; a power below
2^-1022 (t below -708.4) is 0.
"""

import math
from decimal import Context, Decimal

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic

from rastercli.kernels import helper


def _ln2_parts() -> tuple[float, float]:
    """ln 2 as hi + lo: hi with its last 32 bits of mantissa zero, so that k·hi is exact for any
    |k| < 2^20, and lo the rest, rounded."""
    hi = np.array([math.log(2.0)]).view(np.int64)
    hi &= ~np.int64(0xFFFFFFFF)
    hi_value = float(hi.view(np.float64)[0])
    digits = Context(prec=60)  # a context of its own: the process's stays as it was
    return hi_value, float(digits.subtract(digits.ln(Decimal(2)), Decimal(hi_value)))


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


@intrinsic
def _bits(typingctx, x):
    """The bits of a float64 as a uint64: a bitcast, which is no instruction at all."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))
    return types.uint64(types.float64), codegen


@intrinsic
def _float(typingctx, x):
    """The float64 whose bits a uint64 holds."""
    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())
    return types.float64(types.uint64), codegen


@helper(nogil=True, _nrt=False, error_model="numpy")
def pow_run(base, exponent, out, count):
    """out[i] = base[i] ** exponent[i] for i < count, for base > 0 and exponent >= 0, both
    finite (the caller selects other cases away). One loop without branches."""
    for i in range(count):
        # c = 2^E · m, m in [1/√2, √2), from the bits (a subnormal c scaled to a normal one
        # first, its exponent kept aside); E as the float (2^52 + E + 1023) - 2^52 - 1023.
        c = base[i]
        small = c < _SMALLEST_NORMAL
        x = _bits(c * _SUBNORMAL_SCALE if small else c)
        mantissa = x & _MANTISSA
        high = mantissa > _SQRT2_MANTISSA  # m in [√2, 2): m/2, E + 1
        m = _float(mantissa | (_EXPONENT_MINUS_ONE if high else _EXPONENT_ZERO))
        biased = _float(((x >> _SHIFT) + np.uint64(high)) | _TWO_52_BITS)
        e = (biased - _TWO_52) - 1023.0 - (54.0 if small else 0.0)
        # log c = E·ln 2 + 2·atanh(s), s = (m - 1)/(m + 1); the polynomials by Estrin's
        # scheme, whose chains of dependent steps are short.
        s = (m - 1.0) / (m + 1.0)
        z = s * s
        z2 = z * z
        z4 = z2 * z2
        p = (((A1 + A2 * z) + (A3 + A4 * z) * z2) + ((A5 + A6 * z) + (A7 + A8 * z) * z2) * z4
             + ((A9 + A10 * z) + A11 * z2) * (z4 * z4))
        log_c = e * LN2_HI + (e * LN2_LO + (2.0 * s + s * (z * p)))
        # e^t = 2^k · e^r, k = round(t/ln 2), r = t - k·ln 2.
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
        # 2^k from its biased exponent k + 1023, the low bits of the float 2^52 + k + 1023.
        scale = _float((_bits((k + 1023.0) + _TWO_52) & _MANTISSA) << _SHIFT)
        out[i] = 0.0 if under else (math.inf if over else q * scale)
