"""Branches in one call: equilibria through a point, and the cycles born at one of their Hopf points.

These are the two entry points a new system needs first; they chain the pieces of this package
(:class:`.equilibria.EquilibriumProblem`, :func:`.periodic.hopf_guess`, :class:`.collocation.Collocation`,
:func:`.periodic.start_from_samples`, :func:`.periodic.continue_orbits`) with the settings named in
their signatures. Both return the problem with the branch, because the problem maps a branch point
``u`` back to states and parameters (``problem.split(u)``, ``problem.coll.split(u)``).
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from .. import checks
from .arclength import Branch, Settings, continuation
from .collocation import Collocation
from .equilibria import EquilibriumProblem
from .events import SpecialPoint, UserEvent
from .field import Field
from .periodic import PeriodicOrbitProblem, continue_orbits, hopf_guess, start_from_samples

__all__ = ["MAX_NCOL", "MAX_NTST", "check_mesh", "equilibrium_branch", "cycles_from_hopf"]

#: The supported collocation degrees: the Lagrange basis on equally spaced nodes loses accuracy
#: beyond this (the branch of a textbook Hopf normal form fails at its first mesh adaptation from
#: ``ncol = 15``); AUTO's own range is 2 to 7.
MAX_NCOL = 8
#: The largest mesh accepted (memory grows linearly with it; the paper's quality uses 100).
MAX_NTST = 10_000


def check_mesh(ntst: int, ncol: int) -> tuple[int, int]:
    """``(ntst, ncol)`` as ints, ``2 <= ntst <= MAX_NTST`` and ``1 <= ncol <= MAX_NCOL``.

    Raises
    ------
    TypeError
        If either is not an integer (``ncol="4"``, ``ntst=2.5``, booleans), naming it.
    ValueError
        If either is out of its range (refused before anything is allocated), naming it.
    """
    return checks.integer("ntst", ntst, 2, MAX_NTST), checks.integer("ncol", ncol, 1, MAX_NCOL)


def equilibrium_branch(system: Field, x0: Sequence[float], par: Sequence[float], free: str,
                       bounds: tuple[float, float], *, ds: float = 0.01, ds_max: float = 0.05,
                       max_steps: int = 400, direction: float = 1.0, events: Sequence[UserEvent] = ()
                       ) -> tuple[EquilibriumProblem, Branch]:
    """The branch of equilibria through ``x0`` at ``par``, continued in ``par[free]``.

    Parameters
    ----------
    system : Field
        E.g. a :class:`~shimmylib.engines.system.System`.
    x0 : sequence of float, length n
        An equilibrium (or a guess of one, corrected first) at ``par``.
    par : sequence of float, length k
        The full parameter vector (in the order of ``system.params``).
    free : str
        Name of the continuation parameter (one of ``system.params``).
    bounds : (float, float)
        The branch stops with :attr:`~.arclength.StopReason.BOUNDS` outside this range of ``free``.
    ds, ds_max, max_steps : float, float, int
        First and largest arclength step, and the step budget.
    direction : float
        Sign of the first step in ``free``.
    events : sequence of UserEvent
        User points to locate (or stop at), see :attr:`~.arclength.Settings.events`.

    Returns
    -------
    (EquilibriumProblem, Branch)
        Special points (``PointKind.LP``, ``PointKind.HOPF``, ``PointKind.BP``) are in ``branch.special``;
        ``branch[free]`` and ``point[free]`` read the parameter, ``problem.split(u)`` the state.
    """
    problem = EquilibriumProblem(system, par, free)
    t0 = np.zeros(system.n + 1)
    t0[-1] = 1.0 if direction >= 0 else -1.0
    settings = Settings(ds=ds, ds_max=ds_max, max_steps=max_steps, bounds=bounds, events=tuple(events))
    return problem, continuation(problem, problem.point(x0), t0, settings)


def cycles_from_hopf(system: Field, problem: EquilibriumProblem, hopf: SpecialPoint, bounds: tuple[float, float],
                     *, ntst: int = 40, ncol: int = 4, ds: float = 0.01, ds_max: float = 0.1,
                     max_steps: int = 300, adapt_every: int = 3, amplitude: float = 1e-3,
                     component: str | Callable[[np.ndarray], float] | None = None, events: Sequence[UserEvent] = ()
                     ) -> tuple[PeriodicOrbitProblem, Branch]:
    """The branch of periodic orbits born at the Hopf point ``hopf`` of an equilibrium branch of ``problem``.

    The branch starts from the linear approximation of the small cycles (:func:`.periodic.hopf_guess`)
    of size ``amplitude`` and is continued in the same parameter as the equilibria, within ``bounds``;
    it ends at another Hopf point (:attr:`~.arclength.StopReason.REACHED_EQUILIBRIUM`: the orbit's RMS
    size over all states fell below half that of the first orbit), at the bounds or on its step
    budget. Points carry Floquet multipliers; LPC, PD, NS and BP points are located. ``ntst`` mesh
    intervals of ``ncol`` collocation points each, the mesh adapted every ``adapt_every`` steps.
    ``component`` chooses what each point's record's ``amplitude`` is: the maximum modulus of a
    state (its name; None: the first) or a callable of the densely sampled orbit (see
    :class:`.periodic.PeriodicOrbitProblem`). ``events``: user points to locate or stop at (e.g. a
    given period, :attr:`~.arclength.Settings.events`). ``ntst`` and ``ncol``
    as :func:`check_mesh`; ``ds <= ds_max`` and ``amplitude`` finite and positive; ``max_steps >= 1``
    and ``adapt_every >= 0`` integers (:class:`TypeError` / :class:`ValueError` naming the argument
    otherwise).
    """
    ntst, ncol = check_mesh(ntst, ncol)
    ds, ds_max, amplitude = (checks.positive(k, v) for k, v in (("ds", ds), ("ds_max", ds_max),
                                                                 ("amplitude", amplitude)))
    if ds > ds_max:
        raise ValueError(f"ds ({ds!r}) must not exceed ds_max ({ds_max!r})")
    max_steps, adapt_every = checks.integer("max_steps", max_steps, 1), checks.integer("adapt_every", adapt_every, 0)
    if not isinstance(hopf, SpecialPoint):
        raise TypeError(f"hopf must be a SpecialPoint of an equilibrium branch, got {type(hopf).__name__}")
    x, par = problem.split(hopf.u)
    coll = Collocation(system, par, [problem.free], ntst=ntst, ncol=ncol)
    orbits = PeriodicOrbitProblem(coll, component)
    tau, xs, T = hopf_guess(system, x, par, amplitude)
    u0, direction = start_from_samples(orbits, tau, xs, T, par, x)
    orbits.min_size = 0.5 * orbits.size(u0)
    settings = Settings(ds=ds, ds_max=ds_max, max_steps=max_steps, bounds=bounds, adapt_every=adapt_every,
                        events=tuple(events))
    return orbits, continue_orbits(orbits, u0, direction, settings)
