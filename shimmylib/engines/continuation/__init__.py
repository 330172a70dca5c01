"""A general continuation engine: equilibria and periodic orbits of any ODE ``dx/dt = f(x, par)``.

Nothing here knows about shimmy; :mod:`shimmylib.analyses.limit_cycles` applies it to the towed wheel.
The modules follow the objects of numerical bifurcation analysis:

* :mod:`.field` -- the :class:`Field` protocol the engine consumes (a
  :class:`~shimmylib.engines.system.System` is passed unchanged) and :class:`VectorField`, a
  hand-written implementation;
* :mod:`.problem` -- the continuation problem as protocols: the required members and the optional
  capabilities (:class:`ContinuationProblem`; a new problem type implements them);
* :mod:`.arclength` -- pseudo-arclength predictor-corrector, step control, :class:`StopReason`;
* :mod:`~.continuation.records` -- the typed per-point records each problem's ``observe`` returns
  (:class:`CycleRecord`, :class:`EquilibriumRecord`, ...), kept on the branch and its special points;
* :mod:`.equilibria` -- branches of equilibria (LP, Hopf, BP), fold and Hopf curves in two parameters
  (cusp and Bogdanov-Takens points);
* :mod:`.collocation` -- orthogonal collocation of periodic orbits, exact Jacobian blocks, mesh
  adaptation;
* :mod:`.condensation` -- linear solves with the collocation matrix by condensation of each mesh
  interval and an almost block diagonal elimination (:class:`CondensedLU`), in the compiled kernels
  of :mod:`.kernels`;
* :mod:`.corrector` -- Newton's method on the bordered system and the tangent, which
  :mod:`.arclength` and :mod:`.events` share;
* :mod:`.floquet` -- monodromy matrices by condensation of the collocation blocks, and multipliers
  (those of the variational equations are :mod:`shimmylib.engines.dynamics`'s);
* :mod:`.events` -- test functions, :class:`PointKind`, user events (:class:`UserEvent`), location
  by bracketing;
* :mod:`.switching` -- branch switching at a branch point (:func:`switch_direction`, from the
  algebraic branching equation);
* :mod:`.restart` -- a branch read at a parameter value (:func:`point_at`) and a continuation
  restarted from a stored point (:func:`restart`);
* :mod:`.periodic` -- branches of periodic orbits (start from an approximate orbit or a Hopf point);
* :mod:`.branches` -- equilibrium branches and cycles from a Hopf point in one call;
* :mod:`.hopf_curve_events` -- generalised Hopf, zero-Hopf and double Hopf points on Hopf curves;
* :mod:`.codim2` -- curves of folds of cycles, period doublings and Neimark-Sacker points in two
  parameters;
* :mod:`.torus_curve` -- curves of Neimark-Sacker points by a minimally augmented system.

Parameters and states are named in every call (``free="mu"``, ``free=("a", "b")``, ``nu="b"``,
``component="x"``, ``rotations={"theta": 2 * np.pi}``; a position raises :class:`TypeError`, an
unknown name :class:`ValueError`, both naming the argument), and results are read by the same
names: ``branch["mu"]`` (every point), ``point["mu"]`` (a special point), ``switch["mu"]``;
``problem.parameter`` names the one :class:`Settings` bounds apply to (``free[1]`` on a curve).

To continue a new system, build it with :func:`shimmylib.engines.system.from_sympy` and call
:func:`equilibrium_branch` and :func:`cycles_from_hopf` (:mod:`.branches`); for finer control make a
:class:`Collocation`, wrap it in a :class:`PeriodicOrbitProblem`, and call :func:`start_from_samples`
(e.g. on :func:`hopf_guess`) and :func:`continue_orbits`. Every branch carries a :class:`StopReason`;
only bad input raises.
"""

from .arclength import Branch, ConvergenceWarning, ProblemSummary, Settings, StopReason, continuation, correct_at
from .branches import cycles_from_hopf, equilibrium_branch
from .codim2 import FoldCurveProblem, NSCurveProblem
from .codim2 import PDCurveProblem
from .collocation import Collocation, CondensedLU
from .corrector import SolveFailure, correct, tangent
from .equilibria import EquilibriumProblem, FoldCurve, HopfCurve
from .events import PointKind, SpecialPoint, UserEvent
from .field import Field, VectorField
from .floquet import is_stable, monodromy_collocation, multipliers, nontrivial
from .problem import ContinuationProblem, check_problem
from .records import (CycleCurveRecord, CycleRecord, EquilibriumRecord, FoldRecord, HopfCurveRecord, MappingRecord,
                      NSCurveRecord, TorusCurveRecord)
from .periodic import (PeriodicOrbitProblem, continue_orbits, double_period, hopf_guess,
                       start_from_samples)
from .restart import point_at, restart
from .switching import BranchSwitch, SwitchStatus, switch_direction
from .torus_curve import TorusCurveProblem

__all__ = ["Branch", "Collocation", "CondensedLU", "ContinuationProblem", "ConvergenceWarning", "EquilibriumProblem", "Field", "FoldCurve",
           "FoldCurveProblem", "HopfCurve", "NSCurveProblem", "PeriodicOrbitProblem", "PointKind",
           "Settings", "SolveFailure", "SpecialPoint", "StopReason", "VectorField", "continuation",
           "check_problem", "continue_orbits", "correct", "correct_at", "cycles_from_hopf", "double_period", "equilibrium_branch", "hopf_guess", "is_stable",
           "monodromy_collocation", "multipliers", "nontrivial", "start_from_samples",
           "switch_direction", "tangent", "BranchSwitch", "point_at", "restart", "SwitchStatus", "UserEvent",
           "PDCurveProblem", "TorusCurveProblem", "ProblemSummary", "CycleCurveRecord", "CycleRecord",
           "EquilibriumRecord", "FoldRecord", "HopfCurveRecord", "MappingRecord", "NSCurveRecord", "TorusCurveRecord"]
