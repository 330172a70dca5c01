"""A user's own wheel model for ``python -m shimmylib design`` (see examples/my_wheel.toml).

A caster of yaw inertia ``I_z`` on a yaw spring ``k_psi`` and damper ``c_psi``, whose tyre adds the
speed-dependent negative damping ``-e V exp(-V / sigma0)`` (strongest at ``V = sigma0``), with the
NLTVA on its yaw axis: four states ``psi, psi_dot, phi, phi_dot``, the straight run ``x = 0``.
Written in SymPy and built with :func:`shimmylib.engines.system.from_sympy`; the design command
needs only the :class:`~shimmylib.analyses.tyre_study.WheelModel` that ``my_wheel()`` returns.
"""

import sympy as sp

from shimmylib.analyses.tyre_study import WheelModel
from shimmylib.engines.system import from_sympy

psi, dpsi, phi, dphi = sp.symbols("psi psi_dot phi phi_dot")
V, I_z, c_psi, k_psi, e, sigma0, k_a, c_a, I_a, k_nl = sp.symbols("V I_z c_psi k_psi e sigma0 k_a c_a I_a k_nl")
torque = k_a * (psi - phi) + c_a * (dpsi - dphi) + k_nl * (psi - phi) ** 3  # the absorber's on the wheel
tyre = -e * V * sp.exp(-V / sigma0) * dpsi                                  # negative damping of the tyre
SYSTEM = from_sympy([psi, dpsi, phi, dphi], [V, I_z, c_psi, k_psi, e, sigma0, k_a, c_a, I_a, k_nl],
                    [dpsi, (-k_psi * psi - c_psi * dpsi - tyre - torque) / I_z, dphi, torque / I_a],
                    name="my caster")


def my_wheel() -> WheelModel:
    """The caster as a WheelModel: ``par(p, V)`` reads the wheel and absorber fields of ``p``."""
    def par(p, V):
        ab = p.absorber
        return [V, p.I_z, p.c_psi, p.k_psi, p.e, p.sigma0, ab.k_a, ab.c_a, ab.I_a, ab.k_nl]

    return WheelModel("my caster", SYSTEM, par, weights=(1.0, 1 / 20, 1 / 26, 1 / 466), box=(0.8, 4.0, 10.0, 10.0))
