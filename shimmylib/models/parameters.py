"""Parameters of the towed wheel (Table 1) and of the attached NLTVA.

All quantities are non-dimensional as in the paper: lengths in units of the unloaded tyre radius,
masses in units of the unsprung mass, forces in units of the nominal tyre load, time in seconds and
angles in radians.

The symbols, used as attribute names throughout ``shimmylib``, are explained once in
:data:`DESCRIPTIONS` (the towing velocity ``V`` is the bifurcation parameter and is never stored in
:class:`Params`).
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike

__all__ = ["DESCRIPTIONS", "Absorber", "Params", "WHEEL_NAMES", "ABSORBER_NAMES", "check_real", "check_velocity", "check_velocities",
           "check_params", "check_tyre_forces", "check_speed_grid",
           "frequency_ratio", "stiffness_for_ratio", "damping_ratio", "damping_for_ratio"]

#: What each parameter is (all non-dimensional, see the module docstring).
DESCRIPTIONS: dict[str, str] = {
    "I_z": "yaw moment of inertia of the wheel about its centre of mass",
    "m": "mass of the towed system",
    "c_psi": "yaw damping coefficient of the suspension",
    "k_psi": "yaw stiffness coefficient of the suspension",
    "sigma0": "relaxation length at zero slip, sigma = sigma0 exp(-alpha'^2)",
    "e": "mechanical trail (swivel axis to wheel centre)",
    "a": "half of the tyre contact length",
    "B": "Magic Formula stiffness factor of the lateral force",
    "C": "Magic Formula shape factor of the lateral force",
    "D": "Magic Formula peak value of the lateral force",
    "E": "Magic Formula curvature factor of the lateral force",
    "Bt": "stiffness factor of the pneumatic trail",
    "Ct": "shape factor of the pneumatic trail",
    "Dt": "peak value of the pneumatic trail (the trail at zero slip)",
    "Et": "curvature factor of the pneumatic trail",
    "k_a": "linear stiffness of the absorber spring",
    "c_a": "damping coefficient of the absorber",
    "I_a": "moment of inertia of the absorber (default 0.025 = I_z / 20)",
    "k_nl": "cubic stiffness of the absorber spring (softening if negative)",
    "V": "towing velocity, the bifurcation parameter",
}

_POSITIVE = {"I_z", "m", "sigma0", "I_a", "k_a"}
_NON_NEGATIVE = {"a", "c_a", "c_psi", "k_psi"}
_WHY_POSITIVE = {"k_a": " (with k_a = 0 the absorber angle has no restoring spring, so the equilibrium is not "
                        "isolated: a zero eigenvalue at every V)"}


def check_real(owner: str, name: str, value: object) -> float:
    """``value`` as a finite float, or :class:`TypeError` / :class:`ValueError` naming ``owner.name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{owner}.{name} must be a real number, got {value!r} ({type(value).__name__})")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{owner}.{name} must be finite, got {value!r}")
    return value


def _validate(obj: object) -> None:
    """Check every numeric field (real, finite, sign rules) and store it as a Python float."""
    owner = type(obj).__name__
    for f in fields(obj):  # type: ignore[arg-type]
        if f.name == "absorber":
            continue
        value = check_real(owner, f.name, getattr(obj, f.name))
        if f.name in _POSITIVE and value <= 0:
            raise ValueError(f"{owner}.{f.name} must be positive, got {value!r}{_WHY_POSITIVE.get(f.name, '')}")
        if f.name in _NON_NEGATIVE and value < 0:
            raise ValueError(f"{owner}.{f.name} must be non-negative, got {value!r}")
        object.__setattr__(obj, f.name, value)  # numpy scalars become floats: one type, exact equality


def check_velocity(V: float) -> float:
    """Return ``V`` as a float; :class:`TypeError` unless real, :class:`ValueError` unless finite and positive."""
    arr = check_velocities(V)
    if arr.size != 1:
        raise TypeError(f"towing velocity V must be a single number here, got an array of shape {arr.shape}")
    return float(arr.reshape(-1)[0])


def check_velocities(V: ArrayLike) -> np.ndarray:
    """``V`` (a scalar or an array of towing velocities) as a float array, checked like :func:`check_velocity`.

    Raises
    ------
    TypeError
        If ``V`` is None, a string, a boolean or not real-valued.
    ValueError
        If any velocity is NaN, infinite, zero or negative.
    """
    arr = np.asarray(V) if V is not None and not isinstance(V, (str, bytes)) else np.asarray(None)
    if arr.dtype.kind not in "iuf":
        raise TypeError(f"towing velocity V must be a real number or an array of them, got {V!r}")
    arr = arr.astype(float)
    bad = ~np.isfinite(arr) | (arr <= 0)
    if np.any(bad):
        raise ValueError(f"towing velocity V must be finite and positive, got {float(arr[bad].flat[0])!r}")
    return arr


