"""The Neimark-Sacker and period-doubling test functions of PeriodicOrbitProblem: the plain products'
signs and zeros, without their overflow or underflow for many multipliers."""

from types import SimpleNamespace

import mpmath
import numpy as np
import pytest

from shimmylib.engines.continuation import CycleRecord, PeriodicOrbitProblem, PointKind
from shimmylib.engines.continuation.events import signed_smallest_factor


def _tests(multipliers) -> dict:
    """NS and PD test values of a branch point with these Floquet multipliers (the trivial one included)."""
    problem = SimpleNamespace(mu_index=0)  # tests() reads only the tangent's parameter component
    record = CycleRecord(np.asarray(multipliers, complex), 1.0, 1.0, 1.0, False, 1.0)
    return PeriodicOrbitProblem.tests(problem, record, np.array([0.5]))


def _exact(multipliers) -> tuple[mpmath.mpf, mpmath.mpf, mpmath.mpf, mpmath.mpf]:
    """``Re prod_{i<j} (m_i m_j - 1)``, ``Re prod (m_i + 1)`` and the factors' smallest moduli over the
    nontrivial multipliers, in 60-digit arithmetic (no overflow or underflow)."""
    mpmath.mp.dps = 60
    m = np.asarray(multipliers, complex)
    m = [mpmath.mpc(z.real, z.imag) for z in np.delete(m, np.argmin(np.abs(m - 1.0)))]
    ns = [m[i] * m[j] - 1 for i in range(len(m)) for j in range(i + 1, len(m))]
    pd = [z + 1 for z in m]
    return (mpmath.re(mpmath.fprod(ns)), mpmath.re(mpmath.fprod(pd)),
            min(abs(f) for f in ns), min(abs(f) for f in pd))


def _random_multipliers(rng, n_real: int, n_pairs: int, spread: float) -> np.ndarray:
    """The trivial multiplier 1, ``n_real`` real ones and ``n_pairs`` conjugate pairs, moduli within
    ``exp(+-spread)``."""
    real = rng.choice([-1.0, 1.0], n_real) * np.exp(rng.uniform(-spread, spread, n_real))
    pair = np.exp(rng.uniform(-spread, spread, n_pairs) + 1j * rng.uniform(0.1, 3.0, n_pairs))
    return rng.permutation(np.concatenate([[1.0], real, pair, pair.conj()]))


@pytest.mark.parametrize("seed", range(30))
def test_the_tests_have_the_sign_of_the_plain_products(seed):
    rng = np.random.default_rng(seed)
    mu = _random_multipliers(rng, int(rng.integers(0, 6)), int(rng.integers(0, 4)), 1.5)
    m = np.delete(mu, np.argmin(np.abs(mu - 1.0)))
    i, j = np.triu_indices(m.size, 1)
    ns, pd = np.real(np.prod(m[i] * m[j] - 1.0)), np.real(np.prod(m + 1.0))
    assert np.isfinite(ns) and ns != 0.0 and np.isfinite(pd) and pd != 0.0  # representable here
    values = _tests(mu)
    assert np.sign(values[PointKind.NS]) == np.sign(ns) and np.sign(values[PointKind.PD]) == np.sign(pd)
    assert values[PointKind.LPC] == 0.5


@pytest.mark.parametrize("case", ["huge and tiny", "many near 1", "many near -1"])
def test_the_tests_keep_their_sign_where_the_products_overflow_or_underflow(case):
    rng = np.random.default_rng(7)
    if case == "huge and tiny":  # 40 multipliers, moduli 1e-25 to 1e25 (most about 1e+-12)
        size = rng.choice([-1.0, 1.0], 28) * rng.uniform(11.0, 12.0, 28)  # log10 of the moduli
        mu = np.concatenate([[1.0], rng.choice([-1.0, 1.0], 28) * 10.0 ** size,
                             np.exp(rng.uniform(-25, 25, 6) + 1j * rng.uniform(0.1, 3.0, 6))])
        mu = np.concatenate([mu, mu[-6:].conj()])
    elif case == "many near 1":  # 780 NS factors of about 1e-8 each: the NS product underflows
        mu = np.concatenate([[1.0], 1.0 + 1e-8 * rng.uniform(-1.0, 1.0, 40)])
    else:  # 40 PD factors of about 1e-12 each: the PD product underflows
        mu = np.concatenate([[1.0], -1.0 + 1e-12 * rng.uniform(-1.0, 1.0, 40)])
    m = np.delete(mu, np.argmin(np.abs(mu - 1.0)))
    i, j = np.triu_indices(m.size, 1)
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        plain = np.real(np.prod(m[i] * m[j] - 1.0)), np.real(np.prod(m + 1.0))
    assert not all(np.isfinite(p) and p != 0.0 for p in plain)  # the plain products fail here
    ns, pd, ns_min, pd_min = _exact(mu)
    values = _tests(mu)
    factors = {PointKind.NS: m[i] * m[j] - 1.0, PointKind.PD: m + 1.0}  # as the code forms them, in floats
    for kind, exact, smallest in ((PointKind.NS, ns, ns_min), (PointKind.PD, pd, pd_min)):
        value = values[kind]
        assert np.isfinite(value) and np.sign(value) == mpmath.sign(exact) != 0  # the sign: exact
        assert abs(value) == pytest.approx(np.abs(factors[kind]).min(), rel=1e-12, abs=0.0)
        # the floats' rounding in m_i m_j - 1 leaves ~1e-5 relative against the exact smallest factor
        assert abs(value) == pytest.approx(float(smallest), rel=1e-4, abs=0.0)


def test_the_tests_vanish_on_the_unit_circle_and_change_sign_through_it():
    assert _tests([1.0, 1j, -1j, 0.3, -4.0])[PointKind.NS] == 0.0  # i * (-i) - 1 == 0 exactly
    assert _tests([1.0, -1.0, 0.3, 2.0 + 1j, 2.0 - 1j])[PointKind.PD] == 0.0
    # a pair r exp(+-i) crossing the circle among others: NS is -(1 - r^2) inside, +(r^2 - 1) outside
    for r in (1 - 1e-7, 1 + 1e-7):
        z = r * np.exp(1j)
        value = _tests([1.0, z, z.conjugate(), 0.2, 7.0, -30.0])[PointKind.NS]
        assert value == pytest.approx(r * r - 1.0, rel=1e-8)
    # a real multiplier crossing -1: PD is m + 1 there
    for m in (-1 + 1e-9, -1 - 1e-9):
        assert _tests([1.0, m, 0.2, 3.0, 1e3])[PointKind.PD] == pytest.approx(m + 1.0, rel=1e-6)


def test_the_signed_smallest_factor_of_no_factors_is_one():
    assert signed_smallest_factor(np.array([])) == 1.0
    assert _tests([1.0]) == {PointKind.LPC: 0.5, PointKind.NS: 1.0, PointKind.PD: 1.0}
