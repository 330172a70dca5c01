"""The four built-in wheel models and the paper wheel's LIM phase space.

* :func:`paper_model`: the paper's wheel (Magic Formula tyre, straight-tangent relaxation), 5 states
  ``psi, psi_dot, alpha', phi, phi_dot`` (the wheel alone: the first 3), in ``SHIMMY_SPACE`` (the
  public DynIn shimmy example's weights, box and large-angle stop); its Jacobian at the straight run
  is affine in ``V`` and ``k_nl`` enters only the cubic torque ``k_nl (psi - phi)**3``.
* :func:`string_model`, :func:`brush_model`: the finite-contact string tyre tied to the Magic Formula
  and the pure brush tyre, semi-discretised in ``N`` cells (:mod:`shimmylib.models.brush_tyre`).
* :func:`rigid_model`: the rigid wheel on a lateral strut (:mod:`shimmylib.models.rigid_wheel`).

In all four ``k_nl`` enters the field linearly, through the cubic spring of the absorber (times a
function of the states in the rigid wheel's constrained equations), so the first Lyapunov coefficient
is affine in ``k_nl`` (``l1_affine_in_k_nl``; ``tests/test_model_interface.py`` checks it from
their tensors).
* :func:`model`: one of them by name (:data:`MODELS`).
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike

from ..engines.basins.space import PhaseSpace
from . import brush_tyre as bt
from . import rigid_wheel as rw
from . import towed_wheel
from .parameters import Params
from .wheel_model import WheelModel, named_parameters

__all__ = ["SHIMMY_WEIGHTS", "SHIMMY_BOX", "SHIMMY_LIMITS", "SHIMMY_SPACE", "MODELS", "model", "paper_model",
           "string_model", "brush_model", "rigid_model"]

#: Weights of the distance on (psi, psi_dot, alpha', phi, phi_dot) in the DynIn shimmy example.
SHIMMY_WEIGHTS: tuple[float, ...] = (1.0, 1 / 20, 1.0, 1 / 26, 1 / 466)
#: Phase-space box of the DynIn shimmy example, (lower, upper) (rad, rad per unit time).
SHIMMY_BOX: tuple[tuple[float, ...], tuple[float, ...]] = (
    (-math.pi / 4, -1.25 * math.pi, -math.pi / 4, -10.0, -10.0),
    (math.pi / 4, 1.25 * math.pi, math.pi / 4, 10.0, 10.0))
#: Large-angle stop of the example's ODE solver: |psi|, |alpha'| > pi/2, |phi|, |phi_dot| > 100.
SHIMMY_LIMITS: tuple[float, ...] = (math.pi / 2, math.inf, math.pi / 2, 100.0, 100.0)


#: The three together: where the wheel's LIM is measured.
SHIMMY_SPACE = PhaseSpace(weights=SHIMMY_WEIGHTS, lower=SHIMMY_BOX[0], upper=SHIMMY_BOX[1], limits=SHIMMY_LIMITS)

# the DynIn weights and box on (psi, psi_dot) and on (phi, phi_dot) (its alpha' entry is the paper tyre's)
_WHEEL = (SHIMMY_WEIGHTS[:2], SHIMMY_BOX[1][:2])
_ABS = (SHIMMY_WEIGHTS[3:], SHIMMY_BOX[1][3:])

#: The built-in models by name: paper, string (finite-contact string tyre), brush, rigid.
MODELS = ("paper", "string", "brush", "rigid")


def paper_model(absorber: bool = True) -> WheelModel:
    """The paper's wheel (Magic Formula, straight-tangent relaxation) in ``SHIMMY_SPACE``: 5 states,
    or with ``absorber=False`` the wheel alone, its first 3 (``psi, psi_dot, alpha'``)."""
    n = 5 if absorber else 3
    S = towed_wheel.system(n)
    return WheelModel("paper" if absorber else "paper without absorber", S, functools.partial(named_parameters, S),
                      SHIMMY_WEIGHTS[:n], SHIMMY_BOX[1][:n], limits=SHIMMY_LIMITS[:n], jacobian_affine_in_V=True,
                      l1_affine_in_k_nl=absorber)


# The maps of the built-in models are module-level functions (or partials of them), so that a model
# pickles (for a worker process of a LIM grid).
def _patch_parameters(tyre_of: Callable[[Params], bt.BrushTyre], p: Params, V: ArrayLike) -> list:
    return bt.parameters(p, tyre_of(p), V)


def _rigid_parameters(p: Params, V: ArrayLike) -> list:
    return rw.parameters(p, rw.RigidStrut.from_magic_formula(p), V)


def _rigid_load(p: Params, x: np.ndarray, V: float) -> float:
    return rw.friction_load(x, _rigid_parameters(p, V), rw.RigidStrut.from_magic_formula(p))


def _patch_model(name: str, N: int, tyre_of: Callable[[Params], bt.BrushTyre], leading_edge: bool,
                 scheme: str) -> WheelModel:
    S = bt.system(N, absorber=True, leading_edge=leading_edge, scheme=scheme)
    nq = S.n - 4
    # deflections q (tyre radii) weighted like the paper's alpha' times a relaxation length
    w = _WHEEL[0] + _ABS[0] + (1.0,) * nq
    b = _WHEEL[1] + _ABS[1] + (1.0,) * nq
    return WheelModel(name, S, functools.partial(_patch_parameters, tyre_of), w, b, exact_d3=False,
                      l1_affine_in_k_nl=True)


def string_model(N: int, scheme: str = "upwind2") -> WheelModel:
    """The finite-contact string tyre tied to the Magic Formula, ``N`` cells (``5 + N`` states)."""
    return _patch_model(f"string N={N}", N, bt.BrushTyre.from_magic_formula, True, scheme)


def brush_model(N: int, scheme: str = "upwind2") -> WheelModel:
    """The pure brush tyre with the paper's ``a`` and ``C_fa``, ``N`` cells (``4 + N`` states)."""
    return _patch_model(f"brush N={N}", N, bt.BrushTyre.brush, False, scheme)


def rigid_model() -> WheelModel:
    """The rigid wheel on a lateral strut ``k_y = C_fa / sigma0`` (5 states ``y, psi, psi_dot, phi, phi_dot``)."""
    w = (1.0,) + _WHEEL[0] + _ABS[0]
    b = (1.0,) + _WHEEL[1] + _ABS[1]
    return WheelModel("rigid", rw.system(True), _rigid_parameters, w, b, load=_rigid_load, l1_affine_in_k_nl=True)


def model(name: str, N: int = 10) -> WheelModel:
    """The built-in model ``name`` (one of :data:`MODELS`); ``N`` cells for the finite-contact tyres."""
    if not isinstance(name, str) or name not in MODELS:
        raise ValueError(f"model name must be one of {MODELS}, got {name!r}")
    return {"paper": paper_model, "rigid": rigid_model}[name]() if name in ("paper", "rigid") else \
        (string_model if name == "string" else brush_model)(N)
