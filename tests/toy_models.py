"""Toy models with known answers: tori for the quasiperiodicity tests (ModelLike: ``name``, ``system``,
``par``), and a continuation problem with the required members only."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import sympy as sp

from shimmylib.engines.continuation import PointKind
from shimmylib.engines.system import from_sympy


class Parabola:
    """G(x, mu) = x^2 + mu: the branch x = +-sqrt(-mu), a fold at (0, 0). The required members only."""

    weights = np.ones(2)
    mu_index = 1

    def residual(self, u):
        return np.array([u[0] ** 2 + u[1]])

    def jacobian(self, u):
        return np.array([[2.0 * u[0], 1.0]])

    def accept(self, u, t):
        return None

    def observe(self, u, t):
        return {}

    def tests(self, obs, t):
        return {PointKind.LP: float(t[self.mu_index])}


@dataclass(frozen=True)
class TwoFrequencies:
    """A unit psi cycle and a second oscillator ``(u, v)`` of radius ``r`` with ``r' = r (g(V) - r^2)``.

    ``g = V - 2`` (a torus for every V > 2), or with ``V_end`` set ``g = rate (V - 2)(V_end - V)``: the
    torus exists exactly for ``2 < V < V_end``, with ``r^2 = g``. ``coupling`` forces ``u`` by
    ``coupling * psi``, so that the second oscillation does not die out to exactly zero where the torus
    is absent (it then regrows at once where the torus exists), at the price of moving the torus' ends
    by a small amount.
    """

    V_end: float | None = None
    rate: float = 40.0
    coupling: float = 0.0
    name: str = "two frequencies"

    @cached_property
    def system(self):  # built once per model (quasi_study and each of its sweeps ask for it)
        psi, w, u, v, V = sp.symbols("psi psi_dot u v V")
        r1, r2, om = psi ** 2 + w ** 2, u ** 2 + v ** 2, sp.sqrt(2)
        g = V - 2 if self.V_end is None else sp.Float(self.rate) * (V - 2) * (sp.Float(self.V_end) - V)
        c = sp.Float(self.coupling)
        name = "two_frequencies" if self.V_end is None else f"two_frequencies_{self.V_end:g}_{self.rate:g}_{self.coupling:g}"
        return from_sympy([psi, w, u, v], [V], [(1 - r1) * psi - w, psi + (1 - r1) * w,
                                               (g - r2) * u - om * v + c * psi, om * u + (g - r2) * v], name=name)

    def par(self, p, V):
        return [V]
