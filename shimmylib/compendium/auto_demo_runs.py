"""AUTO-07p's demo problems run through the public continuation calls, and our values beside AUTO's.

Each ``*_runs`` function does one demo's computations with the settings AUTO's runs used
(:mod:`.auto_demos` holds the models, start values and reference values) and returns the branches;
:func:`compare` reads from them every value that has a reference and returns one :class:`Row` per
value, so the book's demo chapter and ``tests/test_auto_demos.py`` see the same computation. The
tests check the structure of each branch (statuses, the order and kinds of special points); the
chapter draws the branches and tabulates :func:`compare`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from operator import attrgetter
from typing import Any, Sequence

import numpy as np
from scipy.integrate import solve_ivp

from ..engines.continuation import (Branch, Collocation, FoldCurve, FoldCurveProblem, HopfCurve, NSCurveProblem, PeriodicOrbitProblem,
                                    PointKind, Settings, continuation, continue_orbits, correct_at,
                                    cycles_from_hopf, double_period, equilibrium_branch, nontrivial, point_at,
                                    start_from_samples, switch_direction)
from . import auto_demos as demo
from .auto_demos import REFERENCE, Ref

#: Periods of collocated orbits (ntst 25 to 80, degree 4, mesh adapted or uniform) against shooting.
PERIOD_RTOL = 1e-8
#: Floquet multipliers from the condensed collocation blocks against shooting at SciPy's root.
MULTIPLIER_RTOL = 1e-6
#: The demos in the order of the chapter.
DEMOS = ("ab", "pp2", "plp", "fhn", "tor", "lor")
#: The second parameter of ab's equilibrium runs (AUTO's r2_2 ... r2_6, single-precision values).
AB_P2 = {"r2_2": 14.0000006, "r2_3": 15.0000007, "r2_4": 16.0000008, "r2_5": 17.0000009, "r2_6": 18.000001}
#: The ab runs the chapter draws (every run is compared).
DRAWN_AB = ("r2_2", "r2_6")


@dataclass(frozen=True)
class Row:
    """One value of a demo: ours beside the reference, within the reference's (or a stated) tolerance."""

    demo: str
    quantity: str
    key: str
    ours: complex | float
    rtol: float

    @property
    def reference(self) -> Ref:
        return REFERENCE[self.key]

    @property
    def relative_difference(self) -> float:
        return float(abs(self.ours - self.reference.value) / abs(self.reference.value))

    @property
    def agrees(self) -> bool:
        return self.relative_difference <= self.rtol

    @property
    def tolerance_used(self) -> float:
        """The relative difference as a fraction of the tolerance (above 1: it does not agree)."""
        return self.relative_difference / self.rtol


def closest_to_tolerance(rows: Sequence[Row]) -> Row:
    """The row whose difference uses the largest fraction of its tolerance."""
    return max(rows, key=attrgetter("tolerance_used"))


@dataclass
class Curve:
    """A branch to draw: its parameter and a measure of the solution, the special points on it."""

    label: str
    parameter: np.ndarray
    measure: np.ndarray
    special: list[tuple[str, float, float]] = field(default_factory=list)


@dataclass
class DemoRun:
    """What one demo computed: the branches (by name) and the curves to draw."""

    name: str
    branches: dict[str, Any]
    curves: list[Curve]


def special(branch: Branch, kind: PointKind) -> list:
    """The special points of ``kind`` on ``branch``, in order."""
    return [s for s in branch.special if s.kind == kind]


def _equilibrium_curve(label: str, problem, branch: Branch) -> Curve:
    """Parameter against the first state along an equilibrium branch of ``problem``, its special
    points marked."""
    name = problem.parameter
    first = [problem.split(u)[0][0] for u in branch.points]
    return Curve(label, branch[name], np.array(first), [(s.kind.name, s[name], float(problem.split(s.u)[0][0]))
                                                         for s in branch.special])


