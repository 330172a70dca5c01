"""Time simulation of the towed wheel (Eq. 1), Poincaré sections at psi = 0 and attractor sweeps in V.

This is the shimmy face of :mod:`shimmylib.engines.dynamics`, which holds the system-independent machinery.
The state is ``(psi, psi_dot, alpha, phi, phi_dot)`` (rad, rad/s, rad, rad, rad/s), or its first three
components without absorber; time is in seconds, the towing velocity ``V`` non-dimensional.

* :func:`shimmy_flow` is the wheel's :class:`~shimmylib.models.towed_wheel.system` as a
  :class:`~shimmylib.engines.dynamics.Flow` at ``(p, V)`` (:meth:`~shimmylib.engines.dynamics.Flow.from_system`):
  field (its Numba kernel) and exact Jacobian from the model's generated code, nothing written here.
* :func:`simulate` and :func:`poincare_section` integrate it (:func:`~shimmylib.engines.dynamics.integrate`:
  a step and wall-clock budget, a switch to an implicit method where the tyre lag makes the run stiff,
  and a :class:`~shimmylib.engines.dynamics.Status` verdict on every run).
* :func:`classify` says what the motion settles on (equilibrium, shimmy cycle, quasiperiodic
  shimmy, ...), with the amplitude ``max |psi|`` on the attractor.
* :func:`periodic_orbit` finds a shimmy cycle, stable or not, by shooting on the psi = 0 section,
  with its Floquet multipliers; :func:`cycle_branch` follows one along V by natural-parameter steps of
  shooting (a :class:`ShootingBranch`, cached). It is a simulation-based *check*, not the library's continuation engine: the cycle branches,
  their folds and their Neimark-Sacker points are computed by collocation in
  :mod:`shimmylib.analyses.limit_cycles`; :func:`neimark_sacker_velocities` only interpolates the
  shooting branch linearly between its grid velocities.
* :func:`velocity_sweep` is continuation by simulation: ``V`` is stepped along a grid and every run
  starts from the state where the previous one ended, so it follows one attractor until it vanishes
  (run it up and down to see hysteresis); its results (:class:`SweepRun`) are cached by
  :mod:`shimmylib.runtime.cache`.
* :func:`system_sweep` is the same sweep for any :class:`~shimmylib.engines.system.System` (the wheel
  models of :mod:`shimmylib.analyses.tyre_study`); :mod:`shimmylib.analyses.quasi` runs such sweeps
  around the Neimark-Sacker points of a model and decides whether the quasiperiodic motion is marginal.
* Chapter 5's torus tools: :func:`section_windows` (does a torus persist? the spread of the section
  points in consecutive windows, :class:`SectionWindows`), :func:`unstable_cycle_amplitude` (the
  amplitude of the cycle a torus surrounds, from a continuation branch) and :func:`sweep_table`
  (the sweeps' verdicts as a Markdown table, :data:`KIND_CODES`).
* Independent calls (the sweeps of several ``k_nl`` and directions, the cycle branches of several
  ``k_nl``) run in parallel through :func:`shimmylib.runtime.fanout.fan_out`; each is cached, and the
  results do not depend on how many processes run them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import find_peaks
from tqdm import tqdm

from ..engines import checks
from ..runtime.cache import cached_result
from ..engines.continuation.floquet import nontrivial
from ..engines.dynamics import (Attractor, Budget, ClassifySettings, Crossings, Flow, Kind, PeriodicOrbit, Section,
                                Status, Trajectory, check_state, classify_attractor, integrate, section_crossings,
                                shoot_periodic_orbit)
from ..engines.system import System
from ..models import towed_wheel as model
from ..models.parameters import Params, check_params, check_velocity

__all__ = ["PSI_SECTION", "PRESETS", "ALGORITHM_VERSIONS", "MAX_SAMPLES", "SweepSettings", "shimmy_flow", "simulate",
           "poincare_section",
           "classify", "SweepRun", "velocity_sweep", "periodic_orbit", "ShootingBranch", "cycle_branch", "neimark_sacker_velocities",
           "torus_velocities", "torus_amplitude", "branch_amplitude", "neighbour_cycle_ratios", "envelope",
           "system_sweep", "restarts", "KIND_CODES", "sweep_verdicts", "sweep_table", "unstable_cycle_amplitude",
           "SectionWindows", "section_windows"]

#: Versions of the cached algorithms: part of every cache key, raised when a change alters results.
ALGORITHM_VERSIONS: dict[str, int] = {"velocity_sweep": 2, "cycle_branch": 3}

#: The Poincaré section of the paper's Fig. 9: psi = 0, crossed with psi increasing.
PSI_SECTION = Section("psi", level=0.0, direction=1)

#: Most output samples :func:`simulate` allocates (``t_end / dt + 1``): 2e6 samples of 5 states are 80 MB.
MAX_SAMPLES: int = 2_000_000


@dataclass(frozen=True)
class SweepSettings:
    """Settings of one quality level.

    Attributes
    ----------
    classify : ClassifySettings
        The classifier's settings for every run.
    n_V : int
        Velocities per sweep.
    directions : tuple of str
        ``("up",)`` or ``("up", "down")``: which sweeps to run (both to see hysteresis).
    dV_cycle : float
        Velocity step of :func:`cycle_branch`.
    """

    classify: ClassifySettings
    n_V: int
    directions: tuple[str, ...] = ("up", "down")
    dV_cycle: float = 0.2


def _preset(t_transient: float, t_record: float, t_lyap: float, max_extensions: int,
            max_seconds: float) -> ClassifySettings:
    return ClassifySettings(t_transient=t_transient, t_record=t_record, t_lyap=t_lyap, t_renorm=2.0,
                            dt_sample=0.05, max_extensions=max_extensions, bound=20.0, max_seconds=max_seconds)


#: Quality presets (``"test"`` fast, ``"book"`` default, ``"paper"`` fine). Times are in seconds;
#: the shimmy cycle returns to the section about every 1.8 s. The wall-clock budget of one
#: classification (last argument) is a guard against hangs, about ten times what a run needs on a
#: loaded machine; a run that hits it is *undecided* with ``status`` BUDGET_EXCEEDED.
PRESETS: dict[str, SweepSettings] = {
    "test": SweepSettings(_preset(150.0, 250.0, 300.0, 2, 600.0), n_V=3, directions=("up",), dV_cycle=0.4),
    "book": SweepSettings(_preset(300.0, 400.0, 400.0, 3, 1200.0), n_V=10, dV_cycle=0.2),
    "paper": SweepSettings(_preset(600.0, 800.0, 1200.0, 4, 3600.0), n_V=40, dV_cycle=0.1),
}


def shimmy_flow(p: Params, V: float) -> Flow:
    """The towed wheel at velocity ``V`` as a :class:`Flow` with its exact Jacobian.

    :meth:`Flow.from_system` of :func:`shimmylib.models.towed_wheel.system` with ``par = (V, *p)``:
    ``fun(t, x)`` returns ``(n,)`` and ``jac(t, x)`` ``(n, n)``, the values of
    :func:`shimmylib.models.towed_wheel.vector_field` and :func:`shimmylib.models.towed_wheel.jacobian` at ``(x, V, p)``.
    """
    check_params(p)
    V = check_velocity(V)
    return Flow.from_system(model.system(p.n_states), [V, *model.parameter_values(p).values()])


def _state(p: Params, x0: ArrayLike) -> np.ndarray:
    check_params(p)
    return check_state(x0, p.n_states, model.STATE_NAMES[:p.n_states])


def _positive(name: str, value: float) -> float:
    """``value`` (s) as a finite positive float; :class:`TypeError` (a string, None, a bool) or
    :class:`ValueError` (not finite, not positive) naming ``name`` otherwise."""
    return checks.positive(name, value)


def _end_time(t_end: float) -> float:
    return _positive("t_end", t_end)


def _output_times(t_end: float, dt: float | None) -> np.ndarray | None:
    """``m + 1`` uniform times from 0 to ``t_end``, ``m = round(t_end / dt)`` (spacing ``t_end / m``)."""
    if dt is None:
        return None
    dt = _positive("dt", dt)
    m = round(t_end / dt)
    if m < 1:
        raise ValueError(f"dt = {dt:g} s is longer than the run t_end = {t_end:g} s; give dt <= t_end")
    if m + 1 > MAX_SAMPLES:
        raise ValueError(f"dt = {dt:g} s asks for {m + 1:.3g} samples over t_end = {t_end:g} s, more than "
                         f"MAX_SAMPLES = {MAX_SAMPLES}; give a larger dt")
    return np.linspace(0.0, t_end, m + 1)


def simulate(p: Params, V: float, x0: ArrayLike, t_end: float, *, dt: float | None = None,
             method: str = "DOP853", rtol: float = 1e-8, atol: float = 1e-10, bound: float = np.inf,
             dense_output: bool = False, budget: Budget | None = None) -> Trajectory:
    """Integrate Eq. (1) from ``x0`` at velocity ``V`` for ``0 <= t <= t_end`` (s).

    Parameters
    ----------
    p : Params
        Wheel (and absorber) parameters; ``x0`` has ``p.n_states`` components.
    V : float
        Towing velocity.
    x0 : array_like (n,)
        Initial state ``(psi, psi_dot, alpha, phi, phi_dot)`` or its first three components.
    t_end : float
        End time (s), finite.
    dt : float, optional
        Output step (s), at most ``t_end``: the samples are ``round(t_end / dt) + 1`` equally spaced
        times from 0 to ``t_end`` (no more than :data:`MAX_SAMPLES`); by default the solver's steps.
    method, rtol, atol :
        Solver settings (implicit methods get the exact Jacobian; an explicit method switches to BDF
        where the run turns stiff).
    bound : float
        Stop when ``max |x_i|`` reaches it (``status`` DIVERGED, also when ``x0`` lies outside).
    dense_output : bool
        Keep the continuous solution in ``.sol``.
    budget : Budget, optional
        Step and wall-clock limits (default :class:`~shimmylib.engines.dynamics.Budget` ()).

    Returns
    -------
    Trajectory
        ``.t`` shape ``(m,)``, ``.x`` shape ``(n, m)``; ``.status`` says how the run ended.

    Raises
    ------
    ValueError
        For a bad ``x0``, ``V``, ``t_end`` or ``dt`` (named in the message).
    """
    x0 = _state(p, x0)
    t_end = _end_time(t_end)
    return integrate(shimmy_flow(p, V), x0, (0.0, t_end), t_eval=_output_times(t_end, dt), method=method, rtol=rtol,
                     atol=atol, bound=bound, dense_output=dense_output, budget=budget)


def poincare_section(p: Params, V: float, x0: ArrayLike, t_end: float, *, t_transient: float = 0.0,
                     direction: int = 1, method: str = "DOP853", rtol: float = 1e-8,
                     atol: float = 1e-10, bound: float = np.inf, budget: Budget | None = None) -> Crossings:
    """Crossings of psi = 0 (with ``sign(psi_dot) = direction``; 0 for both) for ``t_transient < t <= t_end``.

    Returns
    -------
    Crossings
        Unpacks as ``t, P``: crossing times ``(k,)`` (s) and states ``(n, k)`` (``P[0]`` is zero to
        solver accuracy). ``.status`` is COMPLETED when the whole time span was integrated; a run that
        diverged, ran out of budget or failed (in the transient or the record) keeps the crossings
        found before it stopped and says so there.
    """
    x0 = _state(p, x0)
    t_end = _end_time(t_end)
    if not 0.0 <= t_transient < t_end:
        raise ValueError(f"need 0 <= t_transient < t_end, got t_transient={t_transient!r} and t_end={t_end!r}")
    flow = shimmy_flow(p, V)
    opts = dict(method=method, rtol=rtol, atol=atol, bound=bound, budget=budget)
    section = Section("psi", level=0.0, direction=direction)
    if t_transient > 0:
        transient = integrate(flow, x0, (0.0, t_transient), t_eval=[], **opts)
        if transient.status is not Status.COMPLETED:
            return Crossings(np.empty(0), np.empty((p.n_states, 0)), transient)
        x0 = transient.x_last
    return section_crossings(flow, x0, (t_transient, t_end), section, **opts)


def _settings(quality: str | ClassifySettings | None) -> ClassifySettings:
    if quality is None:
        return PRESETS["book"].classify
    if isinstance(quality, ClassifySettings):
        return quality
    if quality not in PRESETS:
        raise ValueError(f"quality must be one of {sorted(PRESETS)} or a ClassifySettings, got {quality!r}")
    return PRESETS[quality].classify


def classify(p: Params, V: float, x0: ArrayLike, settings: str | ClassifySettings | None = None) -> Attractor:
    """What the wheel's motion from ``x0`` at velocity ``V`` settles on.

    Parameters
    ----------
    p, V, x0 :
        As in :func:`simulate`.
    settings : str or ClassifySettings, optional
        A key of :data:`PRESETS` (default ``"book"``) or explicit settings.

    Returns
    -------
    Attractor
        ``kind`` in ``('equilibrium', 'periodic', 'quasiperiodic', 'chaotic', 'divergent',
        'undecided')``; ``amplitude`` = max ``|psi|`` (rad) on the attractor; ``period`` (s) if periodic;
        ``frequencies`` (Hz); ``reason``; evidence. The section is :data:`PSI_SECTION`.
    """
    return classify_attractor(shimmy_flow(p, V), _state(p, x0), PSI_SECTION, _settings(settings), observable="psi")


_SWEEP_FIELDS = ("amplitude", "period", "f_1", "f_2", "lyapunov")


@dataclass(frozen=True)
class SweepRun:
    """One continuation by simulation along ``V`` (:func:`velocity_sweep`, :func:`system_sweep`): what
    each run, from where the last one ended, settled on.

    Attributes
    ----------
    V : ndarray (m,)
        The velocities, in the order of the sweep.
    kind : tuple of Kind (m,)
        What each run settled on (:class:`~shimmylib.engines.dynamics.Kind`, a string enum).
    status : tuple of Status (m,)
        How each integration ended (:class:`~shimmylib.engines.dynamics.Status`: COMPLETED unless a run
        diverged, ran out of budget or failed).
    amplitude : ndarray (m,)
        Largest ``|x[observable]|`` on the attractor (max ``|psi|``, rad, for the wheels).
    period : ndarray (m,)
        Period (s), NaN unless periodic.
    f_1, f_2 : ndarray (m,)
        The attractor's first two frequencies (Hz), NaN where not defined.
    lyapunov : ndarray (m,)
        Largest Lyapunov exponent (1/s), NaN where not computed.
    x_end : ndarray (m, n)
        Each run's end state.
    """

    V: np.ndarray
    kind: tuple[Kind, ...]
    status: tuple[Status, ...]
    amplitude: np.ndarray
    period: np.ndarray
    f_1: np.ndarray
    f_2: np.ndarray
    lyapunov: np.ndarray
    x_end: np.ndarray

    def of_kind(self, kind: Kind | str) -> np.ndarray:
        """Whether each run settled on ``kind`` (a :class:`~shimmylib.engines.dynamics.Kind` or its
        value), bool array of shape ``(m,)``."""
        return np.array([k == kind for k in self.kind], dtype=bool)


def _check_velocities(V: ArrayLike) -> np.ndarray:
    V = np.asarray(V, dtype=float)
    if V.ndim != 1 or V.size == 0:
        raise ValueError("V must be a non-empty 1-D array of velocities")
    for v in V:
        check_velocity(v)
    return V


def restarts(kind: str, x_end: np.ndarray, seed_size: float) -> bool:
    """Whether a sweep's next run starts from its seed ``x0`` instead of where this run ended.

    It does when the run diverged (``kind``), its end state ``x_end`` (shape ``(n,)``) is not finite,
    or it ended closer to rest than the seed (``max |x_end| < seed_size = max |x0|``): the equilibrium
    ``x = 0`` is invariant, so a run started at rest would never leave it.
    """
    return bool(kind == "divergent" or not np.all(np.isfinite(x_end)) or float(np.max(np.abs(x_end))) < seed_size)


def _sweep(flow_at: Callable[[int], Flow], V: np.ndarray, x0: np.ndarray, s: ClassifySettings,
           t_continue: float, section: Section, observable: str, progress: bool) -> SweepRun:
    """The sweep of :func:`velocity_sweep` over the flows ``flow_at(i)`` at ``V[i]`` (any system)."""
    continued = s.replace(t_transient=t_continue)
    seed_size = float(np.max(np.abs(x0)))
    out = {name: np.full(V.size, np.nan) for name in _SWEEP_FIELDS}
    kinds, statuses, ends = [], [], np.empty((V.size, x0.size))
    x, fresh = x0, True
    for i in tqdm(range(V.size), desc="V sweep", disable=not progress, leave=False):
        att = classify_attractor(flow_at(i), x, section, s if fresh else continued, observable=observable)
        kinds.append(att.kind)
        statuses.append(att.status)
        freqs = tuple(att.frequencies) + (np.nan, np.nan)
        for name, value in zip(_SWEEP_FIELDS, (att.amplitude, att.period, freqs[0], freqs[1], att.lyapunov)):
            out[name][i] = value
        ends[i] = att.x_end
        fresh = restarts(att.kind, att.x_end, seed_size)
        x = x0 if fresh else att.x_end
    return SweepRun(V=V, kind=tuple(kinds), status=tuple(statuses), x_end=ends, **out)


def velocity_sweep(p: Params, V: ArrayLike, x0: ArrayLike, settings: str | ClassifySettings | None = None,
                   t_continue: float | None = None, progress: bool = True,
                   use_cache: bool = True) -> SweepRun:
    """Continuation by simulation: classify along ``V`` in the given order, each run from the last state.

    The first run starts from ``x0`` with the settings' transient; the following ones start where the
    previous run ended, already near an attractor, and discard only ``t_continue`` (default a third of
    the transient; a record that still contracts is extended as usual). A run that ends closer to
    rest than ``x0`` (an equilibrium, a decaying motion) or diverges hands ``x0`` to the next one
    instead: the equilibrium x = 0 is invariant, so a state at rest would never leave it.
    :func:`system_sweep` does the same for any :class:`~shimmylib.engines.system.System`.

    Returns
    -------
    SweepRun
        One entry per velocity of ``V``; ``amplitude`` is max ``|psi|`` (rad).
    """
    check_params(p)
    V = _check_velocities(V)
    x0 = _state(p, x0)
    s = _settings(settings)
    t_continue = s.t_transient / 3 if t_continue is None else float(t_continue)

    def compute() -> SweepRun:
        return _sweep(lambda i: shimmy_flow(p, V[i]), V, x0, s, t_continue, PSI_SECTION, "psi", progress)

    if not use_cache:
        return compute()
    return cached_result("velocity_sweep", {"p": p, "V": V, "x0": x0, "settings": s, "t_continue": t_continue,
                                            "version": ALGORITHM_VERSIONS["velocity_sweep"]}, compute)


def system_sweep(system: System, par: ArrayLike, V: ArrayLike, x0: ArrayLike,
                 settings: str | ClassifySettings | None = None, *, observable: str | None = None,
                 t_continue: float | None = None, progress: bool = True,
                 use_cache: bool = True) -> SweepRun:
    """:func:`velocity_sweep` for any system: continuation by simulation along ``V``.

    Parameters
    ----------
    system : System
        The model (a :class:`~shimmylib.engines.system.System`, e.g. a
        :class:`~shimmylib.models.wheel_model.WheelModel`'s ``system``).
    par : array_like (len(V), k)
        The system's parameter vector at each velocity (row ``i`` at ``V[i]``).
    V : array_like (m,)
        Velocities, in the order of the sweep.
    x0 : array_like (n,)
        First initial state (and the restart of runs that ended near rest or diverged).
    settings : str or ClassifySettings, optional
        A key of :data:`PRESETS` (default ``"book"``) or explicit settings; times in the system's unit.
    observable : str, optional
        Name of the state whose largest ``|x|`` is the amplitude (default: the system's first state);
        the section is that state crossing 0 upwards (``psi = 0`` with ``psi_dot > 0`` for the wheels).
    t_continue, progress, use_cache :
        As in :func:`velocity_sweep`; the cache key holds the system's expression key
        (:attr:`System.key`) and states, ``par``, ``V``, ``x0`` and the settings.

    Returns
    -------
    SweepRun
        As :func:`velocity_sweep` (``amplitude`` is ``max |x[observable]|``).
    """
    V = _check_velocities(V)
    par = np.asarray(par, dtype=float)
    if par.shape != (V.size, system.k):
        raise ValueError(f"par must have shape (len(V), system.k) = {(V.size, system.k)}, got {par.shape}")
    x0 = check_state(x0, system.n, system.states)
    observable = system.states[0] if observable is None else observable
    if not isinstance(observable, str):
        raise TypeError(f"observable must be a state name of {system.name} (one of {list(system.states)}), "
                        f"got {observable!r}")
    if observable not in system.states:
        raise ValueError(f"observable: {observable!r} is not a state of {system.name} (its states: {list(system.states)})")
    s = _settings(settings)
    t_continue = s.t_transient / 3 if t_continue is None else float(t_continue)
    section = Section(observable, level=0.0, direction=1)

    def compute() -> SweepRun:
        return _sweep(lambda i: Flow.from_system(system, par[i]), V, x0, s, t_continue, section, observable,
                      progress)

    if not use_cache:
        return compute()
    return cached_result("system_sweep", {"system": system.key, "states": list(system.states), "par": par,
                                          "V": V, "x0": x0, "settings": s, "t_continue": t_continue,
                                          "observable": observable}, compute)


def periodic_orbit(p: Params, V: float, x_guess: ArrayLike, *, t_min: float = 0.5, t_max: float = 20.0,
                   tol: float = 1e-9) -> PeriodicOrbit:
    """The shimmy cycle through the section psi = 0 near ``x_guess``, by Newton shooting.

    Stable and unstable cycles alike; ``t_min`` / ``t_max`` (s) bracket the return time (the cycle
    period is about 1.8 s for the tuned absorber). See
    :func:`shimmylib.engines.dynamics.shoot_periodic_orbit`; ``amplitude`` is max ``|psi|`` (rad).
    ``0 < t_min < t_max`` finite and ``tol`` in ``(0, 1e-3]`` (errors name them).
    """
    t_min, t_max = _positive("t_min", t_min), _positive("t_max", t_max)
    if not t_min < t_max:
        raise ValueError(f"t_min ({t_min!r}) must be below t_max ({t_max!r})")
    tol = checks.positive("tol", tol, maximum=1e-3)
    return shoot_periodic_orbit(shimmy_flow(p, V), _state(p, x_guess), PSI_SECTION, t_min=t_min, t_max=t_max,
                                observable="psi", tol=tol)


def _step_cycle(p: Params, V_from: float, x_from: np.ndarray, V_to: float, halvings: int) -> PeriodicOrbit | None:
    """The cycle at ``V_to`` continued from the cycle point ``x_from`` at ``V_from``; None on failure."""
    orbit = periodic_orbit(p, V_to, x_from)
    if orbit.converged:
        return orbit
    if halvings == 0:
        return None
    middle = _step_cycle(p, V_from, x_from, 0.5 * (V_from + V_to), halvings - 1)
    return None if middle is None else _step_cycle(p, 0.5 * (V_from + V_to), middle.x, V_to, halvings - 1)


@dataclass(frozen=True)
class ShootingBranch:
    """A shimmy cycle followed along ``V`` by shooting (:func:`cycle_branch`); entries after the first
    velocity where Newton failed are NaN (``converged`` False).

    Attributes
    ----------
    V : ndarray (m,)
        The velocities, in the order followed.
    converged : bool ndarray (m,)
        Whether the cycle was found there.
    amplitude : ndarray (m,)
        Max ``|psi|`` on the cycle (rad).
    period : ndarray (m,)
        Its period (s).
    mu_max : ndarray (m,)
        Largest modulus of its non-trivial Floquet multipliers.
    mu_complex : bool ndarray (m,)
        Whether that multiplier is one of a complex pair (as at a Neimark-Sacker bifurcation).
    x : ndarray (m, n)
        The cycle's point on the section psi = 0.
    """

    V: np.ndarray
    converged: np.ndarray
    amplitude: np.ndarray
    period: np.ndarray
    mu_max: np.ndarray
    mu_complex: np.ndarray
    x: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """Whether the cycle was found and is stable (``mu_max < 1``), bool array of shape ``(m,)``."""
        return self.converged & (self.mu_max < 1.0)


def cycle_branch(p: Params, V: ArrayLike, x_start: ArrayLike, progress: bool = True,
                 use_cache: bool = True) -> ShootingBranch:
    """Follow one shimmy cycle along ``V`` (in the given order) by shooting from the previous cycle.

    A simulation-based check of the collocation branches of :mod:`shimmylib.analyses.limit_cycles`
    (which carry the located folds and Neimark-Sacker points), not a second continuation method to be
    extended: natural-parameter steps, no fold can be passed, special points only by interpolation.

    ``x_start`` is any state on (or near) the cycle at ``V[0]``, e.g. the end state of a sweep run that
    settled on it; it is carried to the section psi = 0 by integration first. Stops at the first
    velocity where Newton fails; later entries are NaN.

    A step on which Newton fails is retried through its midpoint, up to four halvings.

    Returns
    -------
    ShootingBranch
        One entry per velocity of ``V``.
    """
    check_params(p)
    V = _check_velocities(V)
    x_start = _state(p, x_start)

    def compute() -> ShootingBranch:
        out = {"V": V, "converged": np.zeros(V.size, bool), "amplitude": np.full(V.size, np.nan),
               "period": np.full(V.size, np.nan), "mu_max": np.full(V.size, np.nan),
               "mu_complex": np.zeros(V.size, bool), "x": np.full((V.size, p.n_states), np.nan)}
        _, on_section = poincare_section(p, V[0], x_start, 20.0)
        x = on_section[:, 0] if on_section.shape[1] else x_start
        v_last = V[0]
        for i, v in enumerate(tqdm(V, desc="cycle branch", disable=not progress, leave=False)):
            orbit = _step_cycle(p, v_last, x, v, halvings=4)
            if orbit is None:
                break
            v_last = v
            mu = nontrivial(orbit.multipliers)
            k = int(np.argmax(np.abs(mu)))
            out["converged"][i], out["amplitude"][i], out["period"][i] = True, orbit.amplitude, orbit.period
            out["mu_max"][i], out["mu_complex"][i] = abs(mu[k]), abs(mu[k].imag) > 1e-9
            out["x"][i] = x = orbit.x
        return ShootingBranch(**out)

    if not use_cache:
        return compute()
    return cached_result("cycle_branch", {"p": p, "V": V, "x_start": x_start,
                                          "version": ALGORITHM_VERSIONS["cycle_branch"]}, compute)


def neimark_sacker_velocities(branch: ShootingBranch) -> np.ndarray:
    """Velocities where a :func:`cycle_branch` loses or regains stability through a complex pair.

    Linear interpolation of ``mu_max - 1`` between consecutive converged points whose largest
    multipliers are complex on both sides; shape ``(k,)``, in the order of the branch.
    """
    V, mu, cx, ok = branch.V, branch.mu_max, branch.mu_complex, branch.converged
    out = []
    for j in range(V.size - 1):
        if ok[j] and ok[j + 1] and cx[j] and cx[j + 1] and (mu[j] - 1.0) * (mu[j + 1] - 1.0) < 0:
            out.append(V[j] + (1.0 - mu[j]) * (V[j + 1] - V[j]) / (mu[j + 1] - mu[j]))
    return np.array(out)


# --------------------------------------------------------------------------- tori found by sweeps
def torus_velocities(runs: Sequence[SweepRun]) -> np.ndarray:
    """Sorted velocities at which any of the :func:`velocity_sweep` ``runs`` ended on a torus."""
    hits = [run.V[run.of_kind(Kind.QUASIPERIODIC)] for run in runs]
    return np.unique(np.concatenate(hits)) if hits else np.array([])


def torus_amplitude(runs: Sequence[SweepRun], V: float) -> float:
    """Largest ``max |psi|`` (rad) of the tori the sweeps found at ``V`` (NaN if none)."""
    amps = [run.amplitude[i] for run in runs
            for i in np.flatnonzero(np.isclose(run.V, V) & run.of_kind(Kind.QUASIPERIODIC))]
    return max(amps) if amps else np.nan


def branch_amplitude(branch: ShootingBranch | None, V: float) -> float:
    """``max |psi|`` of a :func:`cycle_branch` at ``V``, interpolated; NaN off its converged part."""
    if branch is None or not branch.converged.any():
        return np.nan
    Vc, Ac = branch.V[branch.converged], branch.amplitude[branch.converged]
    return float(np.interp(V, Vc, Ac)) if Vc.min() <= V <= Vc.max() else np.nan


def envelope(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The upper and lower envelope of a sampled oscillation: its local maxima and minima.

    Parameters
    ----------
    t, y : ndarray (m,)
        Sample times and values (e.g. ``psi`` of a :func:`simulate` run with ``dt``).

    Returns
    -------
    (t_max, y_max, t_min, y_min) : ndarrays
        Times and values of the interior local maxima and minima, in time order.
    """
    t, y = np.asarray(t, dtype=float), np.asarray(y, dtype=float)
    if t.ndim != 1 or t.shape != y.shape:
        raise ValueError(f"t and y must be 1-D arrays of one length, got shapes {t.shape} and {y.shape}")
    top, _ = find_peaks(y)
    bottom, _ = find_peaks(-y)
    return t[top], y[top], t[bottom], y[bottom]


def neighbour_cycle_ratios(run: SweepRun) -> list[tuple[float, float, float]]:
    """``(ratio, V_torus, V_cycle)`` for every torus of a sweep whose neighbouring grid velocity is periodic.

    ``ratio`` is the torus amplitude over that stable cycle's amplitude: the crude comparison
    available without continuation (a torus bordering a cycle on the V grid).
    """
    per = np.flatnonzero(run.of_kind(Kind.PERIODIC))
    out = []
    for i in np.flatnonzero(run.of_kind(Kind.QUASIPERIODIC)) if per.size else []:
        j = per[np.argmin(np.abs(run.V[per] - run.V[i]))]
        if abs(j - i) == 1:
            out.append((float(run.amplitude[i] / run.amplitude[j]), float(run.V[i]), float(run.V[j])))
    return out


#: Short codes of the attractor kinds in the sweep tables: P cycle, **Q** torus, E rest, U undecided,
#: C chaos, D divergence.
KIND_CODES: dict[str, str] = {"periodic": "P", "quasiperiodic": "**Q**", "equilibrium": "E", "undecided": "U",
                              "chaotic": "C", "divergent": "D"}


def sweep_verdicts(runs: Sequence[SweepRun], V: float) -> str:
    """The :data:`KIND_CODES` of what the ``runs`` (up, down, ...) ended on at ``V``: one code where they
    agree, ``"up / down"`` where they do not; ``"-"`` if no run visited ``V``."""
    codes = [KIND_CODES[run.kind[i]] for run in runs for i in np.flatnonzero(np.isclose(run.V, V))[:1]]
    if not codes:
        return "-"
    return codes[0] if len(set(codes)) == 1 else " / ".join(codes)


def sweep_table(sweeps: Mapping[float, Sequence[SweepRun]], V: ArrayLike) -> str:
    """A Markdown table: one row per velocity of ``V``, one column per ``k_nl`` of ``sweeps``, each cell the
    :func:`sweep_verdicts` of that ``k_nl``'s runs (``sweeps[k_nl]`` = its up and down sweeps)."""
    header = "| $V$ | " + " | ".join(f"$k_\\mathrm{{nl}} = {k:g}$" for k in sweeps) + " |"
    rule = "|---" * (len(sweeps) + 1) + "|"
    rows = [f"| {v:.2f} | " + " | ".join(sweep_verdicts(runs, v) for runs in sweeps.values()) + " |"
            for v in np.asarray(V, dtype=float)]
    return "\n".join([header, rule, *rows])


def unstable_cycle_amplitude(branch, V: float) -> float:
    """Amplitude of a continuation branch at ``V``, on its rising part from the Hopf point.

    ``branch`` has arrays ``V`` and ``amplitude`` (a :mod:`~shimmylib.analyses.limit_cycles` branch:
    max ``|psi|``, rad) starting at the Hopf point; the part used runs up to its first turn in ``V``
    (a fold), where the cycle the tori surround lives. Linear interpolation there; NaN for a ``V``
    off that part.
    """
    Vb, A = np.asarray(branch.V, dtype=float), np.asarray(branch.amplitude, dtype=float)
    turn = np.flatnonzero(np.diff(Vb) <= 0)
    stop = turn[0] + 1 if turn.size else Vb.size
    return float(np.interp(V, Vb[:stop], A[:stop])) if Vb[0] <= V <= Vb[stop - 1] else np.nan


@dataclass(frozen=True)
class SectionWindows:
    """Spread of one coordinate over the section points in consecutive time windows (:func:`section_windows`).

    Attributes
    ----------
    spread, mean : ndarray (n_windows,)
        ``max - min`` and mean of the coordinate over each window's section points (NaN for a window
        with fewer than three points, resp. none).
    completed : bool
        Whether every integration ran to its end.
    """

    spread: np.ndarray
    mean: np.ndarray
    completed: bool

    def limit(self) -> float:
        """The spread extrapolated to long times from its last three windows.

        Changes that shrink in a geometric ratio (a torus attracting at one rate) are summed to
        infinity (Aitken's extrapolation); otherwise the last spread.
        """
        if self.spread.size < 3 or not np.all(np.isfinite(self.spread[-3:])):
            return float(self.spread[-1]) if self.spread.size else np.nan
        d1, d2, geometric = self._last_changes()
        return float(self.spread[-1] - d2 ** 2 / (d2 - d1) if geometric else self.spread[-1])

    def _last_changes(self) -> tuple[float, float, bool]:
        """The last two changes of the spread, and whether they shrink geometrically (same sign, smaller)."""
        d1, d2 = np.diff(self.spread[-3:])
        return d1, d2, bool(d1 * d2 > 0 and abs(d2) < abs(d1))

    def torus(self, floor: float = 0.01, steady: float = 0.02) -> bool:
        """Whether the windows show a persisting torus.

        The run completed; the spread settles (its last change below ``steady`` times its value, or
        shrinking geometrically) to a :meth:`limit` above ``floor`` (the coordinate's unit); and the
        section points stay away from rest (every window's mean above half the largest).
        """
        if not self.completed or self.spread.size < 3 or not np.all(np.isfinite(self.spread)):
            return False
        _, d2, geometric = self._last_changes()
        settles = abs(d2) < steady * self.spread[-1] or geometric
        return bool(settles and self.limit() > floor and np.min(self.mean) > 0.5 * np.max(self.mean))


def section_windows(flow_at: Callable[[float], Flow], V_path: Sequence[float], x_start: ArrayLike,
                    t_settle: float, t_window: float, n_windows: int = 3, *, section: Section = PSI_SECTION,
                    coordinate: str = "psi_dot", rtol: float = 1e-7, atol: float = 1e-9) -> SectionWindows:
    """Does a torus persist? The section points' spread in consecutive windows, after a path in V.

    The run settles for ``t_settle`` at each velocity of ``V_path``, each from where the last ended
    (its last section point), and at the last velocity is recorded in ``n_windows`` consecutive
    windows of ``t_window``. A torus keeps a spread that settles to a positive limit; a motion that
    decays to rest (or to a cycle: a few repeated points) loses it.

    Parameters
    ----------
    flow_at : callable
        ``flow_at(V) -> Flow``, e.g. ``functools.partial(shimmy_flow, p)``.
    V_path : sequence of float
        Velocities, at least one; the last is where the windows are recorded.
    x_start : array_like (n,)
        Initial state (near the torus to follow, e.g. a cycle point enlarged a little).
    t_settle, t_window : float
        Settling time at each velocity and window length (the flow's time unit, s for the wheels).
    n_windows : int
        Number of windows (3 or more for :meth:`SectionWindows.limit`).
    section : Section
        Poincaré section (default psi = 0 upwards).
    coordinate : str
        Name of the state whose spread is measured (default ``"psi_dot"``).

    Returns
    -------
    SectionWindows
    """
    if len(V_path) == 0:
        raise ValueError("V_path must hold at least one velocity")
    t_settle, t_window = _positive("t_settle", t_settle), _positive("t_window", t_window)
    if not (isinstance(n_windows, (int, np.integer)) and n_windows >= 1):
        raise ValueError(f"n_windows must be a positive integer, got {n_windows!r}")
    opts = dict(rtol=rtol, atol=atol)
    x, completed = np.asarray(x_start, dtype=float), True
    for V in V_path[:-1]:
        run = section_crossings(flow_at(V), x, (0.0, t_settle), section, **opts)
        completed &= run.status is Status.COMPLETED and run.P.shape[1] > 0
        x = run.P[:, -1] if run.P.shape[1] else run.trajectory.x_last
    flow = flow_at(V_path[-1])
    k = flow.state_index(coordinate, "coordinate")
    settle = integrate(flow, x, (0.0, t_settle), t_eval=[], **opts)
    completed &= settle.status is Status.COMPLETED
    record = section_crossings(flow, settle.x_last, (t_settle, t_settle + n_windows * t_window), section, **opts)
    completed &= record.status is Status.COMPLETED
    t, P = record
    windows = [(t > t_settle + j * t_window) & (t <= t_settle + (j + 1) * t_window) for j in range(n_windows)]
    c = P[k] if P.shape[1] else np.zeros(0)
    spread = np.array([np.ptp(c[w]) if w.sum() > 2 else np.nan for w in windows])
    mean = np.array([c[w].mean() if w.any() else np.nan for w in windows])
    return SectionWindows(spread, mean, bool(completed))
