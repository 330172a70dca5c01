"""Special points on a branch: detection by test functions and location by bracketing on the arclength.

Between two accepted points ``u_k`` (arclength 0) and ``u_{k+1}`` (arclength ``ds``) every test
function of the problem is compared; a strict sign change means a zero in between. The zero is found
by the Illinois variant of regula falsi in the arclength ``s``: each trial corrects the prediction
``u_k + s t_k`` back onto the branch, so the located point solves the full system to Newton tolerance
and the test function vanishes there to the bracketing tolerance. The problem's ``classify`` then
names it (or discards it, e.g. a neutral saddle, which zeros the Neimark-Sacker test as well).

Test functions used by the periodic-orbit problems (``m_i`` the nontrivial Floquet multipliers):

=======  =====================================================  ========================
``LPC``  ``t_mu``, the parameter component of the unit tangent  fold of cycles
``NS``   ``prod_{i<j} (m_i m_j - 1)``                           Neimark-Sacker (torus)
``PD``   ``prod_i (m_i + 1)``                                   period doubling
``BP``   sign of ``det [G_u; t^T]`` (from the LU factors)       branch point
=======  =====================================================  ========================

``NS`` and ``PD`` are evaluated as the product's sign times its smallest factor's modulus
(:func:`~shimmylib.engines.continuation.equilibria.signed_smallest_factor`): the same signs and
zeros, without overflow or underflow for many multipliers.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["PointKind", "SpecialPoint", "locate", "sign_changes"]


class PointKind(enum.StrEnum):
    """Kinds of special points (a :class:`~enum.StrEnum`: ``kind == "LPC"`` also works).

    Equilibria: ``LP`` (fold), ``HOPF``, ``BP`` (branch point); periodic orbits: ``LPC`` (fold of
    cycles), ``NS`` (Neimark-Sacker, torus), ``PD`` (period doubling), ``BP``, and ``HOPF`` where a
    cycle branch arrives at an equilibrium; two-parameter curves: ``TURN`` (the curve turns back in
    its continuation parameter), ``CUSP``, ``BT`` (Bogdanov-Takens); on Hopf curves also ``GH``
    (generalised Hopf, Bautin: ``l1 = 0``), ``ZH`` (zero-Hopf) and ``HH`` (double Hopf); on torus curves
    of cycles the strong resonances ``R1`` ... ``R4`` (critical multipliers ``exp(+- 2 pi i / k)``).
    """

    LP = "LP"
    HOPF = "Hopf"
    BP = "BP"
    LPC = "LPC"
    NS = "NS"
    PD = "PD"
    TURN = "turn"
    CUSP = "cusp"
    BT = "BT"
    GH = "GH"
    ZH = "ZH"
    HH = "HH"
    R1 = "R1"
    R2 = "R2"
    R3 = "R3"
    R4 = "R4"


@dataclass
class SpecialPoint:
    """A special point: a zero of a test function between two points of a branch.

    Attributes
    ----------
    kind : PointKind
        What it is (after the problem's ``classify``).
    index : int
        Index of the branch point just before it (it lies between ``index`` and ``index + 1``).
    u, tangent : ndarray
        The solution and unit tangent there.
    observation : dict
        The problem's observation there (e.g. multipliers).
    residual : float
        ``|test function|`` at the returned point (0 for the sign-valued BP test).
    located : bool
        True if the zero was bracketed to the tolerance (``u`` solves the system with the test
        function zero to that accuracy); False if it was only detected (the bracketing failed and
        ``u`` is the best iterate, possibly an end of the bracket).
    parameter_bracket : (float, float)
        The continuation parameter at the branch points ``index`` and ``index + 1``.
    """

    kind: PointKind
    index: int
    u: np.ndarray
    tangent: np.ndarray
    observation: dict[str, Any]
    residual: float
    located: bool = True
    parameter_bracket: tuple[float, float] = (float("nan"), float("nan"))

    @property
    def bracket(self) -> tuple[int, int]:
        """The indices ``(index, index + 1)`` of the branch points between which it lies."""
        return self.index, self.index + 1


def _values(problem, obs: dict, t: np.ndarray) -> dict[str, float]:
    values = dict(problem.tests(obs, t))
    if "det_sign" in obs:
        values[PointKind.BP] = obs["det_sign"]
    return values


def sign_changes(before: dict[str, float], after: dict[str, float]) -> list[str]:
    """Names of test functions with a strict sign change between two points."""
    return [k for k in after if k in before and before[k] * after[k] < 0]


def locate(problem, u0: np.ndarray, t0: np.ndarray, obs0: dict, u1: np.ndarray, t1: np.ndarray,
           obs1: dict, ds: float, settings, index: int = -1, xtol: float = 1e-11, max_iter: int = 60
           ) -> list[SpecialPoint]:
    """Locate every test-function zero between ``u0`` (``s = 0``) and ``u1`` (``s = ds``).

    ``obs0`` and ``obs1`` are the problem's observations at the two points (with ``"det_sign"``).
    Returns the classified special points (possibly none); a zero that cannot be bracketed to
    ``xtol * ds`` within ``max_iter`` trials (or whose trial points do not converge) is still
    returned with ``located=False``, its ``residual`` telling how well.
    """
    from .arclength import correct_with_factors, tangent

    before, after = _values(problem, obs0, t0), _values(problem, obs1, t1)
    found = []
    mu = problem.mu_index
    for name in sign_changes(before, after):
        sign_only = name == PointKind.BP
        a, fa, b, fb = 0.0, before[name], ds, after[name]
        best = (u1, t1, obs1, abs(fb))
        side = 0
        located = False
        for _ in range(max_iter):
            if b - a <= xtol * ds:
                located = True
                break
            s = 0.5 * (a + b) if sign_only else (a * fb - b * fa) / (fb - fa)
            if not a < s < b:
                s = 0.5 * (a + b)
            u = None
            for trial in (s, 0.5 * (a + b), s + 1e-3 * (b - a)):  # the exact zero may be singular
                s = trial
                u, _it, _why, lu = correct_with_factors(problem, u0 + s * t0, t0, settings)
                if u is not None:
                    break
            if u is None:
                break
            t, lu = tangent(problem, u, t0, lu)  # the corrector's last factors, as on the branch
            obs = problem.observe(u, t)
            obs["det_sign"] = lu.det_sign()
            fs = _values(problem, obs, t)[name]
            best = (u, t, obs, 0.0 if sign_only else abs(fs))
            if fs == 0.0:
                located = True
                break
            if np.sign(fs) == np.sign(fa):
                a, fa = s, fs
                if side == -1 and not sign_only:
                    fb /= 2
                side = -1
            else:
                b, fb = s, fs
                if side == 1 and not sign_only:
                    fa /= 2
                side = 1
        u, t, obs, res = best
        kind = getattr(problem, "classify", lambda k, *_: k)(name, u, t, obs)
        if kind is not None:
            found.append(SpecialPoint(PointKind(kind), index, u, t, obs, float(res), located,
                                      (float(u0[mu]), float(u1[mu]))))
    return found