def _orbit_curve(label: str, orbits: PeriodicOrbitProblem, branch: Branch) -> Curve:
    """Parameter against the orbit's RMS size along a branch of periodic orbits (each point on its mesh)."""
    def size(u: np.ndarray, mesh) -> float:
        return orbits.size(u) if mesh is None else orbits.on_mesh(mesh).size(u)

    name = orbits.parameter
    sizes = np.array([size(u, mesh) for u, mesh in zip(branch.points, branch.meshes)])
    marks = [(s.kind.name, s[name], size(s.u, s.mesh)) for s in branch.special]
    return Curve(label, branch[name], sizes, marks)


# --------------------------------------------------------------------------- the demos
def ab_runs() -> DemoRun:
    """ab: equilibria in p1 at five values of p2; the fold locus to its cusp and Bogdanov-Takens point;
    the Hopf locus to the Bogdanov-Takens point and, in p1, to p1 = 0.25; cycles from one Hopf point."""
    system = demo.ab()
    eq = {run: equilibrium_branch(system, [0.0, 0.0], [0.0, p2, 3.0], "p1", (-0.01, 0.25)) for run, p2 in AB_P2.items()}
    problem, branch = eq["r2_6"]
    x, par = problem.split(special(branch, PointKind.LP)[0].u)
    folds = {}
    for sign in (+1, -1):  # towards the Bogdanov-Takens point, towards the cusp
        curve = FoldCurve(system, par, ("p1", "p2"))
        z0, t0 = curve.start(x)
        folds[sign] = curve, continuation(curve, z0, sign * t0, Settings(ds=0.01, ds_max=0.2, max_steps=300,
                                                                          bounds=(10, 30)))
    x, par = problem.split(special(branch, PointKind.HOPF)[0].u)
    hopf = {}
    for free, bounds in ((("p1", "p2"), (10, 30)), (("p2", "p1"), (0.0, 0.25))):
        curve = HopfCurve(system, par, free)
        z0, t0 = curve.start(x)
        hopf[free] = curve, continuation(curve, z0, t0, Settings(ds=0.01, ds_max=0.2, max_steps=200, bounds=bounds))
    p2, b2 = eq["r2_2"]
    orbits, cycles = cycles_from_hopf(system, p2, b2.special[0], (0.0, 0.25), ntst=40)
    curves = [_equilibrium_curve(f"equilibria, p2 = {AB_P2[run]:.3g}", *eq[run]) for run in DRAWN_AB]
    curves += [_orbit_curve("cycles, p2 = 14", orbits, cycles)]
    return DemoRun("ab", {"equilibria": eq, "folds": folds, "hopf": hopf, "cycles": (orbits, cycles)}, curves)


def pp2_runs() -> DemoRun:
    """pp2: the trivial equilibria, the prey-only branch switched onto at their branch point, and the
    coexistence branch, all in the quota p1."""
    system = demo.pp2()
    par = demo.START["pp2"]
    problem, trivial = equilibrium_branch(system, [0.0, 0.0], par, "p1", (-0.01, 1.0))
    switch = switch_direction(problem, trivial.special[0], ds=0.02)  # side 1: along +u1
    prey = continuation(problem, switch.u, switch.tangent, Settings(ds=0.01, ds_max=0.05, max_steps=200,
                                                                    bounds=(-0.01, 1.0))) if switch.ok else None
    _, both = equilibrium_branch(system, [1 / 3, 2.0], par, "p1", (-0.01, 1.0))
    curves = [_equilibrium_curve(label, problem, b) for label, b in (("trivial", trivial), ("prey only", prey),
                                                            ("coexistence", both)) if b is not None]
    return DemoRun("pp2", {"trivial": trivial, "switch": switch, "prey": prey, "both": both}, curves)


