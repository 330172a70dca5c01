"""One value kept for the point it was computed at: what a Newton step's residual, Jacobian and
tangent share, and what the next accepted point may reuse.

A continuation problem evaluates the same quantities at the same point several times within a
Newton step (the field at the collocation points for the residual and the Jacobian, a curve's
bordered solves for its residual and its gradient). :class:`LastPoint` keeps the last of them with
the unknowns and parameters it was made at: :meth:`LastPoint.at` returns it for exactly that point,
:meth:`LastPoint.near` also for a point within a relative distance (the last Newton iterate of a
corrector that converged, one update below its tolerance away).
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["LastPoint"]


class LastPoint:
    """The value computed at the last ``(u, par)``; empty until :meth:`keep` (and after :meth:`clear`).

    ``u`` and ``par`` are 1-D float arrays; they are copied when kept, so the caller may change its
    own arrays afterwards. The point is recognised by its bytes (one comparison of two byte strings,
    a fraction of :func:`numpy.array_equal`'s cost: a Newton step asks a dozen times): a point that
    equals the kept one only as numbers (``-0.0`` for ``0.0``) is computed afresh.
    """

    __slots__ = ("_u", "_par", "_key", "_value")

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        """Forget the kept value."""
        self._u: np.ndarray | None = None
        self._par: np.ndarray | None = None
        self._key: tuple[bytes, bytes] | None = None
        self._value: Any = None

    def keep(self, u: np.ndarray, par: np.ndarray, value: Any) -> Any:
        """Keep ``value`` as computed at ``(u, par)``; returns it."""
        self._u, self._par, self._value = np.array(u, dtype=float), np.array(par, dtype=float), value
        self._key = (self._u.tobytes(), self._par.tobytes())
        return value

    def at(self, u: np.ndarray, par: np.ndarray) -> Any | None:
        """The kept value if it was computed at exactly ``(u, par)``, else None."""
        if self._key is None or np.asarray(u, dtype=float).tobytes() != self._key[0] \
                or np.asarray(par, dtype=float).tobytes() != self._key[1]:
            return None
        return self._value

    def near(self, u: np.ndarray, par: np.ndarray, rtol: float) -> Any | None:
        """The kept value if it was computed at ``par`` and at ``u`` to within ``rtol`` (the largest
        difference relative to ``1 + |u|_inf``), else None."""
        if self._key is None or self._u.shape != np.shape(u) \
                or np.asarray(par, dtype=float).tobytes() != self._key[1]:
            return None
        u = np.asarray(u, dtype=float)
        return self._value if np.max(np.abs(u - self._u)) <= rtol * (1 + np.max(np.abs(u))) else None