def check_params(p: object, name: str = "p", absorber: bool = False) -> "Params":
    """``p`` itself if it is a :class:`Params` (with an absorber when ``absorber``).

    Raises
    ------
    TypeError
        If ``p`` is not a :class:`Params` (a dict, an :class:`Absorber`, None, ...), naming ``name``.
    ValueError
        If ``absorber`` is asked for and ``p`` has none.
    """
    if not isinstance(p, Params):
        raise TypeError(f"{name} must be a Params, got {type(p).__name__}")
    if absorber and p.absorber is None:
        raise ValueError(f"{name} must have an absorber (Params.absorber is None)")
    return p


def check_tyre_forces(p: object, name: str = "p") -> "Params":
    """``p`` (a :class:`Params`) whose Magic Formula has a positive cornering stiffness ``C_fa = B C D``
    and a non-zero peak ``D``: what a tyre model tied to it (its stiffness and friction limit) needs.

    Raises
    ------
    TypeError
        As :func:`check_params`.
    ValueError
        Naming ``name`` and the coefficient otherwise.
    """
    p = check_params(p, name)
    if not p.C_fa > 0:
        raise ValueError(f"{name}.C_fa = B C D must be positive for a tyre tied to the Magic Formula, got {p.C_fa!r}")
    if p.D == 0:
        raise ValueError(f"{name}.D must be non-zero (the friction limit |D|) for a tyre tied to the Magic Formula")
    return p


def check_speed_grid(V_grid: ArrayLike, name: str = "V_grid") -> np.ndarray:
    """``V_grid`` as a float array: 1-D, at least two speeds, each finite and positive, increasing.

    Raises
    ------
    TypeError
        If the speeds are not real numbers (as :func:`check_velocities`), naming ``name``.
    ValueError
        If a speed is not finite and positive, or the grid is not an increasing 1-D array of two or
        more speeds, naming ``name``.
    """
    try:
        V = check_velocities(V_grid)
    except (TypeError, ValueError) as err:
        raise type(err)(f"{name}: {err}") from None
    if V.ndim != 1 or V.size < 2 or np.any(np.diff(V) <= 0):
        raise ValueError(f"{name} must be an increasing 1-D array of two or more positive speeds, got shape "
                         f"{V.shape}")
    return V


# --------------------------------------------------------------------------- the absorber's own terms
def frequency_ratio(k_a: ArrayLike, I_a: ArrayLike, I_t: ArrayLike, k_psi: ArrayLike) -> np.ndarray:
    """``gamma = omega_a / omega_1 = sqrt((k_a / I_a) / (k_psi / I_t))``; broadcasts its arguments."""
    return np.sqrt(np.asarray(k_a) * I_t / (np.asarray(I_a) * k_psi))


def stiffness_for_ratio(gamma: ArrayLike, I_a: ArrayLike, I_t: ArrayLike, k_psi: ArrayLike) -> np.ndarray:
    """The absorber stiffness ``k_a = gamma**2 I_a k_psi / I_t`` of frequency ratio ``gamma``."""
    return np.asarray(gamma) ** 2 * I_a * k_psi / I_t


def damping_ratio(c_a: ArrayLike, k_a: ArrayLike, I_a: ArrayLike) -> np.ndarray:
    """Damping ratio of the absorber, ``zeta_a = c_a / (2 sqrt(I_a k_a))``."""
    return np.asarray(c_a) / (2.0 * np.sqrt(np.asarray(I_a) * k_a))


def damping_for_ratio(zeta_a: ArrayLike, k_a: ArrayLike, I_a: ArrayLike) -> np.ndarray:
    """The absorber damping ``c_a = 2 zeta_a sqrt(I_a k_a)`` of damping ratio ``zeta_a``."""
    return 2.0 * np.asarray(zeta_a) * np.sqrt(np.asarray(I_a) * k_a)