def plp_runs() -> DemoRun:
    """plp: equilibria in rho with two Hopf points, the cycles joining them through two folds, the Hopf
    locus in (rho, S0) and the locus of folds of cycles in (rho, S0)."""
    system = demo.plp()
    problem, branch = equilibrium_branch(system, [45.55974, 177.7987], demo.START["plp"], "rho", (0.5, 7.0),
                                         ds=0.1, ds_max=3.0)
    hopf = special(branch, PointKind.HOPF)
    orbits, cycles = cycles_from_hopf(system, problem, hopf[0], (0.5, 7.0), ntst=40, ds=0.1, ds_max=3.0)
    x, par = problem.split(hopf[0].u)
    loci = {}
    for sign in (+1, -1):  # continued in S0, to S0 = 109 both ways round
        curve = HopfCurve(system, par, ("rho", "S0"))
        z0, t0 = curve.start(x)
        loci[sign] = curve, continuation(curve, z0, sign * t0, Settings(ds=0.1, ds_max=3.0, max_steps=100,
                                                                         bounds=(109, 111)))
    fold = special(cycles, PointKind.LPC)[0]
    fold_loci = {}
    for sign in (+1, -1):
        coll = Collocation(system, orbits.coll.split(fold.u)[2], ["rho", "S0"], ntst=fold.mesh.size - 1, ncol=4,
                           mesh=fold.mesh)
        curve = FoldCurveProblem(coll)
        z0 = np.append(fold.u, 110.0)
        curve.initialise(z0)
        axis = np.zeros_like(z0)
        axis[coll.coordinates["S0"]] = sign
        fold_loci[sign] = coll, curve, continuation(curve, z0, axis, Settings(ds=0.1, ds_max=1.0, max_steps=50,
                                                                               bounds=(109, 111)))
    curves = [_equilibrium_curve("equilibria", problem, branch), _orbit_curve("cycles", orbits, cycles)]
    return DemoRun("plp", {"problem": problem, "equilibria": branch, "cycles": (orbits, cycles), "hopf": loci,
                           "fold_of_cycles": fold_loci}, curves)


def fhn_runs() -> DemoRun:
    """fhn: the Hopf point of the equilibria in a, its locus in (a, c) both ways, and the cycles of the
    canard explosion."""
    system = demo.fhn()
    problem, branch = equilibrium_branch(system, [0.0, 0.0], demo.START["fhn"], "a", (-0.1, 1.0))
    hb = branch.special[0]
    x, par = problem.split(hb.u)
    loci = {}
    for free, sign, bounds in ((("a", "c"), +1, (0.5, 10.0)), (("c", "a"), -1, (0.0, 1.0))):
        curve = HopfCurve(system, par, free)
        z0, t0 = curve.start(x)
        loci[free] = curve, continuation(curve, z0, sign * t0, Settings(ds=0.01, ds_max=0.5, max_steps=100,
                                                                         bounds=bounds))
    orbits, cycles = cycles_from_hopf(system, problem, hb, (-0.01, 1.0), ntst=40, ds=0.01, ds_max=0.2)
    curves = [_equilibrium_curve("equilibria", problem, branch), _orbit_curve("cycles", orbits, cycles)]
    return DemoRun("fhn", {"equilibria": branch, "hopf": loci, "cycles": (orbits, cycles)}, curves)


def tor_runs() -> DemoRun:
    """tor: equilibria in rn (Hopf and branch points), the symmetric cycles (fold, branch point of
    cycles), the asymmetric cycles switched onto there (torus and period-doubling points), and the torus
    curve in (rn, be)."""
    system = demo.tor()
    problem, branch = equilibrium_branch(system, [0.0, 0.0, 0.0], demo.START["tor"], "rn", (-0.9, -0.4))
    hopf = special(branch, PointKind.HOPF)[0]
    # a uniform mesh: an adapted one breaks the discrete symmetry x -> -x of the symmetric cycles, and
    # the pitchfork of cycles at the branch point is then imperfect
    orbits, cycles = cycles_from_hopf(system, problem, hopf, (-0.9, -0.4), ntst=25, ds=0.01, ds_max=0.05,
                                      max_steps=30, adapt_every=0)
    switch = switch_direction(orbits, special(cycles, PointKind.BP)[0], ds=1e-3)
    switched = continue_orbits(switch.problem, switch.u, switch.tangent,
                               Settings(ds=0.01, ds_max=0.05, max_steps=40, bounds=(-0.62, -0.4))) \
        if switch.ok else None
    torus = None
    if switched is not None and special(switched, PointKind.NS):
        ns = special(switched, PointKind.NS)[0]
        coll = Collocation(system, orbits.coll.split(ns.u)[2], ["rn"], ntst=25, ncol=4)
        curve = NSCurveProblem(coll, ns.u, nu="be")
        be = REFERENCE["tor.r5.rn"].at
        torus = coll, curve, continuation(curve, np.array([ns["rn"], 0.5]), np.array([0.0, -1.0]),
                                          Settings(ds=0.005, ds_max=0.01, max_steps=40, bounds=(be, 0.6)))
    curves = [_equilibrium_curve("equilibria", problem, branch), _orbit_curve("symmetric cycles", orbits, cycles)]
    if switched is not None:
        curves.append(_orbit_curve("asymmetric cycles", switch.problem, switched))
    return DemoRun("tor", {"problem": problem, "equilibria": branch, "cycles": (orbits, cycles), "switch": switch,
                           "switched": switched, "torus": torus}, curves)


