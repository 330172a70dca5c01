"""shimmylib: towed-wheel shimmy with a nonlinear tuned vibration absorber (NLTVA).

Five layers, imports pointing down only (``tests/test_layers.py``):

* :mod:`shimmylib.engines` -- generic numerics for any ODE written in SymPy: the system interface,
  continuation (collocation, Floquet, events, codim-2 curves), dynamics (flows, sections, attractors),
  basins (batched integration, local integrity measure), normal forms. Knows no wheel.
* :mod:`shimmylib.runtime` -- services the analyses use: the result cache, the executors, one fan-out.
* :mod:`shimmylib.models` -- the physics: Table 1 parameters, tyres, the towed wheel with its absorber.
* :mod:`shimmylib.analyses` -- the paper's questions asked of a model: stability, Hopf criticality,
  tuning, cycle branches, simulation, integrity.
* :mod:`shimmylib.compendium` -- the machinery of the book (claims, reproduction page, sweeps,
  notebook runner, plotting); no analysis imports it.
"""

from .models.parameters import Absorber, Params

__all__ = ["Absorber", "Params"]
__version__ = "0.1.0"
