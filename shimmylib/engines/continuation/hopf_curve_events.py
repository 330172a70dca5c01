"""Codimension-two points on a curve of Hopf points of equilibria: their test functions and classification.

On a Hopf curve (:class:`.equilibria.HopfCurve`) the Jacobian ``A = f_x`` has the critical pair
``+- i omega`` (``omega^2 = kappa``); the other ``n - 2`` eigenvalues ``lambda_k`` (the *remaining
spectrum*) and the normal form decide what happens along it. The test functions, each vanishing
linearly at its point (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., sec. 10.3):

======  ===================================================  =======================================
``GH``  ``l1``, the first Lyapunov coefficient               generalised Hopf (Bautin) point
``ZH``  ``prod_k lambda_k`` (sign times smallest modulus)    zero-Hopf: a real eigenvalue crosses 0
``HH``  ``prod_{k<l} (lambda_k + lambda_l)`` (likewise)      double Hopf: a second pair crosses the axis
``BT``  ``kappa``                                            Bogdanov-Takens (``omega -> 0``)
======  ===================================================  =======================================

(``BT`` is :class:`.equilibria.HopfCurve`'s own test.) ``l1`` comes from
:func:`shimmylib.engines.normal_form.first_lyapunov_coefficient` with the field's exact second and
third derivatives; it has poles where ``A`` is singular or ``2 i omega`` is an eigenvalue (a
zero-Hopf point, a 1:2 resonance), through which it also changes sign: :func:`classify` drops a
``GH`` zero where a remaining eigenvalue is within :data:`POLE_RTOL` ``omega`` of ``0`` or ``2 i omega``
(the sign change was a pole), and keeps a ``ZH`` / ``HH`` zero only where the vanishing factor belongs
to a real eigenvalue / a complex pair (not a neutral saddle ``lambda_k + lambda_l = 0``).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from ..normal_form import LyapunovData, first_lyapunov_coefficient, multilinear_forms
from .events import PointKind, hopf_test, signed_smallest_factor
from .field import Field
from .records import HopfCurveRecord

__all__ = ["POLE_RTOL", "classify", "hopf_curve_record", "hopf_curve_tests", "normal_form", "remaining_spectrum",
           "third_derivatives"]

Array = np.ndarray

#: A located sign change of ``l1`` is a pole, not a Bautin point, where a remaining eigenvalue lies
#: within this fraction of ``omega`` of ``0`` or ``+-2 i omega`` (bracketing ends on the pole).
POLE_RTOL = 1e-6

#: Imaginary parts below this count as a real eigenvalue.
_IMAG_TOL = 1e-8


def remaining_spectrum(lam: Array, kappa: float) -> Array:
    """The eigenvalues ``lam`` (shape ``(n,)``) without the critical pair ``+- sqrt(-kappa)``
    (``+- i omega`` for ``kappa = omega^2 > 0``); shape ``(n - 2,)``."""
    target = np.sqrt(complex(-kappa))
    first = int(np.argmin(np.abs(lam - target)))
    rest = np.delete(lam, first)
    second = int(np.argmin(np.abs(rest + target)))
    return np.delete(rest, second)


def normal_form(A: Array, D2: Array, D3: Array, omega: float | None = None) -> LyapunovData | None:
    """The Hopf normal form at the Jacobian ``A`` (``(n, n)``) with the field's second and third
    derivatives ``D2`` (``(n, n, n)``) and ``D3`` (``(n, n, n, n)``), critical frequency ``omega``
    (None: the pair nearest the imaginary axis), by
    :func:`shimmylib.engines.normal_form.first_lyapunov_coefficient`; None exactly at a pole of
    ``l1`` (0 or ``2 i omega`` in the spectrum)."""
    with np.errstate(all="ignore"):
        try:
            return first_lyapunov_coefficient(A, *multilinear_forms(D2, D3), omega=omega)
        except np.linalg.LinAlgError:
            return None


def hopf_curve_record(A: Array, kappa: float, D2: Array, D3: Array | None) -> HopfCurveRecord:
    """The record of a Hopf curve's point at the Jacobian ``A`` (``(n, n)``).

    Parameters
    ----------
    A : ndarray, shape (n, n)
        The Jacobian at the equilibrium.
    kappa : float
        ``omega^2`` of the critical pair.
    D2, D3 : ndarray, shapes (n, n, n) and (n, n, n, n)
        Second and third derivatives of the field there; ``D3`` None: ``l1`` is not computed.

    Returns
    -------
    HopfCurveRecord
        ``eigenvalues`` (n,), ``remaining`` (n - 2,), ``kappa``, ``omega`` (nan for ``kappa <= 0``),
        ``l1`` (nan without ``D3``, for ``kappa <= 0`` or exactly at a pole of ``l1``), ``omega_2``
        (the smallest positive imaginary part of a remaining eigenvalue nearest the axis, the second
        frequency at a double Hopf point; nan if none) and ``lambda_0`` (the real remaining
        eigenvalue nearest 0; nan if none).
    """
    lam = np.linalg.eigvals(A)
    rest = remaining_spectrum(lam, kappa)
    omega = float(np.sqrt(kappa)) if kappa > 0 else float("nan")
    form = normal_form(A, D2, D3, omega) if D3 is not None and kappa > 0 else None
    l1 = float("nan") if form is None else float(form.l1)
    pairs = rest[rest.imag > _IMAG_TOL]
    real = rest[np.abs(rest.imag) <= _IMAG_TOL].real
    omega_2 = float(pairs[np.argmin(np.abs(pairs.real))].imag) if pairs.size else float("nan")
    lambda_0 = float(real[np.argmin(np.abs(real))]) if real.size else float("nan")
    return HopfCurveRecord(lam, rest, float(kappa), omega, l1, omega_2, lambda_0)


def hopf_curve_tests(record: HopfCurveRecord) -> dict[str, float]:
    """The ``GH`` (if ``l1`` is known), ``ZH``, ``HH`` and ``BT`` test functions of a record made by
    :func:`hopf_curve_record`."""
    rest = record.remaining
    tests = {PointKind.ZH: signed_smallest_factor(rest), PointKind.HH: hopf_test(rest),
             PointKind.BT: record.kappa}
    if np.isfinite(record.l1):
        tests[PointKind.GH] = record.l1
    return tests


def classify(kind: str, record: HopfCurveRecord) -> str | None:
    """``kind`` if the located zero is the point it names, else None (a pole of ``l1``, a neutral
    saddle in the remaining spectrum); other kinds pass unchanged."""
    rest = record.remaining
    if kind == PointKind.GH:
        omega = record.omega
        poles = np.abs(np.concatenate([rest, rest - 2j * omega, rest + 2j * omega]))
        return kind if not np.any(poles < POLE_RTOL * omega) else None
    if kind == PointKind.ZH:
        return kind if abs(rest[np.argmin(np.abs(rest))].imag) <= _IMAG_TOL else None
    if kind == PointKind.HH:
        i, j = np.triu_indices(rest.size, 1)
        k = int(np.argmin(np.abs(rest[i] + rest[j])))
        return kind if abs(rest[i[k]].imag) > _IMAG_TOL and abs(rest[i[k]] - np.conj(rest[j[k]])) < 1e-6 else None
    return kind


def third_derivatives(field: Field) -> Callable | None:
    """The field's ``d3(x, par) -> (n, n, n, n, K)`` if it has one (a System does), else None."""
    d3 = getattr(field, "d3", None)
    return d3 if callable(d3) else None
