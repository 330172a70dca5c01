"""Per-point records of a branch: what each problem's ``observe`` returns, as frozen dataclasses.

Every accepted point of a branch (:attr:`.arclength.Branch.records`) and every special point
(:attr:`.events.SpecialPoint.record`) carries the record its problem made there, once per point:

* :class:`EquilibriumRecord` (``eigenvalues``): :class:`.equilibria.EquilibriumProblem`;
* :class:`FoldRecord` (and ``bt``, ``cusp``): :class:`.equilibria.FoldCurve`;
* :class:`HopfCurveRecord` (and ``remaining``, ``kappa``, ``omega``, ``l1``, ``omega_2``,
  ``lambda_0``): :class:`.equilibria.HopfCurve`;
* :class:`CycleCurveRecord` (``multipliers``, ``amplitude``, ``period``):
  :class:`.codim2.FoldCurveProblem` and :class:`.codim2.PDCurveProblem`;
* :class:`CycleRecord` (and ``deviation``, ``stable``, ``size``): :class:`.periodic.PeriodicOrbitProblem`;
* :class:`NSCurveRecord` (and the corrected ``orbit``): :class:`.codim2.NSCurveProblem`;
* :class:`TorusCurveRecord` (and ``kappa``): :class:`.torus_curve.TorusCurveProblem`;
* :class:`MappingRecord` (a user problem's own names): a user problem whose ``observe`` returns a
  dict (:func:`as_record`).

A record is read by attribute (``record.period``), a branch's column by name
(:meth:`.arclength.Branch.observed`). Records are frozen dataclasses of arrays and scalars, so the
result cache stores them as they are (:mod:`shimmylib.runtime.records`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

__all__ = ["EquilibriumRecord", "FoldRecord", "HopfCurveRecord", "CycleRecord", "CycleCurveRecord",
           "NSCurveRecord", "TorusCurveRecord", "MappingRecord", "as_record", "names"]


@dataclass(frozen=True, eq=False)
class EquilibriumRecord:
    """An equilibrium's spectrum.

    Attributes
    ----------
    eigenvalues : ndarray, complex, shape (n,)
        Eigenvalues of the Jacobian ``f_x`` there (in the order :func:`numpy.linalg.eigvals` gives).
    """

    eigenvalues: np.ndarray


@dataclass(frozen=True, eq=False)
class FoldRecord(EquilibriumRecord):
    """A point of a curve of folds of equilibria: the spectrum and the two test functions.

    Attributes
    ----------
    bt : float
        ``<w, v>`` of the left and right null vectors of ``f_x`` (unit ``v``): zero at a
        Bogdanov-Takens point.
    cusp : float
        ``<w, f_xx(v, v)>``, the quadratic normal-form coefficient: zero at a cusp.
    """

    bt: float
    cusp: float


@dataclass(frozen=True, eq=False)
class HopfCurveRecord(EquilibriumRecord):
    """A point of a curve of Hopf points of equilibria (:func:`.hopf_curve_events.hopf_curve_record`).

    Attributes
    ----------
    remaining : ndarray, complex, shape (n - 2,)
        The eigenvalues without the critical pair.
    kappa : float
        ``omega^2`` of the critical pair (negative on a neutral-saddle curve).
    omega : float
        The critical frequency (rad per unit time); nan for ``kappa <= 0``.
    l1 : float
        First Lyapunov coefficient; nan without the field's third derivatives, for ``kappa <= 0``
        or exactly at a pole of ``l1``.
    omega_2 : float
        The second frequency at a double Hopf point: the positive imaginary part of the remaining
        pair nearest the imaginary axis (nan if none).
    lambda_0 : float
        The real remaining eigenvalue nearest 0 (nan if none).
    """

    remaining: np.ndarray
    kappa: float
    omega: float
    l1: float
    omega_2: float
    lambda_0: float


@dataclass(frozen=True, eq=False)
class CycleCurveRecord:
    """A periodic orbit on a two-parameter curve of cycles.

    Attributes
    ----------
    multipliers : ndarray, complex, shape (n,)
        Floquet multipliers, by decreasing modulus.
    amplitude : float
        Maximum modulus of the problem's ``component`` over the orbit (units of that state).
    period : float
        Period (time units of the field).
    """

    multipliers: np.ndarray
    amplitude: float
    period: float


@dataclass(frozen=True, eq=False)
class CycleRecord(CycleCurveRecord):
    """A periodic orbit of a one-parameter branch (:class:`.periodic.PeriodicOrbitProblem`).

    Attributes
    ----------
    deviation : float
        Largest deviation of the ``component`` (of any state, for a callable ``component``) from
        its mean over the orbit.
    stable : bool
        All nontrivial multipliers inside the unit circle (:func:`.floquet.is_stable`).
    size : float
        The orbit's RMS size over all states (:meth:`.periodic.PeriodicOrbitProblem.size`).
    """

    deviation: float
    stable: bool
    size: float


@dataclass(frozen=True, eq=False)
class NSCurveRecord(CycleCurveRecord):
    """A point of a Neimark-Sacker curve in the parameter plane (:class:`.codim2.NSCurveProblem`).

    Attributes
    ----------
    orbit : ndarray, shape (N,)
        The corrected orbit's unknowns ``(X, T, mu)`` on the curve's mesh (the curve's own unknowns
        are the two parameters only).
    """

    orbit: np.ndarray


@dataclass(frozen=True, eq=False)
class TorusCurveRecord(CycleCurveRecord):
    """A point of a torus curve (:class:`.torus_curve.TorusCurveProblem`).

    Attributes
    ----------
    kappa : float
        ``cos theta`` of the critical multipliers ``exp(+- i theta)``.
    """

    kappa: float


@dataclass(frozen=True, eq=False)
class MappingRecord:
    """A user problem's observation given as a dict, read by attribute or by key (``record.x``,
    ``record["x"]``).

    Attributes
    ----------
    values : mapping of str to object
        The problem's names and values (a copy of what its ``observe`` returned).
    """

    values: Mapping[str, Any]

    def __getattr__(self, name: str) -> Any:
        values = object.__getattribute__(self, "values")
        if name in values:
            return values[name]
        raise AttributeError(f"the record has no {name!r} (it has {sorted(values)})")

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def __contains__(self, name: object) -> bool:
        return name in self.values


def as_record(observation: Any) -> Any:
    """A problem's ``observe`` result as a record: a dataclass instance unchanged, a dict wrapped
    into a :class:`MappingRecord`; :class:`TypeError` naming ``observe`` for anything else."""
    if dataclasses.is_dataclass(observation) and not isinstance(observation, type):
        return observation
    if isinstance(observation, Mapping):
        return MappingRecord(dict(observation))
    raise TypeError(f"observe must return a record (a dataclass instance) or a dict, got "
                    f"{type(observation).__name__}")


def names(record: Any) -> list[str]:
    """The names a record holds (its fields, or a :class:`MappingRecord`'s keys)."""
    if isinstance(record, MappingRecord):
        return sorted(record.values)
    return [f.name for f in dataclasses.fields(record)]
