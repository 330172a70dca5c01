"""The typed per-point records of a branch: each problem's record type, a user problem's dict read as a
record, the problem summary, the special points' records, test values and normal forms."""

from __future__ import annotations

import pickle

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines.continuation import (CycleRecord, EquilibriumProblem, EquilibriumRecord, MappingRecord,
                                            PointKind, Settings, continuation, cycles_from_hopf, equilibrium_branch)
from shimmylib.engines.continuation import records
from shimmylib.engines.system import from_sympy
from toy_models import Parabola

u, v, mu = sp.symbols("u v mu")
#: z' = (mu + i) z - z |z|^2: Hopf point at mu = 0, l1 = -2 in the normalisation of
#: :mod:`shimmylib.engines.normal_form` (its doctest), cycles of radius sqrt(mu).
NORMAL_FORM = from_sympy([u, v], [mu], [mu * u - v - u * (u**2 + v**2), u + mu * v - v * (u**2 + v**2)],
                         name="hopf_normal_form_records")


class CubeParabola(Parabola):
    """The parabola observing x^3 in a plain dict (as a user problem may)."""

    def observe(self, u, t):
        return {"cube": u[0] ** 3}

    def tests(self, record, t):
        assert record["cube"] == record.cube  # read by key, as the dict was, and by attribute
        return {PointKind.LP: float(t[self.mu_index])}


def _parabola():
    t0 = np.array([1.0, 2.0]) / np.sqrt(5.0)
    return continuation(CubeParabola(), np.array([-1.0, -1.0]), t0, Settings(ds=0.05, ds_max=0.1, max_steps=60,
                                                                           bounds=(-1.5, 0.5)))


def test_a_user_problems_dict_is_a_record_read_by_key_and_by_name():
    branch = _parabola()
    assert all(isinstance(r, MappingRecord) for r in branch.records)
    x = np.array([p[0] for p in branch.points])
    np.testing.assert_array_equal(branch.observed("cube"), x**3)
    with pytest.raises(ValueError, match=r"name: 'square' is not a field.*\['cube'\]"):
        branch.observed("square")
    fold = next(s for s in branch.special if s.kind == PointKind.LP)
    assert fold.record.cube == pytest.approx(0.0, abs=1e-18) and "cube" in fold.record
    assert pickle.loads(pickle.dumps(fold.record)).cube == fold.record.cube


def test_the_branch_describes_its_problem_and_its_points_tests():
    branch = _parabola()
    assert branch.problem.kind == f"{CubeParabola.__module__}.CubeParabola"
    assert branch.coordinates == {} and branch.parameter is None
    assert pickle.loads(pickle.dumps(branch.problem)) == branch.problem
    fold = next(s for s in branch.special if s.kind == PointKind.LP)
    assert fold.test == PointKind.LP and set(fold.tests) == {PointKind.LP, PointKind.BP}
    assert abs(fold.tests[PointKind.LP]) == pytest.approx(fold.residual, abs=1e-300)  # the zero it is
    assert abs(fold.tests[PointKind.LP]) < 1e-8


def test_an_observe_that_returns_neither_a_record_nor_a_dict_is_named():
    class Bad(CubeParabola):
        def observe(self, u, t):
            return [u[0]]

    with pytest.raises(TypeError, match="observe must return a record"):
        continuation(Bad(), np.array([-1.0, -1.0]), np.array([1.0, 2.0]) / np.sqrt(5.0), Settings(max_steps=2))


def test_a_hopf_point_of_equilibria_carries_its_lyapunov_coefficient_and_the_cycles_their_records():
    problem, branch = equilibrium_branch(NORMAL_FORM, [0.0, 0.0], [-0.2], "mu", (-0.5, 0.5))
    assert all(type(r) is EquilibriumRecord for r in branch.records)
    np.testing.assert_allclose(branch.observed("eigenvalues").real, np.repeat(branch["mu"][:, None], 2, 1), atol=1e-12)
    assert branch.problem.kind.endswith("equilibria.EquilibriumProblem") and branch.parameter == "mu"
    (hopf,) = [s for s in branch.special if s.kind == PointKind.HOPF]
    assert hopf.normal_form is not None and float(hopf.normal_form.l1) == pytest.approx(-2.0, rel=1e-10)
    assert float(hopf.normal_form.omega) == pytest.approx(1.0, rel=1e-10)
    assert abs(hopf.tests[PointKind.HOPF]) < 1e-10 and hopf.test == PointKind.HOPF
    off = EquilibriumProblem(NORMAL_FORM, [-0.2], "mu", normal_form=False)
    plain = continuation(off, off.point([0.0, 0.0]), np.array([0.0, 0.0, 1.0]), Settings(ds=0.01, ds_max=0.05,
                                                                                          bounds=(-0.5, 0.5)))
    assert [s.normal_form for s in plain.special if s.kind == PointKind.HOPF] == [None]
    orbits, cycles = cycles_from_hopf(NORMAL_FORM, problem, hopf, (-0.5, 0.3), ntst=20, max_steps=20)
    assert all(type(r) is CycleRecord for r in cycles.records)
    np.testing.assert_allclose(cycles.observed("amplitude") ** 2, cycles["mu"], rtol=1e-8, atol=1e-12)
    assert cycles.observed("stable").all()  # supercritical: l1 < 0