def lorenz_orbit(system, par: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """One period of Lorenz's stable symmetric cycle at ``par``, by integration (AUTO reads it from a
    data file): normalised times, states ``(3, m)`` and the period."""
    sol = solve_ivp(lambda t, x: system.f(x[:, None], par)[:, 0], (0.0, 8.0), [1.0, 1.0, 1.0], rtol=1e-8,
                    atol=1e-8, dense_output=True)
    t = np.linspace(6.0, 8.0, 20001)
    x = sol.sol(t)
    z = x[2] - (par[0] - 1)
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))  # two crossings per period (the orbit is symmetric)
    T = t[up[2]] - t[up[0]]
    return (t[up[0]:up[2]] - t[up[0]]) / T, x[:, up[0]:up[2]], T


def lor_runs() -> DemoRun:
    """lor: the symmetric cycle at rho = 280 continued down to its period doubling, then the doubled
    branch to its own period doubling."""
    system = demo.lor()
    par = np.array(demo.START["lor"])
    orbits = PeriodicOrbitProblem(Collocation(system, par, ["p1"], ntst=40, ncol=4))
    tau, x, T = lorenz_orbit(system, par)
    u0, axis = start_from_samples(orbits, tau, x, T, par, None)
    settings = Settings(ds=0.5, ds_max=25.0, max_steps=60, bounds=(200.0, 300.0), adapt_every=3)
    first = continue_orbits(orbits, u0, -axis, settings)  # towards smaller rho
    cascade = [(orbits, first)]
    for _ in range(2):  # the doubled branch, then the doubled branch of that
        problem, branch = cascade[-1]
        if not special(branch, PointKind.PD):
            break
        doubled, u1, d1 = double_period(problem, special(branch, PointKind.PD)[0], 0.5)
        cascade.append((doubled, continue_orbits(doubled, u1, d1, settings)))
    curves = [_orbit_curve(f"period x {2**i}", problem, branch) for i, (problem, branch) in enumerate(cascade)]
    return DemoRun("lor", {"cascade": cascade}, curves)


RUNS = {"ab": ab_runs, "pp2": pp2_runs, "plp": plp_runs, "fhn": fhn_runs, "tor": tor_runs, "lor": lor_runs}


# --------------------------------------------------------------------------- our values
def _row(name: str, quantity: str, key: str, ours, rtol: float | None = None) -> Row:
    return Row(name, quantity, key, ours, REFERENCE[key].rtol if rtol is None else rtol)


def _at(problem, branch: Branch, key: str, after: int = 0) -> np.ndarray:
    """The point of ``branch`` where its parameter is the reference's ``at`` (a user point of AUTO's)."""
    _, u, why = point_at(problem, branch, REFERENCE[key].at, after=after)
    if u is None:
        raise ArithmeticError(f"{key}: {why}")
    return u


def _value(problem, u: np.ndarray, name: str) -> float:
    """The free parameter ``name`` of ``problem`` at its solution ``u``."""
    return float(u[problem.coordinates[name]])


def _corrected(curve, locus: Branch, key: str, name: str) -> float:
    """The free parameter ``name`` where the curve's last point, corrected with the continuation
    parameter at the reference's ``at``, lies."""
    return _value(curve, correct_at(curve, locus.points[-1], REFERENCE[key].at)[0], name)


