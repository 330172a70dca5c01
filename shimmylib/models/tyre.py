"""Tyre model: Pacejka's Magic Formula (Eq. 2) and the slip-dependent relaxation length.

Every function takes the tyre deformation angle ``alpha`` (alpha' of the paper, in rad) as a float or
an array of any shape and returns the same shape. The optional argument ``xp`` is the namespace that
supplies ``sin``, ``cos``, ``arctan`` and ``exp``: NumPy by default, :data:`SYMBOLIC` to build SymPy
expressions, so that the symbolic model (and with it every exact derivative) is built from this one
implementation.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .parameters import Params

__all__ = ["SYMBOLIC", "lateral_force", "pneumatic_trail", "aligning_moment", "relaxation_length"]


class _Symbolic:
    """SymPy's ``sin``, ``cos``, ``atan`` and ``exp`` under NumPy's names (SymPy imported on first use)."""

    def __getattr__(self, name: str) -> Any:
        import sympy as sp

        functions = {"sin": sp.sin, "cos": sp.cos, "arctan": sp.atan, "exp": sp.exp}
        if name not in functions:
            raise AttributeError(f"SYMBOLIC has no function {name!r}; it has {sorted(functions)}")
        return functions[name]


#: SymPy functions under NumPy's names, for building the model symbolically.
SYMBOLIC = _Symbolic()


def _magic(alpha: Any, B: Any, C: Any, E: Any, xp: Any) -> Any:
    """The Magic Formula's inner angle ``C atan((1 - E) B alpha + E atan(B alpha))``."""
    return C * xp.arctan((1 - E) * B * alpha + E * xp.arctan(B * alpha))


def lateral_force(alpha: Any, p: Params | dict, xp: Any = np) -> Any:
    """Lateral tyre force ``F_y = D sin(C atan((1 - E) B alpha + E atan(B alpha)))``.

    ``p`` is a :class:`Params` or a mapping with keys ``B, C, D, E``. Units: nominal tyre load.
    Its slope at ``alpha = 0`` is the cornering stiffness ``C_fa = B C D``.
    """
    g = _get(p)
    return g("D") * xp.sin(_magic(alpha, g("B"), g("C"), g("E"), xp))


def pneumatic_trail(alpha: Any, p: Params | dict, xp: Any = np) -> Any:
    """Pneumatic trail ``t_p = D_t cos(C_t atan((1 - E_t) B_t alpha + E_t atan(B_t alpha)))``."""
    g = _get(p)
    return g("Dt") * xp.cos(_magic(alpha, g("Bt"), g("Ct"), g("Et"), xp))


def aligning_moment(alpha: Any, p: Params | dict, xp: Any = np) -> Any:
    """Self-aligning moment ``M_z = -t_p F_y`` (units: tyre load times tyre radius)."""
    return -pneumatic_trail(alpha, p, xp) * lateral_force(alpha, p, xp)


def relaxation_length(alpha: Any, p: Params | dict, xp: Any = np) -> Any:
    """Relaxation length ``sigma = sigma0 exp(-alpha**2)`` (units: tyre radius)."""
    return _get(p)("sigma0") * xp.exp(-alpha**2)


def _get(p: Params | Mapping):
    """``name -> value`` of ``p``; :class:`TypeError` naming ``p`` unless it is a Params or a mapping."""
    if isinstance(p, Params):
        return lambda name: getattr(p, name)
    if not isinstance(p, Mapping):
        raise TypeError(f"p must be a Params or a mapping of the Magic Formula's coefficients, got {type(p).__name__}")

    def get(name: str) -> Any:
        if name not in p:
            raise ValueError(f"p has no Magic Formula coefficient {name!r}")
        return p[name]

    return get
