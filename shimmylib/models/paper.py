"""The paper's own settings, defined once: its absorber tunings and its parameter set-ups.

Table 1 is the default of :class:`~shimmylib.models.parameters.Params`; this module holds what the
paper adds to it, so that notebooks, tests and benchmarks import these values instead of typing them.
"""

from __future__ import annotations

import decimal

from .parameters import Absorber, Params

__all__ = ["TUNING_V_MAX", "TUNING_V_MIN", "FIG7_K_NL", "FIG8_K_NL", "FIG10_K_NL", "FIG10_V", "paper_params",
           "BAUTIN_K_NL", "FOLDS_V_LINEAR", "FOLD_V_BAUTIN", "K_NL_UNSAFE_CLOSES", "K_NL_CUSP", "printed_unit",
           "FIG9_K_NL", "NS_K_NL_THRESHOLD", "TORUS_K_NL",
           "RHO_0", "RHO_SLOPE", "CRITICAL_K_NL", "WHEEL_V_MAX", "WHEEL_V_MIN", "WHEEL_WIDTH", "V_MAX_OPTIMUM",
           "V_MIN_OPTIMUM", "WIDTH_OPTIMUM", "GAMMA_V_MAX", "ZETA_V_MAX", "GAMMA_V_MIN", "ZETA_V_MIN", "FIG6_V_MAX",
           "NEAR_UNSTABLE_V", "TRAIL_STABLE_ALL_V", "TRAIL_WIDEST", "V_MAX_STATED"]

#: Section 4.1, Fig. 4a: the printed tuning that minimises v_max (k_a, c_a), with I_a = I_z / 20.
TUNING_V_MAX: tuple[float, float] = (0.4030, 0.01393)
#: Section 4.1, Fig. 4b: the printed tuning that maximises v_min (k_a, c_a).
TUNING_V_MIN: tuple[float, float] = (0.3692, 0.01322)
#: The k_nl values of the branches drawn in Fig. 7 and Fig. 8.
FIG7_K_NL: tuple[float, ...] = (-0.1, -0.05926, -0.04421, 0.0, 0.025)
FIG8_K_NL: tuple[float, ...] = (-0.1, -0.05926, -0.04421, -0.031, -0.025, 0.0, 0.025)
#: Fig. 10's axes: the k_nl range (-) and the speed ranges (m/s) of its two panels (left: around the
#: lower Hopf point; right: above the absorber's v_max).
FIG10_K_NL: tuple[float, float] = (-0.15, 0.05)
FIG10_V: tuple[tuple[float, float], tuple[float, float]] = ((0.40, 0.74), (5.6, 14.0))

#: The linear absorber (no cubic stiffness), the paper's reference case of Sections 4.1-4.3.
LINEAR_K_NL: float = 0.0
__all__ += ["LINEAR_K_NL"]

# --- chapter 4 (continuation) ---
#: Sect. 4.3: the k_nl of the Bautin point of the upper Hopf point (l1 = 0).
BAUTIN_K_NL: float = -0.04421
#: Sect. 4.3: the folds of cycles of the linear absorber (m/s).
FOLDS_V_LINEAR: tuple[float, float] = (0.68, 13.3)
#: Sect. 4.3: the right fold of cycles at the Bautin stiffness (m/s).
FOLD_V_BAUTIN: float = 8.81
#: Sect. 4.3: the k_nl at which the right unsafe region closes (its fold reaches the upper Hopf point).
K_NL_UNSAFE_CLOSES: float = -0.0574
#: Sect. 4.3: the k_nl below which the right fold of cycles disappears (a cusp of cycles).
K_NL_CUSP: float = -0.05926



# --- chapter 5 (quasiperiodicity) ---
#: Fig. 9: the k_nl of the quasiperiodic motion drawn (its speed is not stated): the Bautin stiffness.
FIG9_K_NL: float = BAUTIN_K_NL
#: Sect. 4.3: Neimark-Sacker points (tori) exist only for k_nl at most this value.
NS_K_NL_THRESHOLD: float = -0.0306
#: The softening values of Fig. 8 at which the tori of its blue curves are looked for.
TORUS_K_NL: tuple[float, ...] = tuple(k for k in FIG8_K_NL if k < 0)