def _ab(run: DemoRun) -> list[Row]:
    rows = []
    for name in ("r2_2", "r2_3", "r2_4", "r2_5", "r2_6"):
        found = [s for s in run.branches["equilibria"][name][1].special if s["p1"] <= 0.25]
        kinds = {"r2_5": ["HB1", "LP1", "LP2", "HB2"], "r2_6": ["HB1", "LP1", "LP2", "HB2"]}.get(name, ["HB"])
        rows += [_row("ab", f"{label[:2]} p1 at p2 = {AB_P2[name]:.3g}", f"ab.{name}.{label}", s["p1"])
                 for s, label in zip(found, kinds)]
    for sign, kind, ref in ((+1, PointKind.BT, "ab.bt"), (-1, PointKind.CUSP, "ab.cusp")):
        curve, locus = run.branches["folds"][sign]
        point = special(locus, kind)[0]
        rows += [_row("ab", f"{kind.name} p1", f"{ref}.p1", point["p1"]),
                 _row("ab", f"{kind.name} p2", f"{ref}.p2", point["p2"])]
        key = "ab.x1b.p1" if sign > 0 else "ab.x1a.p1"
        rows.append(_row("ab", "fold locus p1 at p2 = 30", key, _corrected(curve, locus, key, "p1")))
    curve, locus = run.branches["hopf"][("p2", "p1")]
    rows.append(_row("ab", "Hopf locus p2 at p1 = 0.25", "ab.x2a.p2", _corrected(curve, locus, "ab.x2a.p2", "p2")))
    orbits, cycles = run.branches["cycles"]
    rows.append(_row("ab", "period at p1 = 0.25", "ab.r3_1.T",
                     _at(orbits, cycles, "ab.r3_1.T")[orbits.coll.period_index], PERIOD_RTOL))
    return rows


def _pp2(run: DemoRun) -> list[Row]:
    b = run.branches
    rows = [_row("pp2", "BP p1 (trivial)", "pp2.BP1", b["trivial"].special[0]["p1"])]
    if b["prey"] is not None:
        rows += [_row("pp2", "BP p1 (prey only)", "pp2.BP2", b["prey"].special[0]["p1"]),
                 _row("pp2", "LP p1", "pp2.LP", special(b["prey"], PointKind.LP)[0]["p1"])]
    rows.append(_row("pp2", "HB p1", "pp2.HB", special(b["both"], PointKind.HOPF)[0]["p1"]))
    return rows


def _plp(run: DemoRun) -> list[Row]:
    b = run.branches
    hopf = special(b["equilibria"], PointKind.HOPF)
    orbits, cycles = b["cycles"]
    k = orbits.coll.period_index
    folds = special(cycles, PointKind.LPC)
    rows = [_row("plp", "HB rho (1)", "plp.HB1", hopf[0]["rho"]), _row("plp", "HB rho (2)", "plp.HB2", hopf[1]["rho"]),
            _row("plp", "LPC rho (1)", "plp.r2_1.LP", folds[0]["rho"]),
            _row("plp", "LPC rho (2)", "plp.r2_2.LP", folds[1]["rho"]),
            _row("plp", "period at rho = 4", "plp.r2_1.T4", _at(orbits, cycles, "plp.r2_1.T4", folds[0].index)[k],
                 PERIOD_RTOL)]
    for sign, key in ((+1, "plp.r3a.rho"), (-1, "plp.r3b.rho")):
        curve, locus = b["hopf"][sign]
        rows.append(_row("plp", "Hopf locus rho at S0 = 109", key, _corrected(curve, locus, key, "rho")))
    for sign, key in ((+1, "plp.r5a.rho111"), (-1, "plp.r5b.rho109")):
        _, curve, locus = b["fold_of_cycles"][sign]
        rows.append(_row("plp", f"cycle-fold locus rho at S0 = {REFERENCE[key].at:.0f}", key,
                         _corrected(curve, locus, key, "rho")))
    return rows


