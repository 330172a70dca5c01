"""A wheel model: a :class:`~shimmylib.engines.system.System` with its parameters named, V among them.

:class:`WheelModel` is what every analysis of a wheel takes: the engine's system, the map ``par(p, V)``
from the wheel's :class:`~shimmylib.models.parameters.Params` and the towing speed ``V`` to the
system's parameter vector (built here and nowhere else: :func:`named_parameters` for a system whose
parameters are named after ``V`` and the fields of ``Params``), its straight-run equilibrium, the
phase space of its local integrity measure (weights, box, escape limits) and two structural facts
an analysis may use to choose an exact method:

* ``jacobian_affine_in_V``: the Jacobian at the equilibrium is affine in ``V`` (the speed multiplies
  the kinematic terms), so the stability boundaries are exact Hurwitz roots;
* ``l1_affine_in_k_nl``: ``k_nl`` enters the field linearly and only through terms of third order
  in the states (the cubic spring ``k_nl (psi - phi)**3``, times any smooth function of the states),
  so only the third-derivative tensor at the straight run depends on it, linearly, and the first
  Lyapunov coefficient is affine in ``k_nl``.

A user's model written in SymPy is one with nothing else to write: :meth:`WheelModel.from_sympy`
builds the System, reads its parameters from ``Params`` by name and finds both facts from the
expressions. The four built-in wheels are in :mod:`shimmylib.models.wheels`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..engines import checks
from ..engines.basins.space import PhaseSpace
from ..engines.system import System, from_sympy
from .parameters import ABSORBER_NAMES, WHEEL_NAMES, Params, check_params

if TYPE_CHECKING:  # imported where used: a model's process needs no SymPy
    import sympy as sp

__all__ = ["WheelModel", "named_parameters", "check_model", "check_model_argument", "PARAMETER_NAMES"]

#: The names a System's parameters may have to be read from :class:`Params` by name: ``V`` first.
PARAMETER_NAMES: tuple[str, ...] = ("V",) + WHEEL_NAMES + ABSORBER_NAMES


def named_parameters(system: System, p: Params, V: ArrayLike) -> list:
    """The parameter vector of ``system`` whose parameters are named ``V`` and fields of ``p``.

    Parameters
    ----------
    system : System
        Its ``params`` a subset of :data:`PARAMETER_NAMES` (non-dimensional, as ``Params``).
    p : Params
        The wheel (and absorber) values.
    V : float or array
        The towing speed(s), finite and positive (an array gives that entry of the vector its shape).

    Returns
    -------
    list of length ``system.k``
        ``V`` and ``p``'s values in the order of ``system.params``.

    Raises
    ------
    TypeError
        Naming ``p`` unless it is a :class:`Params`, naming ``system`` unless it is a System.
    ValueError
        As :meth:`System.par <shimmylib.engines.system.System.par>`, for a parameter ``p`` lacks.
    """
    check_params(p)
    if not isinstance(system, System):
        raise TypeError(f"system must be a System, got {type(system).__name__}")
    return system.par({"V": V, **p.values()})


@dataclass(frozen=True, eq=False)
class WheelModel:
    """A wheel model for the analyses: a System, its named parameters and its LIM phase space.

    Attributes
    ----------
    name : str
    system : System
        ``n`` states, with the NLTVA.
    par : callable
        ``par(p, V) -> list`` of ``system.k`` values (``V`` a speed or an array of speeds).
    weights : tuple of float, length n
        Weights of the LIM distance (the paper's on the wheel and absorber states), positive.
    box : tuple of float, length n
        Half-widths of the phase-space box of the LIM about the equilibrium, positive.
    exact_d3 : bool
        Whether the normal form uses the System's third-derivative tensor (False: central differences
        of its exact second-derivative tensor, for large semi-discretised models whose symbolic
        ``d3`` would take minutes to generate).
    load : callable or None
        ``load(p, x, V) -> float``: over the states ``x`` (shape ``(n, m)``) at speed ``V``, the
        largest ratio of a force to the limit beyond which the model does not apply (the rigid
        wheel: contact force over the friction limit; the model holds where it is at most 1). None:
        the model has no such limit in the study (the tyres saturate their own forces).
    limits : tuple of float, length n, or None
        The LIM runs' escape limits per state (:class:`~shimmylib.engines.basins.space.PhaseSpace`);
        None: twice the box.
    x_e : tuple of float, length n, or None
        The straight run, an equilibrium for every parameter vector; None: ``x = 0``.
    jacobian_affine_in_V : bool
        True where the Jacobian at ``x_e`` is affine in ``V`` (exact Hurwitz boundaries apply);
        False: not known.
    l1_affine_in_k_nl : bool
        True where ``k_nl`` enters the field linearly and only through terms of third order in the
        states about ``x = 0`` (the first Lyapunov coefficient is affine in ``k_nl``); False: not known.
    """

    name: str
    system: System
    par: Callable[[Params, ArrayLike], list]
    weights: tuple[float, ...]
    box: tuple[float, ...]
    exact_d3: bool = True
    load: Callable[[Params, np.ndarray, float], float] | None = None
    limits: tuple[float, ...] | None = None
    x_e: tuple[float, ...] | None = None
    jacobian_affine_in_V: bool = False
    l1_affine_in_k_nl: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"name must be a str, got {type(self.name).__name__}")
        if not isinstance(self.system, System):
            raise TypeError(f"system must be a System, got {type(self.system).__name__}")
        if not callable(self.par):
            raise TypeError(f"par must be callable par(p, V), got {type(self.par).__name__}")
        if self.load is not None and not callable(self.load):
            raise TypeError(f"load must be callable load(p, x, V) or None, got {type(self.load).__name__}")
        for flag in ("exact_d3", "jacobian_affine_in_V", "l1_affine_in_k_nl"):
            if not isinstance(getattr(self, flag), bool):
                raise TypeError(f"{flag} must be a bool, got {getattr(self, flag)!r}")
        object.__setattr__(self, "weights", self._per_state("weights", self.weights, checks.positive))
        object.__setattr__(self, "box", self._per_state("box", self.box, checks.positive))
        if self.limits is not None:
            object.__setattr__(self, "limits", self._per_state("limits", self.limits, _positive_or_inf))
        if self.x_e is not None:
            object.__setattr__(self, "x_e", self._per_state("x_e", self.x_e, checks.real))

    def _per_state(self, name: str, values: object, check: Callable[[str, object], float]) -> tuple[float, ...]:
        """``values`` as a tuple of ``n`` floats each passing ``check``; errors name ``name``."""
        try:
            out = tuple(values)  # type: ignore[call-overload]
        except TypeError:
            raise TypeError(f"{name} must be a sequence of {self.system.n} numbers, got {values!r}") from None
        if len(out) != self.system.n:
            raise ValueError(f"{name} must have one entry per state ({self.system.n}), got {len(out)}")
        return tuple(check(name, v) for v in out)

    @property
    def n(self) -> int:
        """Number of states."""
        return self.system.n

    @property
    def equilibrium(self) -> np.ndarray:
        """The straight run, shape ``(n,)``."""
        return np.zeros(self.n) if self.x_e is None else np.array(self.x_e)

    @property
    def space(self) -> PhaseSpace:
        """The phase space of the model's LIM: its weights, its box and its escape limits."""
        box = np.asarray(self.box)
        return PhaseSpace(weights=self.weights, lower=-box, upper=box,
                          limits=tuple(2 * box) if self.limits is None else self.limits)

    @classmethod
    def from_sympy(cls, name: str, states: Sequence[sp.Symbol], params: Sequence[sp.Symbol],
                   exprs: Sequence[sp.Expr], *, weights: Sequence[float], box: Sequence[float],
                   limits: Sequence[float] | None = None) -> WheelModel:
        """A user's wheel from its SymPy field, its straight run ``x = 0``.

        Parameters
        ----------
        name : str
        states : sequence of sympy.Symbol, length n
        params : sequence of sympy.Symbol
            Named ``V`` (the towing speed, required) and fields of :class:`Params` (wheel or
            absorber, :data:`PARAMETER_NAMES`), read from ``p`` by name.
        exprs : sequence of sympy.Expr, length n
            ``dx/dt``, zero at ``x = 0`` for every parameter value.
        weights, box, limits : sequences of n floats
            As the attributes (``limits`` None: twice the box).

        Returns
        -------
        WheelModel
            ``par`` is :func:`named_parameters`; ``jacobian_affine_in_V`` and ``l1_affine_in_k_nl``
            are decided from the expressions.

        Raises
        ------
        ValueError
            Naming ``params`` for a missing ``V`` or a name that is no field of ``Params``, naming
            ``exprs`` where ``x = 0`` is not an equilibrium (and as :func:`~shimmylib.engines.system.from_sympy`).
        """
        import sympy as sp

        names = [getattr(s, "name", s) for s in params]
        if "V" not in names:
            raise ValueError(f"params must include the towing speed V, got {names}")
        unknown = [s for s in names if s not in PARAMETER_NAMES]
        if unknown:
            raise ValueError(f"params must be V or fields of Params, got {unknown}")
        system = from_sympy(states, params, exprs, name=name)
        x, theta = system.symbols
        f = sp.Matrix(system.exprs)
        at_rest = {s: 0 for s in x}
        if any(sp.simplify(e.subs(at_rest)) != 0 for e in f):
            raise ValueError("exprs must vanish at x = 0 (the straight run) for every parameter value")
        by_name = dict(zip(names, theta))
        jac = f.jacobian(sp.Matrix(x)).subs(at_rest)
        V = by_name["V"]
        affine_V = all(sp.simplify(sp.diff(e, V, 2)) == 0 for e in jac)
        k_nl = by_name.get("k_nl")
        cubic = k_nl is not None and all(sp.diff(e, k_nl, 2) == 0 and _third_order(sp.diff(e, k_nl), x)
                                         for e in f)
        return cls(name, system, functools.partial(named_parameters, system), tuple(weights), tuple(box),
                   limits=None if limits is None else tuple(limits), jacobian_affine_in_V=affine_V,
                   l1_affine_in_k_nl=cubic)


