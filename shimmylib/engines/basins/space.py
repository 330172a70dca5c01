"""Where a local integrity measure is measured: the weighted distance and the phase-space box.

:class:`PhaseSpace` is a plain value (NumPy only), so that a model can state its LIM space without
importing the LIM's engine (:mod:`shimmylib.engines.basins.lim`, which needs SciPy and Numba);
:mod:`~shimmylib.engines.basins.lim` re-exports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["PhaseSpace"]


@dataclass(frozen=True)
class PhaseSpace:
    """Where the LIM is measured: the weighted distance and the phase-space box.

    Attributes
    ----------
    weights : tuple of float, length n
        Weights ``w_i > 0`` of the distance ``sqrt(sum w_i (x_i - x_e,i)^2)``.
    lower, upper : tuple of float, length n
        The box ``lower < x < upper`` (absolute coordinates).
    limits : tuple of float, length n, optional
        Escape limits of the integrator, ``|x_i - x_e,i| >= limits_i`` (``inf``: none); ``None``
        means none at all.
    """

    weights: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    limits: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("weights", "lower", "upper", "limits"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, tuple(float(v) for v in np.atleast_1d(value)))
        n = len(self.weights)
        for name in ("lower", "upper", "limits"):
            value = getattr(self, name)
            if value is not None and len(value) != n:
                raise ValueError(f"PhaseSpace.{name} has {len(value)} entries, weights has {n}")
        if not all(w > 0 and math.isfinite(w) for w in self.weights):
            raise ValueError(f"PhaseSpace.weights must be positive and finite, got {self.weights}")
        if not all(lo < hi for lo, hi in zip(self.lower, self.upper)):
            raise ValueError("every PhaseSpace.lower entry must lie below the upper one")
        if self.limits is not None and not all(v > 0 for v in self.limits):
            raise ValueError(f"PhaseSpace.limits must be positive, got {self.limits}")

    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.weights)
