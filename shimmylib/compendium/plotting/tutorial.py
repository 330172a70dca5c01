"""Figures of the tutorial chapter: a user's own model, its equilibria and cycles in one parameter and
its Hopf curve in two.

Plotting never computes: the branches come from the public continuation calls the chapter makes.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from ...engines.continuation import Branch, EquilibriumProblem, PeriodicOrbitProblem
from . import COLORS, figure, legend_below, mark_stable_unstable


def diagram(problem: EquilibriumProblem, branch: Branch, orbits: PeriodicOrbitProblem, cycles: Branch,
            locus: Branch, critical: sp.Expr, free: tuple[str, str], state: str) -> tuple:
    """Two panels: the one-parameter diagram (the equilibrium's and the cycles' extremes of the state
    ``state`` against ``free[1]``, solid where stable) and the Hopf curve in ``free`` beside the closed
    form ``critical`` (an expression in ``free[0]``)."""
    fig, (left, right) = figure(2)
    p = problem.parameter
    k = problem.field.states.index(state)
    eq_state = np.array([problem.split(u)[0][k] for u in branch.points])
    eq_stable = np.all(branch.observed("eigenvalues").real < 0, axis=1)
    mark_stable_unstable(left, branch[p], eq_state, eq_stable, color=COLORS["numeric"], label="equilibria")
    X = [orbits.coll.split(u)[0][:, k] for u in cycles.points]
    cyc_stable = cycles.observed("stable")
    for extreme, label in ((np.max, "cycles (max, min)"), (np.min, None)):
        mark_stable_unstable(left, cycles[p], np.array([extreme(x) for x in X]), cyc_stable,
                             color=COLORS["analytic"], label=label)
    for s in branch.special:
        left.plot(s[p], problem.split(s.u)[0][k], "o", color="black", ms=5, label=s.kind.value)
    left.set(xlabel=f"${p}$", ylabel=f"${state}$")
    legend_below(left, ncols=2)
    a = np.asarray(locus[free[0]], dtype=float)
    exact = np.broadcast_to(sp.lambdify(next(iter(critical.free_symbols)), critical, "numpy")(a), a.shape)
    right.plot(a, locus[free[1]], color=COLORS["numeric"], lw=2, label="Hopf curve (continued)")
    right.plot(a, exact, ls="--", color=COLORS["analytic"], label="closed form")
    right.set(xlabel=f"${free[0]}$", ylabel=f"${free[1]}$")
    legend_below(right, ncols=1)
    return fig, (left, right)