@dataclass(frozen=True)
class Absorber:
    """The NLTVA: a rotational inertia ``I_a`` tied to the wheel by a spring and a damper.

    The restoring torque of the spring is ``k_a d + k_nl d**3`` with ``d = psi - phi``; the damping
    torque is ``c_a d_dot``. Every field must be a finite real number (NumPy scalars are accepted and
    stored as floats); ``k_a`` and ``I_a`` must be positive and ``c_a`` non-negative.
    """

    k_a: float
    c_a: float
    I_a: float = 0.025
    k_nl: float = 0.0

    def __post_init__(self) -> None:
        _validate(self)

    def replace(self, **changes: float) -> "Absorber":
        """Return a copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Params:
    """Parameters of the towed wheel (defaults: Table 1 with e = 1) and an optional absorber.

    Every field must be a finite real number (NumPy scalars are accepted and stored as floats;
    booleans, strings and complex numbers raise :class:`TypeError` naming the field); ``I_z``, ``m``
    and ``sigma0`` must be positive and ``c_psi``, ``k_psi`` and ``a`` non-negative.

    Examples
    --------
    >>> p = Params()
    >>> round(p.C_fa, 4), p.I_t
    (10.0001, 1.5)
    >>> Params(absorber=Absorber(k_a=0.4, c_a=0.01)).n_states
    5
    """

    I_z: float = 0.5
    m: float = 1.0
    c_psi: float = 0.08
    k_psi: float = 15.0
    sigma0: float = 1.2
    e: float = 1.0
    a: float = 0.4
    B: float = -8.3823
    C: float = 1.1930
    D: float = -1.0
    E: float = -1.003
    Bt: float = 8.964
    Ct: float = 1.18
    Dt: float = 0.2
    Et: float = -1.609
    absorber: Absorber | None = None

    def __post_init__(self) -> None:
        _validate(self)
        if self.absorber is not None and not isinstance(self.absorber, Absorber):
            raise TypeError(f"Params.absorber must be an Absorber or None, got {type(self.absorber)}")

    # ----------------------------------------------------------------- derived quantities
    @property
    def I_t(self) -> float:
        """Yaw moment of inertia about the hinge, ``I_z + e**2 m``."""
        return self.I_z + self.e**2 * self.m

    @property
    def C_fa(self) -> float:
        """Cornering stiffness ``B C D`` (slope of the lateral force at zero slip)."""
        return self.B * self.C * self.D

    @property
    def t_p0(self) -> float:
        """Pneumatic trail at zero slip, ``t_p(0) = D_t``."""
        return self.Dt

    @property
    def n_states(self) -> int:
        """3 for the wheel alone (psi, psi_dot, alpha'), 5 with the absorber (+ phi, phi_dot)."""
        return 3 if self.absorber is None else 5

    @property
    def omega_1(self) -> float:
        """Natural yaw frequency of the wheel, ``sqrt(k_psi / I_t)`` (rad/s)."""
        return math.sqrt(self.k_psi / self.I_t)

    @property
    def gamma(self) -> float:
        """Frequency ratio ``omega_a / omega_1 = sqrt(k_a I_t / (I_a k_psi))`` of the absorber."""
        ab = self._need_absorber("gamma")
        return float(frequency_ratio(ab.k_a, ab.I_a, self.I_t, self.k_psi))

    @property
    def zeta_a(self) -> float:
        """Damping ratio of the absorber, ``c_a / (2 sqrt(I_a k_a))``."""
        ab = self._need_absorber("zeta_a")
        return float(damping_ratio(ab.c_a, ab.k_a, ab.I_a))

    def k_a_from_gamma(self, gamma: ArrayLike, I_a: float | None = None) -> np.ndarray:
        """Absorber stiffness giving the frequency ratio ``gamma`` (inverse of :attr:`gamma`)."""
        I_a = self.absorber.I_a if I_a is None and self.absorber is not None else I_a
        if I_a is None:
            raise ValueError("k_a_from_gamma needs I_a when the parameter set has no absorber")
        return stiffness_for_ratio(gamma, I_a, self.I_t, self.k_psi)

    # ----------------------------------------------------------------- copies and values
    def replace(self, **changes: object) -> "Params":
        """Return a copy with some fields changed; absorber fields may be given directly.

        >>> Params(absorber=Absorber(0.4, 0.01)).replace(k_nl=-0.05).absorber.k_nl
        -0.05
        """
        own = {k: v for k, v in changes.items() if k in WHEEL_NAMES or k == "absorber"}
        ab_changes = {k: v for k, v in changes.items() if k in ABSORBER_NAMES}
        unknown = set(changes) - set(own) - set(ab_changes)
        if unknown:
            raise ValueError(f"unknown parameter name(s): {sorted(unknown)}")
        if ab_changes:
            base = own.get("absorber", self.absorber)
            if base is None:
                raise ValueError(f"cannot set {sorted(ab_changes)}: the parameter set has no absorber")
            own["absorber"] = dataclasses.replace(base, **ab_changes)
        return dataclasses.replace(self, **own)

    def values(self) -> dict[str, float]:
        """All numeric parameters by name; the absorber's are included when present."""
        out = {name: float(getattr(self, name)) for name in WHEEL_NAMES}
        if self.absorber is not None:
            out.update({name: float(getattr(self.absorber, name)) for name in ABSORBER_NAMES})
        return out

    def _need_absorber(self, what: str) -> Absorber:
        if self.absorber is None:
            raise ValueError(f"{what} is defined only for a parameter set with an absorber")
        return self.absorber


WHEEL_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Params) if f.name != "absorber")
ABSORBER_NAMES: tuple[str, ...] = tuple(f.name for f in fields(Absorber))