# --- stated values that chapters 1-3 compare with (thin13) -------------------------------------------
#: Section 4.2, Eqs. (13)-(14): rho = RHO_0 + RHO_SLOPE * k_nl at the lower and upper Hopf points of the
#: main unstable interval, with the tuning TUNING_V_MAX.
RHO_0: tuple[float, float] = (0.0007302, 0.01142)
RHO_SLOPE: tuple[float, float] = (0.02810, 0.2583)
#: Section 4.2: the k_nl below which the lower and the upper Hopf point are supercritical.
CRITICAL_K_NL: tuple[float, float] = (-0.02599, -0.04421)
#: Section 4.1: the wheel without absorber, v_max, v_min (m/s) and the width of its unstable range.
WHEEL_V_MAX, WHEEL_V_MIN, WHEEL_WIDTH = 89.71, 0.225, 89.48
#: Section 4.1, Fig. 4: the optima (m/s) of v_max, v_min and the width of the unstable range.
V_MAX_OPTIMUM, V_MIN_OPTIMUM, WIDTH_OPTIMUM = 5.478, 3.1816, 4.74
#: Section 4.1, Figs. 4-5: gamma and zeta_a of the printed tunings TUNING_V_MAX and TUNING_V_MIN.
GAMMA_V_MAX, ZETA_V_MAX = 1.270, 0.06938
GAMMA_V_MIN, ZETA_V_MIN = 1.215, 0.06882
#: Section 4.1, Fig. 6: v_max (m/s) at the v_max optimum with gamma or c_a multiplied by a factor.
FIG6_V_MAX: dict[tuple[str, float], float] = {("gamma", 1.1): 19.27, ("gamma", 0.9): 32.5,
                                             ("c_a", 1.1): 5.857, ("c_a", 0.9): 11.45}
#: Section 3.1: the trail above which the wheel alone is stable at every V ("larger than"), and the trail
#: of its widest unstable range ("about").
TRAIL_STABLE_ALL_V, TRAIL_WIDEST = 1.6, 0.7
#: Section 4.1: the speed (m/s) near which the v_max optimum is "very close" to the unstable region.
NEAR_UNSTABLE_V = 9.0


def printed_unit(value: float) -> float:
    """One unit of the last digit with which ``value`` is printed (its shortest repr, an integer to 1): the resolution of a
    number the paper states.

    >>> printed_unit(89.71), printed_unit(0.225), printed_unit(WHEEL_WIDTH)
    (0.01, 0.001, 0.01)
    >>> printed_unit(0.68), printed_unit(13.3), printed_unit(-0.05926), printed_unit(13.0), printed_unit(1e-7)
    (0.01, 0.1, 1e-05, 1.0, 1e-07)
    """
    exponent = min(decimal.Decimal(repr(float(value))).normalize().as_tuple().exponent, 0)  # 13.0 -> 1
    return float(decimal.Decimal(1).scaleb(exponent))


def paper_params(k_nl: float = 0.0, tuning: tuple[float, float] = TUNING_V_MAX, **wheel: float) -> Params:
    """Table 1 with the paper's absorber (``tuning`` = (k_a, c_a), I_a = I_z / 20) and cubic stiffness ``k_nl``.

    >>> paper_params(k_nl=-0.05).absorber
    Absorber(k_a=0.403, c_a=0.01393, I_a=0.025, k_nl=-0.05)
    """
    try:
        k_a, c_a = tuning
    except (TypeError, ValueError):
        raise TypeError(f"tuning must be a pair (k_a, c_a), got {tuning!r}") from None
    wheel_only = Params(**wheel)
    return wheel_only.replace(absorber=Absorber(k_a=k_a, c_a=c_a, I_a=wheel_only.I_z / 20, k_nl=k_nl))


# --------------------------------------------------------------------------- chapter 7 (design sweeps)
#: Sections 4.2-4.3 at the paper's absorber (I_a = I_z / 20): the k_nl below which the low-speed and the
#: high-speed Hopf points are supercritical (normal form), the unsafe region above v_max vanishes and
#: the fold of cycles disappears (continuation).
SOFTENING_THRESHOLDS: dict[str, float] = {"lower_hopf": CRITICAL_K_NL[0], "upper_hopf": CRITICAL_K_NL[1],
                                          "unsafe_gone": K_NL_UNSAFE_CLOSES, "fold_gone": K_NL_CUSP}
#: The paper's absorber inertia as a fraction of the wheel's, I_a / I_z (Section 4.1).
INERTIA_RATIO: float = 1 / 20
__all__ += ["SOFTENING_THRESHOLDS", "INERTIA_RATIO"]


# --- chapter 8 (other tyre models): the paper's stated values it compares with
#: Section 4.2: the stability boundary of the v_max tuning with the linear absorber (V = 5.48), which the
#: paper-model optimum of chapter 8's generic tuning search must reproduce.
V_MAX_STATED: float = 5.48
