"""The continuation problem's protocols: a minimal problem written against them runs, its optional
members are used where present, and a problem that lacks a required member is named."""

import numpy as np
import pytest

from shimmylib.engines.continuation import (ContinuationProblem, EquilibriumProblem, PeriodicOrbitProblem, PointKind,
                                            Settings, StopReason, check_problem, continuation)
from shimmylib.engines.continuation import problem as protocols
from toy_models import Parabola


class StoppingParabola(Parabola):
    """The same branch with the optional ``stop``: it ends once x passes 1/2."""

    def stop(self, u, obs):
        return (StopReason.USER_EVENT, "x passed 1/2") if u[0] > 0.5 else None


def follow(problem, **settings):
    u0 = np.array([-1.0, -1.0])  # x = -1 on the branch mu = -x^2
    t0 = np.array([1.0, 2.0]) / np.sqrt(5.0)  # towards the fold
    return continuation(problem, u0, t0, Settings(ds=0.05, ds_max=0.1, max_steps=60, **settings))


def test_a_problem_with_the_required_members_only_locates_the_fold_at_the_origin():
    problem = Parabola()
    assert isinstance(problem, ContinuationProblem)
    assert not protocols.implements(problem, protocols.StopsBranch)
    branch = follow(problem, bounds=(-1.5, 0.5))
    folds = [p for p in branch.special if p.kind == PointKind.LP]
    assert len(folds) == 1 and folds[0].located
    np.testing.assert_allclose(folds[0].u, [0.0, 0.0], atol=1e-7)
    assert branch.status is StopReason.BOUNDS  # mu leaves (-1.5, 0.5) on the far side, x = +sqrt(1.5)
    assert branch.points[-1][0] > 1.0
    assert branch.meshes == [None] * len(branch.points)  # not Discretised: no mesh stored


def test_an_optional_stop_ends_the_branch_with_its_status():
    branch = follow(StoppingParabola())
    assert branch.status is StopReason.USER_EVENT and branch.reason == "x passed 1/2"
    assert 0.5 < branch.points[-1][0] < 0.5 + 0.1 * 1.01
    assert all(u[0] <= 0.5 for u in branch.points[:-1])


class NoTests(Parabola):
    tests = None


class NoSolver:
    weights, mu_index = np.ones(2), 1

    def residual(self, u):
        return u[:1]

    def accept(self, u, t):
        return None

    def observe(self, u, t):
        return {}

    def tests(self, obs, t):
        return {}


@pytest.mark.parametrize("problem, missing", [(NoTests(), "tests"), (NoSolver(), "jacobian (or factor)")])
def test_a_problem_without_a_required_member_is_named(problem, missing):
    with pytest.raises(TypeError, match=missing.replace("(", r"\(").replace(")", r"\)")):
        check_problem(problem)
    with pytest.raises(TypeError, match="NoTests|NoSolver"):
        follow(problem)


def test_the_package_problems_implement_the_protocols_they_document():
    assert protocols.implements(PeriodicOrbitProblem.__new__(PeriodicOrbitProblem), protocols.Discretised)
    for capability in (protocols.FactorsJacobian, protocols.StopsBranch, protocols.AdaptsMesh,
                       protocols.LimitsStep, protocols.ClassifiesPoints):
        assert protocols.implements(PeriodicOrbitProblem.__new__(PeriodicOrbitProblem), capability)
    equilibrium = EquilibriumProblem.__new__(EquilibriumProblem)
    assert protocols.implements(equilibrium, protocols.HasJacobian)
    assert not protocols.implements(equilibrium, protocols.Discretised)
