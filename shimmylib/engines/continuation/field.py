"""What the continuation engine needs from a dynamical system: the :class:`Field` protocol.

:class:`shimmylib.engines.system.System` (built by :func:`~shimmylib.engines.system.from_sympy`)
satisfies it and is passed unchanged; :class:`VectorField` is a hand-written implementation of the same
protocol for small test systems whose derivatives are typed directly.

Conventions: ``x`` has shape ``(n, K)`` (``K`` points evaluated at once), ``par`` is the full parameter
vector (1-D array, in the order of the field's ``params``). Every engine call names parameters and
states (``free="mu"``, ``component="x"``), and so does the protocol: a derivative is asked for by the
parameter's name (``dpar(x, par, "mu")``). Positions are the engines' own business: a problem
resolves each name it is given to its position once, when it is built (:func:`parameter_position`,
:func:`state_position`, which raise naming the argument), to read and write ``par`` and ``x``, and
never hands a position to the field.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Protocol, runtime_checkable

import numpy as np

from .. import checks

__all__ = ["Field", "VectorField", "parameter_position", "second_derivatives", "state_position"]

Array = np.ndarray


@runtime_checkable
class Field(Protocol):
    """An autonomous vector field ``dx/dt = f(x, par)`` with exact derivatives, evaluated in batches.

    Required: ``n``, ``states`` and ``params`` (the names, in the order of ``x`` and ``par``), ``f``,
    ``jac``, ``dpar``. The two-parameter problems (curves of folds and Hopf
    points of equilibria, folds of cycles) also need ``hess(x, par) -> (n, n, n, K)`` and
    ``jac_dpar(x, par, name) -> (n, n, K)``; :func:`second_derivatives` returns them or says which is
    missing. Collocation uses ``f_jac(x, par) -> (f, jac)`` where a field has it (both in one call). Parameters are always given to the field by name (one of ``params``), never by position.
    """

    @property
    def n(self) -> int:
        """Number of states."""

    @property
    def states(self) -> tuple[str, ...]:
        """State names, in the order of ``x``."""

    @property
    def params(self) -> tuple[str, ...]:
        """Parameter names, in the order of ``par``."""

    def f(self, x: Array, par: Array) -> Array:
        """The field, shape ``(n, K)``."""

    def jac(self, x: Array, par: Array) -> Array:
        """``df_i/dx_j``, shape ``(n, n, K)``."""

    def dpar(self, x: Array, par: Array, name: str) -> Array:
        """``df_i/dpar_k`` for the parameter ``par_k`` called ``name``, shape ``(n, K)``."""


@dataclass(frozen=True)
class VectorField:
    """A hand-written :class:`Field`: the callables are given directly.

    Attributes
    ----------
    n : int
        Number of states.
    f, jac, dpar : callable
        ``f(x, par) -> (n, K)``, ``jac(x, par) -> (n, n, K)``, ``dpar(x, par, name) -> (n, K)``
        (``name`` one of ``params``: the engines ask for a derivative by the parameter's name).
    hess, jac_dpar : callable, optional
        ``hess(x, par) -> (n, n, n, K)`` (``d2 f_i / dx_j dx_k``) and
        ``jac_dpar(x, par, name) -> (n, n, K)``; needed by the two-parameter problems only.
    params : tuple of str
        Parameter names, in the order of ``par`` (engine calls choose parameters by these names).
    states : tuple of str
        State names, in the order of ``x`` (needed where a state is chosen by name).
    """

    n: int
    f: Callable[[Array, Array], Array]
    jac: Callable[[Array, Array], Array]
    dpar: Callable[[Array, Array, str], Array]
    hess: Callable[[Array, Array], Array] | None = None
    jac_dpar: Callable[[Array, Array, str], Array] | None = None
    params: tuple[str, ...] = ()
    states: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for what in ("params", "states"):
            names = tuple(getattr(self, what))
            if not all(isinstance(k, str) and k for k in names) or len(set(names)) != len(names):
                raise ValueError(f"{what} must be distinct non-empty names, got {names!r}")
            object.__setattr__(self, what, names)
        if self.states and len(self.states) != self.n:
            raise ValueError(f"states must name the {self.n} states, got {self.states!r}")


def parameter_position(field: Field, name: str, argument: str = "free") -> int:
    """Position in ``par`` of the parameter called ``name`` (one of ``field.params``).

    Raises
    ------
    TypeError
        If ``name`` is not a string (a position is not accepted), naming ``argument``.
    ValueError
        If the field has no parameter of that name, naming ``argument`` and listing the names.
    """
    return checks.named(argument, name, tuple(getattr(field, "params", ())), "parameter")


def state_position(field: Field, name: str, argument: str = "component") -> int:
    """Position in ``x`` of the state called ``name`` (one of ``field.states``); errors as
    :func:`parameter_position`."""
    return checks.named(argument, name, tuple(getattr(field, "states", ())), "state")


def second_derivatives(field: Field, what: str) -> tuple[Callable, Callable]:
    """``(field.hess, field.jac_dpar)``; :class:`TypeError` naming ``field`` if either is missing.

    ``what`` names the problem that needs them, for the message.
    """
    hess, jac_dpar = getattr(field, "hess", None), getattr(field, "jac_dpar", None)
    if not (callable(hess) and callable(jac_dpar)):
        raise TypeError(f"field: {what} needs the second derivatives hess and jac_dpar "
                        f"(a System from from_sympy has them)")
    return hess, jac_dpar
