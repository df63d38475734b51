"""Phong's pow (rastercli.kernels.powers.pow_run) against the exact power: within its bound
2^-51 · (4 + |t|) relative, t = e · ln c, and exact where the render spec needs it to be."""

import math
from decimal import Context, Decimal

import numpy as np
from numba import njit

from rastercli.kernels.powers import pow_run


@njit  # not cached: a cache of it would keep an old pow_run
def _pow_run(base, exponent):
    """pow_run over whole arrays, in runs of 256 as the shader calls it."""
    n = base.shape[0]
    out = np.empty(n)
    for start in range(0, n, 256):
        stop = min(n, start + 256)
        pow_run(base[start:stop], exponent[start:stop], out[start:stop], stop - start)
    return out


def _exact(c: float, e: float) -> Decimal:
    return Context(prec=40).power(Decimal(c), Decimal(e))


def _bases_and_exponents() -> tuple[np.ndarray, np.ndarray]:
    """Phong's bases, (0, 1] and just above, and exponents 0…10^5 (glTF's reach 8·10^4)."""
    rng = np.random.default_rng(20261225)
    n = 3000
    base = np.concatenate([rng.random(n), 1.0 - 10.0 ** rng.uniform(-16, -1, n),
                           1.0 + rng.integers(1, 4, n) * 2.0 ** -52, [5e-324, 1e-310, 2e-308]])
    exponent = np.concatenate([10.0 ** rng.uniform(-3, 5, n), rng.uniform(0, 300, n),
                               rng.uniform(0, 2000, n), [1e-3, 1e-3, 1e-3]])
    return base, exponent


def test_pow_run_is_within_its_bound_of_the_exact_power():
    base, exponent = _bases_and_exponents()
    out = _pow_run(base, exponent)
    worst = 0.0
    checked = 0
    for c, e, o in zip(base.tolist(), exponent.tolist(), out.tolist()):
        t = e * math.log(c)
        if t < -708.0:  # the result's own underflow, below
            continue
        exact = _exact(c, e)
        error = float(abs((Decimal(o) - exact) / exact)) / 2.0 ** -51
        worst = max(worst, error / (4.0 + abs(t)))
        checked += 1
    assert checked > 8000
    assert worst <= 1.0, worst


def test_pow_run_is_exact_where_the_spec_needs_it():
    exponent = np.array([0.0, 1.0, 25.0, 79999.5, 1e300])
    assert _pow_run(np.ones(5), exponent).tolist() == [1.0] * 5  # 1^e
    base = np.array([1e-300, 0.3, 1.0, 1.5, 5e-324])
    assert _pow_run(base, np.zeros(5)).tolist() == [1.0] * 5  # c^0
    assert _pow_run(np.array([0.5, 0.25]), np.array([1.0, 0.5])).tolist() == [0.5, 0.5]


def test_pow_run_gives_zero_below_the_smallest_normal_float():
    base = np.array([0.5, 0.5, 1e-5, 0.9])
    exponent = np.array([1022.0, 1023.0, 100.0, 1e7])
    out = _pow_run(base, exponent)
    assert abs(out[0] / 2.0 ** -1022 - 1.0) < 2.0 ** -51 * (4 + 709)
    assert out[1:].tolist() == [0.0, 0.0, 0.0]