def _third_order(expr: sp.Expr, x: Sequence[sp.Symbol]) -> bool:
    """Whether ``expr`` vanishes at ``x = 0`` with its first and second derivatives in ``x`` (zero included)."""
    import sympy as sp

    at_rest = {s: 0 for s in x}
    orders = [expr] + [sp.diff(expr, a) for a in x] + [sp.diff(expr, a, b) for i, a in enumerate(x) for b in x[i:]]
    return all(sp.simplify(e.subs(at_rest)) == 0 for e in orders)


def check_model(model: WheelModel, p: Params) -> None:
    """Check the arguments of an analysis of a wheel model.

    Raises
    ------
    TypeError
        Naming ``p`` unless it is a :class:`Params` with an absorber (every built-in model has the
        NLTVA), naming ``model`` as :func:`check_model_argument` does.
    """
    check_params(p, absorber=True)
    check_model_argument(model)


def check_model_argument(model: WheelModel | None, optional: bool = False) -> None:
    """Check the model argument of an analysis: a :class:`WheelModel`, or None where ``optional`` (the
    analysis then takes the paper's wheel).

    Raises
    ------
    TypeError
        Naming ``model`` otherwise.
    """
    if not (isinstance(model, WheelModel) or (optional and model is None)):
        allowed = "a WheelModel or None (the paper's wheel)" if optional else "a WheelModel"
        raise TypeError(f"model must be {allowed}, got {type(model).__name__}")


def _positive_or_inf(name: str, value: object) -> float:
    """``value`` as a positive float, ``inf`` allowed (no escape limit); errors name ``name``."""
    if isinstance(value, (int, float, np.floating)) and not isinstance(value, bool) and value == np.inf:
        return float(value)
    return checks.positive(name, value)
