"""The eigenvalue-abscissa method: where the straight run of any wheel model is unstable, on a speed grid.

The spectral abscissa ``g(V)``, the largest real part of the eigenvalues of the Jacobian at the
straight run, is positive exactly where the straight run is unstable. :func:`unstable_on_grid`
evaluates it on a grid of speeds, solves each sign change by Brent's method and finds the thin
intervals that lie between two grid speeds at the peaks of the modes' real parts (the eigenvalues
tracked across the grid, :func:`track_modes`). It needs nothing of the model but its Jacobian, so it
serves every :class:`~shimmylib.models.wheel_model.WheelModel`; where the model's Jacobian is known to
be affine in ``V``, :func:`shimmylib.analyses.stability.unstable_speeds` uses the exact Hurwitz
boundaries instead.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq, linear_sum_assignment, minimize_scalar

from ..engines.intervals import IntervalSet
from ..models.parameters import Params, check_speed_grid, check_velocities
from ..models.wheel_model import WheelModel, check_model

__all__ = ["jacobians", "abscissa", "track_modes", "mode_peaks", "unstable_on_grid"]

Jacobians = Callable[[np.ndarray], np.ndarray]


def jacobians(model: WheelModel, p: Params) -> Jacobians:
    """``V -> the Jacobians at the straight run`` (``V`` of shape ``(m,)``, result ``(m, n, n)``) for ``p``.

    The Jacobian at the straight run is affine in ``V`` for the wheel models (the speed multiplies
    the kinematic terms); that is checked at a third speed, and then ``J(V) = J(1) + (V - 1) (J(2) - J(1))``
    replaces one evaluation of the generated code per speed (the general path is kept for a model
    where it is not).
    """
    check_model(model, p)
    S, n, x_e = model.system, model.n, model.equilibrium

    def direct(V: np.ndarray) -> np.ndarray:
        x = np.broadcast_to(x_e[:, None], (n, V.size))
        return np.moveaxis(np.broadcast_to(S.jac(x, model.par(p, V)), (n, n, V.size)), -1, 0)

    J = direct(np.array([1.0, 2.0, 5.0]))
    slope = J[1] - J[0]
    if np.allclose(J[0] + 4.0 * slope, J[2], rtol=1e-12, atol=1e-12 * (1.0 + np.abs(J).max())):
        return lambda V: J[0][None] + (V - 1.0)[:, None, None] * slope[None]
    return direct


def _abscissa(J: Jacobians, V: ArrayLike) -> np.ndarray:
    V = np.asarray(V, dtype=float)
    return np.linalg.eigvals(J(V.reshape(-1))).real.max(axis=-1).reshape(V.shape)


def abscissa(model: WheelModel, p: Params, V: ArrayLike) -> np.ndarray:
    """Largest real part of the eigenvalues of the Jacobian at the straight run (1/time); shape of
    ``V`` (finite, positive speeds)."""
    return _abscissa(jacobians(model, p), check_velocities(V))


def track_modes(V: np.ndarray, lam: np.ndarray) -> np.ndarray:
    """The eigenvalues ``lam`` (shape ``(len(V), n)``, any order per speed) reordered so that column
    ``j`` follows one mode across the increasing speeds ``V``.

    From speed ``k`` to ``k + 1`` each mode is predicted by linear extrapolation from the two
    previous speeds (the value itself at the second speed) and the eigenvalues of speed ``k + 1``
    are assigned to the predictions by the matching of least total distance (Hungarian algorithm),
    so that modes whose real parts cross keep their identity as long as the grid resolves them.
    """
    V, out = check_speed_grid(V, "V"), np.array(lam, dtype=complex)
    if out.ndim != 2 or out.shape[0] != V.size:
        raise ValueError(f"lam must have shape (len(V), n) = ({V.size}, n), got {out.shape}")
    for k in range(1, len(V)):
        guess = out[k - 1] if k == 1 else \
            out[k - 1] + (out[k - 1] - out[k - 2]) * (V[k] - V[k - 1]) / (V[k - 1] - V[k - 2])
        _, col = linear_sum_assignment(np.abs(guess[:, None] - out[k][None, :]))
        out[k] = out[k][col]
    return out


def mode_peaks(J: Jacobians, V: np.ndarray, lam: np.ndarray) -> list[tuple[float, float]]:
    """The located positive peaks, ``(V, abscissa)``, of every mode's real part between grid speeds.

    ``J`` is a :func:`jacobians` map, ``lam`` the tracked eigenvalues (:func:`track_modes`) on the
    grid ``V``. Wherever a mode's real part is a local maximum at an interior grid speed at which
    the abscissa is negative (above a neighbour by more than ``1e-9 max(1, |lambda|)``: a mode
    constant in ``V`` shows rounding noise), the mode is followed between the neighbouring speeds
    (the eigenvalue nearest its quadratic interpolation in ``V``) and the maximum of its real part
    located by bounded Brent; a positive maximum is returned with the abscissa there (at least that
    real part, so positive).
    """
    g = lam.real.max(axis=1)
    r = lam.real
    rise = r[1:-1] - np.minimum(r[:-2], r[2:])  # a maximum above rounding noise (not a constant mode)
    interior = (r[1:-1] >= r[:-2]) & (r[1:-1] >= r[2:]) & (rise > 1e-9 * np.maximum(1.0, np.abs(lam[1:-1])))\
        & (g[1:-1, None] < 0)
    out, seen = [], set()
    for k, j in zip(*np.nonzero(interior)):
        i = k + 1
        key = (i, round(float(r[i, j]), 12))  # a complex pair: its two members have one real part
        if key in seen:
            continue
        seen.add(key)
        nodes, values = V[i - 1:i + 2], lam[i - 1:i + 2, j]

        def mode(v: float) -> complex:
            w = [np.prod([(v - nodes[b]) / (nodes[a] - nodes[b]) for b in range(3) if b != a]) for a in range(3)]
            ev = np.linalg.eigvals(J(np.array([v]))[0])
            return ev[np.argmin(np.abs(ev - np.dot(w, values)))]

        # located to 1e-7 V: only its sign matters (Brent solves the crossings on either side to 1e-10 V)
        best = minimize_scalar(lambda v: -mode(v).real, bounds=(V[i - 1], V[i + 1]), method="bounded",
                               options={"xatol": 1e-7 * V[i + 1]})
        if -best.fun > 0:
            out.append((float(best.x), float(_abscissa(J, best.x))))
    return out


def unstable_on_grid(model: WheelModel, p: Params, V_grid: ArrayLike) -> IntervalSet:
    """Speed intervals where the straight run is unstable, ends solved by Brent's method on the abscissa.

    An interval open at the bottom of the grid starts at its first speed; one still open at the top
    ends at ``inf`` (unbounded as far as the grid can tell). A thin interval that lies between two
    grid speeds is found where the grid sees a local maximum of the real part of *any* mode
    (:func:`mode_peaks`), not only of the abscissa, so an interval on a rising or falling flank of
    the abscissa is found too: the mode's maximum is located between the neighbouring speeds and,
    if positive, both crossings are solved on either side of it. An interval whose mode has no
    local maximum on the grid is still missed: the grid must resolve the shape of each mode's real
    part.

    Parameters
    ----------
    model : WheelModel
    p : Params
        The wheel, with its absorber.
    V_grid : array, shape (m,)
        Increasing positive speeds (non-dimensional), ``m >= 2``.

    Returns
    -------
    IntervalSet
        The ends to ``1e-10`` relative (Brent's tolerance).
    """
    J = jacobians(model, p)
    V = check_speed_grid(V_grid)
    f = lambda v: float(_abscissa(J, v))
    lam = track_modes(V, np.linalg.eigvals(J(V)))
    g = lam.real.max(axis=1)
    extra = mode_peaks(J, V, lam)
    if extra:
        order = np.argsort(np.concatenate([V, [v for v, _ in extra]]))
        V = np.concatenate([V, [v for v, _ in extra]])[order]
        g = np.concatenate([g, [h for _, h in extra]])[order]
    cuts = [brentq(f, V[i], V[i + 1], xtol=1e-10 * V[i + 1])
            for i in np.flatnonzero(np.sign(g[:-1]) != np.sign(g[1:]))]
    ends = [V[0]] + cuts + [math.inf]
    start = bool(g[0] > 0)
    return IntervalSet((float(ends[i]), float(ends[i + 1])) for i in range(len(ends) - 1) if (i % 2 == 0) == start)