def _fhn(run: DemoRun) -> list[Row]:
    b = run.branches
    rows = [_row("fhn", "HB a", "fhn.HB", b["equilibria"].special[0]["a"])]
    for free, stop, key, what in ((("a", "c"), 10.0, "fhn.r3.a", "Hopf locus a at c = 10"),
                                  (("c", "a"), 0.0, "fhn.r4.c", "Hopf locus c at a = 0")):
        curve, locus = b["hopf"][free]
        rows.append(_row("fhn", what, key, _value(curve, correct_at(curve, locus.points[-1], stop)[0], free[0])))
    orbits, cycles = b["cycles"]
    rows.append(_row("fhn", "period on the canard branch", "fhn.r2.T",
                     _at(orbits, cycles, "fhn.r2.T")[orbits.coll.period_index], PERIOD_RTOL))
    return rows


def _tor(run: DemoRun) -> list[Row]:
    b = run.branches
    orbits, cycles = b["cycles"]
    k = orbits.coll.period_index
    lpc, bp = special(cycles, PointKind.LPC)[0], special(cycles, PointKind.BP)[0]
    rows = [_row("tor", "HB rn", "tor.HB", special(b["equilibria"], PointKind.HOPF)[0]["rn"]),
            _row("tor", "BP rn (equilibria)", "tor.BP", special(b["equilibria"], PointKind.BP)[0]["rn"]),
            _row("tor", "LPC rn", "tor.r2.LP", lpc["rn"]),
            _row("tor", "LPC period", "tor.r2.LP.T", lpc.u[k], PERIOD_RTOL),
            _row("tor", "LPC unstable multiplier", "tor.r2.LP.mu", np.max(np.abs(lpc.record.multipliers)),
                 MULTIPLIER_RTOL),
            _row("tor", "BP of cycles rn", "tor.r2.BP", bp["rn"])]
    if b["switched"] is not None:
        ns, pd = special(b["switched"], PointKind.NS)[0], special(b["switched"], PointKind.PD)[0]
        pair = [m for m in ns.record.multipliers if m.imag > 0][0]
        other = [m for m in nontrivial(pd.record.multipliers) if abs(m + 1) > 1e-3][0]
        rows += [_row("tor", "TR rn", "tor.r3.TR", ns["rn"]),
                 _row("tor", "TR period", "tor.r3.TR.T", ns.u[k], PERIOD_RTOL),
                 _row("tor", "TR multiplier pair", "tor.r3.TR.mu", pair, MULTIPLIER_RTOL),
                 _row("tor", "PD rn", "tor.r3.PD", pd["rn"]),
                 _row("tor", "PD other multiplier", "tor.r3.PD.mu", other.real, MULTIPLIER_RTOL)]
    if b["torus"] is not None:
        coll, curve, locus = b["torus"]
        z = correct_at(curve, locus.points[-1], REFERENCE["tor.r5.rn"].at)[0]
        rows += [_row("tor", "torus curve rn at be = 0.4569", "tor.r5.rn", _value(curve, z, "rn")),
                 _row("tor", "torus curve period there", "tor.r5.T", curve.orbit(z)[0][coll.period_index])]
    return rows


def _lor(run: DemoRun) -> list[Row]:
    orbits, first = run.branches["cascade"][0]
    pd1 = special(first, PointKind.PD)[0]
    rows = [_row("lor", "PD third multiplier", "lor.PD1.mu", pd1.record.multipliers[-1].real, MULTIPLIER_RTOL)]
    for i, (problem, branch) in enumerate(run.branches["cascade"]):
        rows += [_row("lor", f"PD rho ({i + 1})", f"lor.PD{i + 1}", s[problem.parameter])
                 for s in special(branch, PointKind.PD)[:1]]
    return rows


_ROWS = {"ab": _ab, "pp2": _pp2, "plp": _plp, "fhn": _fhn, "tor": _tor, "lor": _lor}


def compare(run: DemoRun) -> list[Row]:
    """Every value of ``run`` that has a reference, ours beside it."""
    return _ROWS[run.name](run)


def run(name: str) -> DemoRun:
    """Run demo ``name`` (one of :data:`DEMOS`)."""
    if name not in RUNS:
        raise ValueError(f"name must be one of {DEMOS}, got {name!r}")
    return RUNS[name]()
