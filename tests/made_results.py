"""Results made by hand, for tests of what reads them: LIM maps of one series per cell
(:class:`~shimmylib.analyses.integrity.LIMGrid`). Their values are given, not computed."""

from __future__ import annotations

import math

import numpy as np

from shimmylib.analyses.integrity import LIMGrid


def one_series(k_nl, radius, V=None, stable=None, lower_bound=None, limited_by_box=None, n_undecided=None,
               n_slow=None, runs: float = math.nan, slow_returning: bool = False, cls: type = LIMGrid) -> LIMGrid:
    """A grid of one series per cell with these cell values (shape ``(len(k_nl), n_V)``; defaults:
    ``V`` 1, 2, ..., ``stable`` where ``radius`` is not NaN, bounds and counts zero)."""
    radius = np.asarray(radius, dtype=float)
    zeros = np.zeros(radius.shape)
    stable = ~np.isnan(radius) if stable is None else np.asarray(stable, bool)
    rows = [radius, lower_bound, limited_by_box, n_undecided, n_slow]
    per_seed = np.stack([zeros if r is None else np.asarray(r, dtype=float) for r in rows])[..., None]
    V = np.arange(1.0, radius.shape[1] + 1) if V is None else np.asarray(V, dtype=float)
    return cls(k_nl=np.asarray(k_nl, dtype=float), V=V, stable=stable, per_seed=per_seed, runs=float(runs),
               slow_returning=slow_returning)

