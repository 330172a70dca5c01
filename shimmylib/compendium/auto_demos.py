"""The AUTO-07p demo problems of ``tests/test_auto_demos.py``: models, reference values and the calls.

The equations are transcribed from the plain-math descriptions in
``../shared/reference/auto-demos/demos.json`` (AUTO-07p demos ``ab``, ``tor``, ``plp``, ``lor``,
``fhn``, ``pp2``), with the parameter values AUTO actually used (its single-precision Fortran
constants, e.g. ``-0.60000002384``). :data:`REFERENCE` holds the values the tests compare with,
each with its source in that file: an exact value where one is known, else the independent
SciPy re-solution of the defining system (``checks``), else AUTO's own value. Every computation goes
through the public calls of :mod:`shimmylib.engines.continuation`, as for the towed wheel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import sympy as sp

from shimmylib.engines.continuation import Branch
from shimmylib.engines.system import System, from_sympy

#: Relative tolerance of a value checked against an exact value or an independent SciPy re-solution.
EXACT_RTOL = 1e-9
#: Relative tolerance of a value checked against AUTO's own output only.
AUTO_RTOL = 1e-7
#: Where the reference file lives relative to the repository (absent on a clone without ``shared/``).
DEMOS_JSON = "../shared/reference/auto-demos/demos.json"


@dataclass(frozen=True)
class Ref:
    """A reference value, where it comes from (demo, run, label, kind) and the relative tolerance.

    The tolerance follows the source: exact values and SciPy re-solutions (which agree with AUTO's
    converged points to about 1e-10) get 1e-9; AUTO values without an independent check get 1e-7
    (AUTO's detected points with EPSS <= 1e-5 are good to about 1e-8; its NTST = 20 cycle-fold locus
    to a few 1e-8, as its converged fold at S0 = 110, 2.7596872882, against SciPy's 2.7596872229
    shows). ``at`` is the parameter value at which AUTO (and SciPy after it) stopped on a curve, e.g.
    ``29.999999982`` for a user point at ``PAR(2) = 30``: the reference holds there, not at the round
    value.
    """

    value: float | complex
    kind: str  # "exact", "scipy" or "auto"
    source: str
    at: float = math.nan  # for a point on a curve or branch at a given parameter: AUTO's value of it

    @property
    def rtol(self) -> float:
        return AUTO_RTOL if self.kind == "auto" else EXACT_RTOL


def fhn_hopf_a(b: float, c: float) -> float:
    """The exact Hopf value of ``a`` of the FitzHugh-Nagumo demo at ``(b, c)`` (the branch with x > 0)."""
    x = math.sqrt(1 - b / c**2)
    return x + b * (x**3 / 3 - x)


#: Reference values. ``scipy``: the independent re-solution in ``checks`` of demos.json; ``auto``:
#: AUTO-07p's value (point ``label`` of ``run``); ``exact``: derived by hand (formula in the comment).
REFERENCE = {
    # ab: equilibria of the CSTR in p1 at several p2 (runs r2_2 .. r2_6, detected with EPSS 1e-5)
    "ab.r2_2.HB": Ref(0.1650420329454086, "scipy", "ab r2_2 label 7 HB, scipy"),
    "ab.r2_3.HB": Ref(0.14688246439, "auto", "ab r2_3 label 7 HB, auto"),
    "ab.r2_4.HB": Ref(0.13253843398, "auto", "ab r2_4 label 7 HB, auto"),
    "ab.r2_5.HB1": Ref(0.12086570997097008, "scipy", "ab r2_5 label 7 HB, scipy"),
    "ab.r2_5.LP1": Ref(0.12190115042, "auto", "ab r2_5 label 8 LP, auto"),
    "ab.r2_5.LP2": Ref(0.11701473407, "auto", "ab r2_5 label 9 LP, auto"),
    "ab.r2_5.HB2": Ref(0.21708047798462618, "scipy",
                       "ab r2_5 label 10 HB, scipy (AUTO's detected 0.21707942746 is 5e-6 off)"),
    "ab.r2_6.HB1": Ref(0.11115347528661816, "scipy", "ab r2_6 label 7 HB, scipy"),
    "ab.r2_6.LP1": Ref(0.1115650707771258, "scipy", "ab r2_6 label 8 LP, scipy"),
    "ab.r2_6.LP2": Ref(0.09957412014003934, "scipy", "ab r2_6 label 9 LP, scipy"),
    "ab.r2_6.HB2": Ref(0.1838345767522458, "scipy",
                       "ab r2_6 label 10 HB, scipy (AUTO's detected 0.18383291854 is 9e-6 off)"),
    # ab: cycles from the Hopf point at p2 = 14, period where p1 = 0.25 (r3_1 label 18)
    "ab.r3_1.T": Ref(2.2203416326880454, "scipy", "ab r3_1 label 18 UZ period, scipy shooting", at=0.25000000109),
    # ab: two-parameter fold and Hopf loci (x1a, x1b, x2a, x2b)
    "ab.cusp.p1": Ref(math.exp(-2), "exact", "exact: cusp at (exp(-2), 16) (x1a CP18)"),
    "ab.cusp.p2": Ref(16.0, "exact", "exact"),
    "ab.bt.p1": Ref(math.exp(-4 / 3) / 3, "exact", "exact: Bogdanov-Takens at (exp(-4/3)/3, 64/3) (x1b, x2b BT18)"),
    "ab.bt.p2": Ref(64 / 3, "exact", "exact"),
    "ab.x1a.p1": Ref(0.009640149548837887, "scipy",
                     "ab x1a label 20 UZ (fold locus at p2 = 30), scipy", at=29.999999982),
    "ab.x1b.p1": Ref(0.057373007503022606, "scipy",
                     "ab x1b label 19 UZ (fold locus at p2 = 30), scipy", at=29.999999993),
    "ab.x2a.p2": Ref(11.447007890039417, "scipy",
                     "ab x2a label 18 UZ (Hopf locus at p1 = 0.25), scipy", at=0.25000000013),
    # pp2: equilibria in p1 (r1)
    "pp2.BP1": Ref(0.6, "exact", "exact: trivial branch u = 0 loses rank where p2 - p1 p3 = 0 (AUTO BP 0.59999999798)"),
    "pp2.BP2": Ref((2 / 3) / (1 - math.exp(-5 / 3)), "exact",
                   "exact: u1 = 1/p4, u2 = 0 with p2 u1 (1 - u1) = p1 (1 - exp(-p3 u1)) (AUTO BP 0.82190434957)"),
    "pp2.LP": Ref(0.8329293222341569, "scipy", "pp2 r1 label 5 LP, scipy"),
    "pp2.HB": Ref(0.671593847478832, "scipy", "pp2 r1 label 9 HB, scipy"),
    # tor: equilibria (r1) and cycles (r2, r3)
    "tor.HB": Ref(-0.5893365122121422, "scipy", "tor r1 label 2 HB, scipy"),
    "tor.BP": Ref(-0.5, "exact", "exact: det f_x(0) = -(be + rn) / r vanishes at rn = -be (AUTO BP -0.50000000007)"),
    "tor.r2.LP": Ref(-0.5843347973333054, "scipy", "tor r2 label 7 LP, scipy shooting"),
    "tor.r2.LP.T": Ref(8.426472999637001, "scipy", "tor r2 label 7 LP period, scipy shooting"),
    "tor.r2.BP": Ref(-0.58702902703, "auto", "tor r2 label 8 BP (symmetry breaking), auto"),
    "tor.r3.TR": Ref(-0.5916502180467471, "scipy", "tor r3 label 15 TR, scipy shooting"),
    "tor.r3.TR.T": Ref(8.794151724331185, "scipy", "tor r3 label 15 TR period, scipy shooting"),
    "tor.r3.PD": Ref(-0.6149552401793331, "scipy", "tor r3 label 16 PD, scipy shooting"),
    "tor.r5.rn": Ref(-0.59589628656, "auto", "tor r5 label 28 EP (torus locus in (rn, be), converged)",
                     at=0.45685565321),
    "tor.r5.T": Ref(8.4106964261, "auto", "tor r5 label 28 EP period", at=0.45685565321),
    # plp: equilibria in rho (r1), cycles (r2_1, r2_2), Hopf locus (r3a/b), cycle-fold locus (r5a/b)
    "plp.HB1": Ref(3.4999530115151933, "scipy", "plp r1 label 2 HB, scipy"),
    "plp.HB2": Ref(4.650459055178013, "scipy", "plp r1 label 3 HB, scipy"),
    "plp.r2_1.LP": Ref(2.759687222870225, "scipy", "plp r2_1 label 5 LP, scipy shooting"),
    "plp.r2_1.T4": Ref(6.739662751028534, "scipy",
                       "plp r2_1 label 6 UZ period at rho = 4, scipy shooting", at=3.9999999999),
    "plp.r2_2.LP": Ref(5.007840397221064, "scipy", "plp r2_2 label 5 LP, scipy shooting"),
    "plp.r3a.rho": Ref(5.1096665174839115, "scipy",
                       "plp r3a label 9 UZ (Hopf locus at S0 = 109), scipy", at=109.00000011),
    "plp.r3b.rho": Ref(3.103863182065234, "scipy",
                       "plp r3b label 9 UZ (Hopf locus at S0 = 109), scipy", at=108.99999989),
    "plp.r5a.rho111": Ref(2.9862945702, "auto",
                          "plp r5a label 10 UZ (cycle-fold locus at S0 = 111), auto; 2.4e-8 high: our value, "
                          "2.98629449827, is mesh-converged (NTST 80 and 160 agree to 1e-11)", at=111.00000013),
    "plp.r5b.rho109": Ref(2.582642451, "auto",
                          "plp r5b label 10 UZ (cycle-fold locus at S0 = 109), auto; 2.4e-8 high: our value, "
                          "2.58264238910, is mesh-converged (NTST 80 and 160 agree to 1e-11)", at=109.00000016),
    # fhn: exact Hopf points (tr f_x = 0 at the equilibrium): x^2 = 1 - b / c^2, y = x^3 / 3 - x, a = x + b y
    "fhn.HB": Ref(fhn_hopf_a(0.80000001192, 3.0), "exact",
                  "exact, c = 3 (AUTO detected 0.4227723242 with EPSS 1e-4; scipy 0.42281762086)"),
    "fhn.r3.a": Ref(fhn_hopf_a(0.80000001192, 10.0), "exact", "exact, c = 10 (fhn r3 label 4 UZ, scipy 0.46267146078)"),
    "fhn.r4.c": Ref(math.sqrt(0.80000001192), "exact",
                    "exact: at a = 0 the Hopf point is x = 0, c = sqrt(b) (r4 label 4)"),
    "fhn.r2.T": Ref(9.538331244688418, "scipy",
                    "fhn r2 label 7 UZ period at a = -8.7184223035e-06, scipy shooting", at=-8.7184223035e-06),
    # Floquet multipliers at the points re-located by shooting (checks, multipliers_at_scipy_root)
    "tor.r2.LP.mu": Ref(2.6863323412629985, "scipy", "tor r2 label 7 LP, unstable multiplier, scipy shooting"),
    "tor.r3.TR.mu": Ref(complex(0.820178060903123, 0.5721083362556195), "scipy",
                        "tor r3 label 15 TR, multiplier pair, scipy shooting"),
    "tor.r3.PD.mu": Ref(-0.4790701093518782, "scipy", "tor r3 label 16 PD, other multiplier, scipy shooting"),
    "lor.PD1.mu": Ref(-0.0013992113195965927, "scipy", "lor r1 label 2 PD, third multiplier, scipy shooting"),
    # lor: the period-doubling cascade (r1, r2, r3), re-located by shooting in checks
    "lor.PD1": Ref(229.40670855957413, "scipy", "lor r1 label 2 PD, scipy shooting"),
    "lor.PD2": Ref(218.21012777719332, "scipy", "lor r2 label 4 PD, scipy shooting"),
    "lor.PD3": Ref(215.96593063093604, "scipy", "lor r3 label 6 PD, scipy shooting"),
}



# --------------------------------------------------------------------------- the models
def _system(states: str, params: str, rhs, name: str) -> System:
    x, p = sp.symbols(states), sp.symbols(params)
    return from_sympy(x, p, rhs(*x, *p), name=name)


def ab() -> System:
    """A -> B reaction in a stirred tank; ``par = (p1, p2, p3)`` (Damkohler number, heat of reaction,
    heat transfer)."""
    return _system("u1 u2", "p1 p2 p3", lambda u1, u2, p1, p2, p3: [
        -u1 + p1 * (1 - u1) * sp.exp(u2),
        -u2 + p1 * p2 * (1 - u1) * sp.exp(u2) - p3 * u2], "ab")


def pp2() -> System:
    """Predator-prey with harvesting; ``par = (p1, p2, p3, p4)``, ``p1`` the quota."""
    return _system("u1 u2", "p1 p2 p3 p4", lambda u1, u2, p1, p2, p3, p4: [
        p2 * u1 * (1 - u1) - u1 * u2 - p1 * (1 - sp.exp(-p3 * u1)),
        -u2 + p4 * u1 * u2], "pp2")


def tor() -> System:
    """An electronic circuit with a torus bifurcation; ``par = (rn, be, ga, r, a3, b3)``."""
    return _system("x y z", "rn be ga r a3 b3", lambda x, y, z, rn, be, ga, r, a3, b3: [
        (-(be + rn) * x + be * y - a3 * x**3 + b3 * (y - x) ** 3) / r,
        be * x - (be + ga) * y - z - b3 * (y - x) ** 3,
        y], "tor")


def plp() -> System:
    """A model of a biochemical reaction; ``par = (S0, A0, alpha, rho, kappa)``."""
    def rhs(S, A, S0, A0, alpha, rho, kappa):
        R = S * A / (1 + S + kappa * S**2)
        return [(S0 - S) - rho * R, alpha * (A0 - A) - rho * R]
    return _system("S A", "S0 A0 alpha rho kappa", rhs, "plp")


def lor() -> System:
    """The Lorenz equations; ``par = (p1, p2, p3) = (rho, beta, sigma)``."""
    return _system("u1 u2 u3", "p1 p2 p3", lambda u1, u2, u3, p1, p2, p3: [
        p3 * (u2 - u1), p1 * u1 - u2 - u1 * u3, u1 * u2 - p2 * u3], "lor")


def fhn() -> System:
    """FitzHugh-Nagumo; ``par = (a, b, c)``."""
    return _system("x y", "a b c", lambda x, y, a, b, c: [
        c * (x - x**3 / 3 + y), -(x - a + b * y) / c], "fhn")


#: The parameter values AUTO used at the start of each demo (single-precision constants as printed).
START = {
    "ab": [0.0, 8.0, 3.0],
    "pp2": [0.0, 3.0, 5.0, 3.0],
    "tor": [-0.89999997616, 0.5, -0.60000002384, 0.60000002384, 0.3285779953, 0.93357801437],
    "plp": [110.0, 500.0, 0.20000000298, 2.021627903, 0.10000000149],
    "lor": [280.0, 2.6666666667, 10.0],
    "fhn": [0.0, 0.80000001192, 3.0],
}


# --------------------------------------------------------------------------- the calls
def points(branch: Branch, kind: str, index: int) -> list[float]:
    """The continuation parameter (component ``index`` of ``u``) at the special points of ``kind``."""
    return [float(s.u[index]) for s in branch.special if s.kind == kind]
