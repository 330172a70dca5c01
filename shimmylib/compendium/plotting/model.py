"""The model page: a top-view sketch of the towed wheel with its absorber, drawn from the parameters."""

from __future__ import annotations

import numpy as np
from matplotlib import patches

from ...models.parameters import Params, check_params
from . import COLORS, figure

__all__ = ["wheel_sketch"]


def _rotate(points: np.ndarray, angle: float) -> np.ndarray:
    """Rotate ``points`` (shape ``(m, 2)``) about the origin by ``angle`` (rad, counter-clockwise)."""
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, s], [-s, c]])


def _dimension(ax, start, end, text: str, offset: np.ndarray) -> None:
    """A dimension line with arrows at both ends, drawn ``offset`` away from the measured segment."""
    a, b = np.asarray(start) + offset, np.asarray(end) + offset
    ax.annotate("", a, b, arrowprops=dict(arrowstyle="<->", lw=0.9, color="0.25"))
    ax.text(*(0.5 * (a + b) + 0.35 * offset / np.linalg.norm(offset)), text, ha="center", va="center")


def wheel_sketch(p: Params, psi: float = 0.3, phi: float = 0.12):
    """Top view of the towed wheel of Eq. (1) at yaw angle ``psi`` and absorber angle ``phi`` (rad).

    Lengths are the model's (units of the unloaded tyre radius): the wheel centre trails the swivel
    axis by the mechanical trail ``e``; the contact patch has half-length ``a``; the wheel is drawn
    with radius 1. The absorber is a disc on the swivel axis, tied to the trailing arm by ``k_a``,
    ``c_a`` (and the cubic ``k_nl``); the arm is tied to the towing frame by ``k_psi``, ``c_psi``.
    The towing velocity ``V`` points up the page.

    Returns
    -------
    (Figure, Axes)
    """
    check_params(p)
    fig, ax = figure(width=6.8, height=5.2)
    ax.set_aspect("equal")
    ax.axis("off")
    e, a = p.e, p.a
    # towing frame: the swivel axis moves up at speed V along the dash-dotted path
    ax.plot([0, 0], [-e - 1.6, 1.3], ls="-.", lw=0.8, color="0.5")
    ax.annotate("", (0, 1.25), (0, 0.55), arrowprops=dict(arrowstyle="-|>", lw=1.6, color="black"))
    ax.text(0.12, 1.0, r"$V$", fontsize=13)
    # trailing arm and wheel, yawed by psi about the swivel axis
    centre = _rotate(np.array([[0.0, -e]]), psi)[0]
    ax.plot([0, centre[0]], [0, centre[1]], lw=3, color="0.2", solid_capstyle="round")
    wheel = _rotate(np.array([[-0.18, -e - 1], [0.18, -e - 1], [0.18, -e + 1], [-0.18, -e + 1]]), psi)
    ax.add_patch(patches.Polygon(wheel, closed=True, fc="0.85", ec="black", lw=1.2))
    patch = _rotate(np.array([[0.0, -e - a], [0.0, -e + a]]), psi)
    ax.plot(*patch.T, lw=5, color=COLORS["analytic"], solid_capstyle="butt", label=r"contact patch, length $2a$")
    heading = _rotate(np.array([[0.0, -e - 1.4], [0.0, -e + 1.4]]), psi)
    ax.plot(*heading.T, ls=":", lw=0.8, color="0.3")
    ax.annotate("", _rotate(np.array([[0, -e - 1.35]]), psi)[0], (0, -e - 1.35),
                arrowprops=dict(arrowstyle="-", connectionstyle="arc3,rad=-0.25", lw=0.9))
    ax.text(0.5 * _rotate(np.array([[0, -e - 1.35]]), psi)[0][0] - 0.05, -e - 1.6, r"$\psi$", fontsize=12)
    # absorber disc on the swivel axis, with its own angle phi
    ax.add_patch(patches.Circle((0, 0), 0.32, fc=COLORS["stable"], ec="black", lw=1.2))
    mark = _rotate(np.array([[0.0, 0.0], [0.0, 0.32]]), phi)
    ax.plot(*mark.T, lw=1.4, color=COLORS["optimum"])
    ax.text(0.38, 0.22, r"NLTVA: $I_a$; $k_a,\ c_a,\ k_\mathrm{nl}$ to the arm", fontsize=10)
    ax.text(0.38, -0.2, r"suspension: $k_\psi,\ c_\psi$ to the towing frame", fontsize=10)
    ax.plot(0, 0, "o", ms=4, color="black")
    _dimension(ax, (0, 0), centre, r"$e$", _rotate(np.array([[-0.55, 0.0]]), psi)[0])
    ax.text(centre[0] + 0.3, centre[1] - 0.05, r"$F_y,\ M_z$ at the patch; $\alpha'$ its deformation angle",
            fontsize=10)
    ax.legend(loc="lower right")
    ax.set_xlim(-1.6, 3.4)
    ax.set_ylim(-e - 1.9, 1.4)
    return fig, ax
