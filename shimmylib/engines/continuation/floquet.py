"""Floquet multipliers of periodic orbits: from the collocation system and from the variational equations.

The monodromy matrix ``M`` maps a perturbation at ``tau = 0`` to its value one period later; its
eigenvalues are the Floquet multipliers. One of them is 1 (the direction along the orbit); the orbit is
asymptotically stable when every other multiplier lies inside the unit circle.

Two independent routes are offered:

* :func:`monodromy_collocation` condenses the linearised collocation equations interval by interval
  (the interior nodes are eliminated, leaving a transfer matrix ``x_{i+1} = M_i x_i`` per interval)
  and multiplies the transfer matrices: the condensation is the one the linear solves of the
  continuation use (:class:`.condensation.CondensedLU`), reused when it was made at the same orbit.
* :func:`shimmylib.engines.dynamics.variational.monodromy_variational` integrates ``Phi' = f_x(x(t)) Phi``
  together with the orbit over one period with the dynamics engine's variational propagator (it
  lives there, so that this module, which shooting uses for the multipliers, imports no dynamics).
"""

from __future__ import annotations

import numpy as np

from .collocation import Collocation

__all__ = ["fundamental_nodes", "monodromy_collocation", "multipliers", "nontrivial", "is_stable"]


def monodromy_collocation(coll: Collocation, u: np.ndarray) -> np.ndarray:
    """Monodromy matrix ``(n, n)`` of the orbit ``u`` by condensation of the collocation blocks.

    In each interval the interior nodes are eliminated from the ``ncol * n`` linearised collocation
    equations, leaving ``n`` equations ``F_i x_i + G_i x_{i+1} = 0`` in its first and last node: the
    transfer matrix is ``M_i = -G_i^{-1} F_i``, and ``M = M_{ntst-1} ... M_0``.
    """
    return coll.condensed(u).monodromy()


def fundamental_nodes(coll: Collocation, u: np.ndarray) -> np.ndarray:
    """The fundamental matrix of the linearised collocation equations at every node, ``(n_nodes, n, n)``.

    The same condensation as :func:`monodromy_collocation`, keeping the interior nodes: entry ``j``
    maps a perturbation at ``tau = 0`` to node ``j``; the last entry is the monodromy matrix. Applied
    to a Floquet eigenvector it gives the eigenfunction along the orbit. The maps of each interval
    come from :meth:`.Collocation.condensed` (the Newton or tangent factorisation at ``u`` when there
    was one).
    """
    nodes = [np.eye(coll.n)]
    for Li in coll.condensed(u).maps:  # per interval, its first node to its other nodes, (ncol, n, n)
        start = nodes[-1]
        nodes += [Lc @ start for Lc in Li]
    return np.array(nodes)


def multipliers(M: np.ndarray) -> np.ndarray:
    """Eigenvalues of the monodromy matrix, sorted by decreasing modulus; shape ``(n,)``."""
    mu = np.linalg.eigvals(M)
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def nontrivial(mu: np.ndarray) -> np.ndarray:
    """The multipliers without the one closest to 1 (the trivial multiplier of an autonomous orbit)."""
    mu = np.asarray(mu)
    return np.delete(mu, int(np.argmin(np.abs(mu - 1.0))))


def is_stable(mu: np.ndarray, tol: float = 0.0) -> bool:
    """True if every nontrivial multiplier has modulus below ``1 - tol``."""
    return bool(np.all(np.abs(nontrivial(mu)) < 1.0 - tol))
