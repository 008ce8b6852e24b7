"""Closed-loop simulation of the wing under a TP controller and observer, and response metrics."""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _tpkit
from .exceptions import DomainError, InvalidInputError, ShapeError, SimulationError
from .options import Integrator, LmiStatus, Observed, Scheduling, SignModel, SimStatus, WeightUpdate

SignalMetrics = _tpkit.SignalMetrics

_WING_C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]])
"""The wing's measured outputs h and alpha (the C of ``tpkit::sim::AeroelasticWing``)."""


@dataclass
class ClosedLoopResponse:
    """A closed-loop time response (python-control's names).

    ``success`` is False for a run that stopped early, whose trajectory is kept up to the stop.

    Attributes
    ----------
    time : numpy.ndarray, shape (k,)
        Time points, s.
    states, estimates : numpy.ndarray, shape (k, n)
        Plant states and observer estimates.
    inputs : numpy.ndarray, shape (k, m)
        Control inputs.
    outputs : numpy.ndarray, shape (k, q)
        Measured outputs.
    params : numpy.ndarray, shape (k, N)
        The scheduling parameters (empty when not recorded).
    weights : numpy.ndarray, shape (k, R)
        The vertex weights (empty when not recorded).
    status : SimStatus
        How the run ended.
    stopped_at : float or None
        When it stopped early.
    reason : str or None
        Why it diverged.
    time_outside_domain : float
        Time the scheduling parameters spent outside Omega (weights saturated), s.
    """

    time: np.ndarray
    states: np.ndarray
    estimates: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    params: np.ndarray
    weights: np.ndarray
    status: SimStatus
    stopped_at: Optional[float]
    reason: Optional[str]
    time_outside_domain: float

    @classmethod
    def _of(cls, r) -> "ClosedLoopResponse":
        return cls(time=r.time, states=r.states, estimates=r.estimates, inputs=r.inputs, outputs=r.outputs,
                   params=r.params, weights=r.weights, status=SimStatus(r.status), stopped_at=r.stopped_at, reason=r.reason,
                   time_outside_domain=r.time_outside_domain)

    @property
    def success(self) -> bool:
        """Whether the run reached the horizon."""
        return self.status is SimStatus.COMPLETED

    @property
    def message(self) -> str:
        """One line on how the run ended."""
        if self.success:
            return f"completed at t = {self.time[-1]:g} s"
        return f"{self.status.value} at t = {self.stopped_at:g} s" + (f": {self.reason}" if self.reason else "")

    def to_control(self):
        """The response as a python-control ``TimeResponseData`` (states, inputs, outputs).

        Returns
        -------
        control.TimeResponseData

        Raises
        ------
        ImportError
            With an install hint when python-control is not installed.
        """
        from .interop import python_control

        return python_control("to_control").TimeResponseData(self.time, self.outputs.T, self.states.T, self.inputs.T, title=self.message)

    def ensure_completed(self) -> "ClosedLoopResponse":
        """This response, or :class:`SimulationError` when the run stopped early.

        Raises
        ------
        SimulationError
            When ``status`` is not ``COMPLETED``.
        """
        if not self.success:
            raise SimulationError(f"simulation {self.status.value.lower()} at t = {self.stopped_at}: {self.reason or ''}".rstrip(": "))
        return self

    def plot(self, **kwargs):
        """States, estimates and input against time (the paper's Fig. 4); see :func:`tpkit.plot.response`."""
        from .plot import response

        return response(self, **kwargs)


Plant = _tpkit.Plant


def wing_plant(speed: float = 20.0, *, model=None, set: str | None = None, params: dict | None = None,
               plant_sign: SignModel = "smooth") -> Plant:
    """The aeroelastic wing at a free-stream speed, as a plant for :func:`simulate`.

    Parameters
    ----------
    speed : float
        U, m/s.
    model : TPModel, optional
        A TP model made from :func:`tpkit.models.aeroelastic_wing`: the plant gets the
        parameters that model was built from.
    set : {"a", "b"}, optional
        A parameter set instead (it overrides ``model``'s).
    params : dict, optional
        Parameters replaced by name.
    plant_sign : {"smooth", "true"}
        The plant's friction sign.

    Returns
    -------
    Plant

    Raises
    ------
    InvalidInputError
        When the parameters cannot be known (a model not made from the built-in wing, and no
        ``set``): the plant would silently be another wing.
    """
    return _tpkit.wing_plant(float(speed), tp=None if model is None else model._native, set=set, params=params,
                             plant_sign=str(plant_sign))


def _sources(model, n_states: int, schedule_states, fixed_params):
    npar = model.nparams
    fixed = {} if fixed_params is None else {int(k): float(v) for k, v in dict(fixed_params).items()}
    free = [k for k in range(npar) if k not in fixed]
    states = list(range(len(free))) if schedule_states is None else [int(i) for i in schedule_states]
    if len(states) != len(free):
        raise ShapeError(f"the model has {npar} parameters, {len(fixed)} fixed: give {len(free)} schedule_states, got {len(states)}")
    if any(k < 0 or k >= npar for k in fixed):
        raise ShapeError(f"fixed_params names parameters {sorted(fixed)}; the model has {npar}")
    if any(i < 0 or i >= n_states for i in states):
        raise ShapeError(f"schedule_states {states} must be state indices < {n_states}")
    idx = dict(zip(free, states))
    return [idx.get(k) for k in range(npar)], [fixed.get(k, 0.0) for k in range(npar)]


def simulate(plant, model, design, *, x0, t_final: float = 5.0, dt: float = 1e-4, scheduling="true_state",
             schedule_states=None, fixed_params=None, C=None, x0_estimate=None, saturation=None, disturbance=None,
             noise=None, stop_outside_domain: bool = False, record_every: int = 10,
             divergence_bound: float = 1e3, vectorized: bool = False, method: Integrator = "rk4",
             weight_update: WeightUpdate = "stage", output=None) -> ClosedLoopResponse:
    """RK4 simulation of a nonlinear plant under the observer-based TP controller of a design.

    ``u = sat(-F(p) x_hat)``, ``x_hat' = A(p) x_hat + B(p) u + K(p) (y - C x_hat)``,
    ``y = C x + noise(t)``, the plant driven by ``u + disturbance(t)`` (paper eqs. 25-26, for any
    sizes).

    Parameters
    ----------
    plant : callable, Plant or "qlpv"
        ``f(t, x, u) -> dx`` (numpy arrays; called with the GIL four times per step, about 15 us
        per call on the development machine, ``py/examples/plant_call_cost.py``), a built-in plant
        (:func:`wing_plant`; it runs in a loop of compile-time sizes, the same records to
        rounding and about 1.5x faster, unless the run needs the generic loop: a noise or
        disturbance signal, a custom schedule, a method other than RK4), or ``"qlpv"``:
        the model's own qLPV form ``dx = S(p)[x; u]`` with p from the true state. With
        ``vectorized=True``: ``f(t, X, U) -> dX`` with one column per run (X of shape (n, k),
        U (m, k), dX (n, k), scipy's ``vectorized`` convention).
    model : TPModel
        The convex TP model whose S(p) starts with [A(p) B(p)] (n rows, n + m columns).
    design : Synthesis
        An output-feedback design on ``model``'s vertices (checked by fingerprint).
    x0 : array_like, shape (n,)
        Initial plant state.
    t_final, dt : float
        Horizon and fixed RK4 step, s.
    scheduling : {"true_state", "estimated"} or callable
        p from the true state, from the estimate, or ``rule(t, x, x_hat) -> p``.
    schedule_states : sequence of int, optional
        The state index of each parameter that is not fixed (default 0, 1, ...).
    fixed_params : dict, optional
        Parameters held constant, by parameter index (the wing's speed: ``{0: 20.0}``).
    C : array_like, optional
        The measured output y = C x (default: the C the design was made with).
    x0_estimate : array_like, optional
        The observer's initial state (default 0).
    saturation : sequence of (float, float), optional
        Bounds of each input.
    disturbance : callable or array_like, optional
        ``d(t) -> (m,)`` added to u at the plant (the observer does not see it), or a constant.
    noise : callable or array_like, optional
        ``v(t) -> (q,)`` added to the measurement, or a constant.
    stop_outside_domain : bool
        Stop when p leaves Omega (status ``LEFT_DOMAIN``) instead of saturating the weights.
    record_every : int
        Keep every k-th step.
    divergence_bound : float
        Stop as diverged when any |x_i| or |x_hat_i| exceeds it.
    method : {"rk4", "midpoint", "heun", "euler"}
        The fixed-step method (orders 4, 2, 2, 1).
    weight_update : {"stage", "step"}
        When p and the vertex weights are evaluated: at every stage of the method (default), or
        once per step at its start and held through its stages (a zero-order hold of the
        weights; x, x_hat and u still move with every stage). ``"step"`` blends once per step
        instead of four times and changes the trajectory by O(dt): first order in dt however
        high the method's order. On the wing's 5 s run at dt = 1e-4 it differs from the default
        by up to 8e-4 of a signal's peak, and the built-in wing's loop takes 0.7-0.8x the time
        (README, "The zero-order hold of the weights").
    output : callable, optional
        The plant's own measurement ``h(t, x) -> y`` (q entries; with ``vectorized=True``
        ``h(t, X) -> Y`` with one column per run), e.g. a nonlinear sensor; the observer still
        uses C. Default: y = C x.
    vectorized : bool
        Call ``plant`` as ``f(t, X, U)`` for many runs at once. It pays in
        :func:`simulate_batch`, where the runs advance in lock step and each RK4 stage makes one
        call for all of them instead of one per run; a single run is a batch of one.

    Returns
    -------
    ClosedLoopResponse
        With ``params`` and ``weights`` over time; ``to_control()`` and ``plot()``.

    Raises
    ------
    DesignMismatchError
        When the design was made on other vertices.
    ShapeError, InvalidInputError
        For sizes or settings that disagree.

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> # xdot = (-1 + p/2) x + u, scheduled on p = x in [-1, 1].
    >>> tp = tpkit.transform(lambda p: [[-1 + 0.5 * p[0], 1.0]], [(-1, 1)], 21).hull("cno")
    >>> design = tpkit.output_feedback(*tpkit.vertex_systems(tp, 1, 1, C=[[1.0]]), 1.0, 3.0, model=tp)
    >>> r = tpkit.simulate(lambda t, x, u: (-1 + 0.5 * x) * x + u, tp, design, x0=[0.8], t_final=10.0, dt=1e-3)
    >>> r.success, bool(abs(r.states[-1, 0]) < 1e-3)
    (True, True)
    """
    args = _loop_args(plant, model, design, C=C, t_final=t_final, dt=dt, scheduling=scheduling, schedule_states=schedule_states,
                      fixed_params=fixed_params, x0_estimate=x0_estimate, saturation=saturation, disturbance=disturbance,
                      noise=noise, stop_outside_domain=stop_outside_domain, record_every=record_every,
                      divergence_bound=divergence_bound, vectorized=vectorized, method=method,
                      weight_update=weight_update, output=output)
    return ClosedLoopResponse._of(_tpkit.simulate(model._native, [float(v) for v in np.asarray(x0, dtype=float).ravel()], args))


def _loop_args(plant, model, design, *, C, t_final, dt, scheduling, schedule_states, fixed_params, x0_estimate, saturation,
               disturbance, noise, stop_outside_domain, record_every, divergence_bound, vectorized, method, weight_update,
               output) -> dict:
    """The native loop's arguments, checked (the design against the model by fingerprint)."""
    bound = design.bind(model, C=C)
    F, K = bound.controller_gains, bound.observer_gains
    if F is None or K is None:
        raise ShapeError(f"the design has no controller/observer gains ({design.status})")
    n = F.shape[2]
    Cm = bound.C[0] if C is None else np.asarray(C, dtype=float)
    if C is None and not np.all(bound.C == bound.C[0]):
        raise InvalidInputError("the design's C differs between vertices: pass the plant's measured C")
    if int(record_every) < 1:
        raise InvalidInputError(f"record_every must be a positive integer, got {record_every}")
    states, values = _sources(model, n, schedule_states, fixed_params)
    custom = callable(scheduling)
    return dict(
        plant=plant, f=np.ascontiguousarray(F, dtype=float), k=np.ascontiguousarray(K, dtype=float),
        c=np.ascontiguousarray(np.atleast_2d(Cm), dtype=float), t_final=float(t_final), dt=float(dt),
        scheduling="custom" if custom else str(scheduling), param_states=states, param_values=values,
        schedule_fn=scheduling if custom else None,
        x0_estimate=None if x0_estimate is None else [float(v) for v in np.asarray(x0_estimate, dtype=float).ravel()],
        saturation=None if saturation is None else [(float(a), float(b)) for a, b in saturation],
        disturbance=disturbance, noise=noise, stop_outside_domain=bool(stop_outside_domain),
        record_every=int(record_every), divergence_bound=float(divergence_bound), vectorized=bool(vectorized),
        method=str(method), weight_update=str(weight_update), output=output)


@dataclass
class BatchResult:
    """The runs of :func:`simulate_batch`, one entry per initial state, in order.

    Attributes
    ----------
    x0 : numpy.ndarray, shape (k, n)
        The initial states.
    status : list of SimStatus
        How each run ended.
    stopped_at : list of float or None
        When a run stopped early.
    final_states : numpy.ndarray, shape (k, n)
        The last state of each run.
    peak_states : numpy.ndarray, shape (k, n)
        max |x_i| of each run.
    peak_inputs : numpy.ndarray, shape (k, m)
        max |u_j| of each run.
    time_outside_domain : numpy.ndarray, shape (k,)
        Time each run's p spent outside Omega, s.
    responses : list of ClosedLoopResponse or None
        The trajectories, when kept.
    """

    x0: np.ndarray
    status: list
    stopped_at: list
    final_states: np.ndarray
    peak_states: np.ndarray
    peak_inputs: np.ndarray
    time_outside_domain: np.ndarray
    responses: Optional[list]

    @property
    def success(self) -> np.ndarray:
        """Whether each run reached the horizon, shape (k,)."""
        return np.array([s is SimStatus.COMPLETED for s in self.status])


def simulate_batch(plant, model, design, x0s, *, keep_trajectories: bool = False, progress: bool = False,
                   **options) -> BatchResult:
    """:func:`simulate` from many initial states (a built-in plant's runs in parallel, the wing's
    in the loop of compile-time sizes when :func:`simulate` would run it there).

    The GIL is released; with a Python plant the runs advance in lock step on one thread (they
    would only queue for the GIL), the GIL taken once per RK4 stage and the plant called per run.
    A vectorised plant (``vectorized=True``, ``f(t, X, U)`` with one column per run) is called
    once per RK4 stage for all runs still going, which divides the per-call cost by the number
    of runs (``py/examples/plant_call_cost.py`` measures both); a built-in plant is faster still.

    Parameters
    ----------
    plant, model, design
        As in :func:`simulate`.
    x0s : array_like, shape (k, n)
        One initial state per row.
    keep_trajectories : bool
        Keep every run's :class:`ClosedLoopResponse` (memory: k trajectories).
    progress : bool
        Report the runs finished (a tqdm bar when tqdm is installed, else a line on stderr);
        for a built-in plant's parallel runs.
    **options
        Every keyword option of :func:`simulate` (``t_final``, ``dt``, ``scheduling``, ...).

    Returns
    -------
    BatchResult

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> tp = tpkit.transform(lambda p: [[-1 + 0.5 * p[0], 1.0]], [(-1, 1)], 21).hull("cno")
    >>> design = tpkit.output_feedback(*tpkit.vertex_systems(tp, 1, 1, C=[[1.0]]), 1.0, 3.0, model=tp)
    >>> b = tpkit.simulate_batch("qlpv", tp, design, [[0.5], [-0.5], [0.9]], t_final=2.0, dt=1e-3)
    >>> b.success.tolist()
    [True, True, True]
    """
    X = np.ascontiguousarray(np.atleast_2d(np.asarray(x0s, dtype=float)))
    # simulate's options and defaults, read from its signature (one list of them).
    defaults = {k: p.default for k, p in inspect.signature(simulate).parameters.items() if p.kind is p.KEYWORD_ONLY and k != "x0"}
    unknown = set(options) - set(defaults)
    if unknown:
        raise TypeError(f"simulate_batch got unexpected options {sorted(unknown)}")
    args = _loop_args(plant, model, design, **{**defaults, **options})
    reporter = None
    if progress:
        from .progress import ProgressReporter

        reporter = ProgressReporter()
    try:
        runs = _tpkit.simulate_batch(model._native, [list(map(float, r)) for r in X], bool(keep_trajectories), args, reporter)
    finally:
        if reporter is not None:
            reporter.close()
    return BatchResult(
        x0=X, status=[SimStatus(r[0]) for r in runs], stopped_at=[r[1] for r in runs],
        final_states=np.array([r[2] for r in runs]), peak_states=np.array([r[3] for r in runs]),
        peak_inputs=np.array([r[4] for r in runs]), time_outside_domain=np.array([r[5] for r in runs]),
        responses=[ClosedLoopResponse._of(r[6]) for r in runs] if keep_trajectories else None)


@dataclass
class StabilityRegion:
    """Certified against observed stability over a 2-D slice of initial states.

    Arrays are indexed ``[i, j]`` for ``values0[i]``, ``values1[j]``.

    Attributes
    ----------
    states : tuple of int
        The state index of each axis.
    values0, values1 : numpy.ndarray
        The initial values along each axis.
    observed : numpy.ndarray of Observed, shape (n0, n1)
        What the simulation showed from each initial state.
    level : numpy.ndarray, shape (n0, n1)
        The certificate's z^T X^-1 z with z = (x, x - x_hat) at t = 0 (<= 1: certified; NaN
        without a certificate).
    certified : numpy.ndarray of bool, shape (n0, n1)
        ``level <= 1``.
    time_outside_domain : numpy.ndarray, shape (n0, n1)
        Time p spent outside Omega, s.
    certificate : LmiStatus
        Whether the invariant ellipsoid was found.
    certificate_matrix : numpy.ndarray, shape (2n, 2n)
        Its X.
    reference_scale : float
        The largest t with X >= t R, R the reference shape the ellipsoid is enlarged along
        (``tp_lmi::invariant``).
    corner_scale : float
        The largest beta for which beta times each corner of the slice is certified.
    boundary : numpy.ndarray, shape (k, 2)
        The certified set's boundary on the slice (empty unless the base state and the
        observer's initial state are 0).
    counts : dict
        ``points``, ``certified``, ``converged`` and ``certified_not_converged`` (should be 0:
        a certified state that does not converge means the TP model misses the plant).
    """

    states: tuple
    values0: np.ndarray
    values1: np.ndarray
    observed: np.ndarray
    level: np.ndarray
    certified: np.ndarray
    time_outside_domain: np.ndarray
    certificate: LmiStatus
    certificate_matrix: np.ndarray
    reference_scale: float
    corner_scale: float
    boundary: np.ndarray
    counts: dict

    def plot(self, **kwargs):
        """The map as a figure; see :func:`tpkit.plot.stability_region`."""
        from .plot import stability_region

        return stability_region(self, **kwargs)


def stability_region(plant, model, design, *, states=(0, 1), ranges, points=21, base=None, convergence: float = 0.02,
                     decay_rate: float = 0.0, input_bound=None, **options) -> StabilityRegion:
    """Which initial states of a 2-D slice the design provably stabilises, and which it does.

    The certificate is the largest ellipsoid E = {z : z^T X^-1 z <= 1}, z = (x, x - x_hat),
    invariant for every vertex pair of the observer-based loop under true-state scheduling and
    inside Omega's faces (``tp_lmi::invariant``; Boyd et al. 1994, Sec. 5.2): from z(0) in E the
    TP model stays exact and the loop converges. The observation is a batch of simulations of
    ``plant`` (:func:`simulate_batch`) from every grid point of the slice.

    Parameters
    ----------
    plant, model, design
        As in :func:`simulate` (the schedule must be ``"true_state"``).
    states : (int, int)
        The state indices of the two axes.
    ranges : ((float, float), (float, float))
        The initial values' range along each axis.
    points : int or (int, int)
        Grid points per axis (>= 2).
    base : array_like, optional
        The initial state off the slice (default 0).
    convergence : float
        A completed run has converged when max|x(t_final)| <= convergence * max|x(0)|.
    decay_rate : float
        The decay rate V must have on E (0: invariance and convergence).
    input_bound : sequence of float, optional
        |u_j| <= input_bound[j] on E (u = -F(p) x_hat at every vertex), one per input.
    **options
        Keyword options of :func:`simulate` (``t_final``, ``dt``, ``schedule_states``,
        ``fixed_params``, ``x0_estimate``, ...).

    Returns
    -------
    StabilityRegion

    Raises
    ------
    InvalidInputError
        For a schedule the certificate does not cover, or bad slice settings.

    Examples
    --------
    >>> import tpkit
    >>> # x0' = x1, x1' = -(1 + p/2) x0 - x1 + u, scheduled on p = x0 in [-1, 1].
    >>> tp = tpkit.transform(lambda p: [[0, 1, 0], [-1 - 0.5 * p[0], -1, 1]], [(-1, 1)], 21).hull("cno")
    >>> design = tpkit.output_feedback(*tpkit.vertex_systems(tp, 2, 1, C=[[1.0, 0.0]]), 1.0, 3.0, model=tp)
    >>> r = tpkit.stability_region("qlpv", tp, design, ranges=[(-2, 2), (-2, 2)], points=5, t_final=5.0, dt=1e-2)
    >>> r.certificate, r.counts["certified_not_converged"], bool(r.certified[2, 2]), bool(r.certified[0, 0])
    (<LmiStatus.SOLVED: 'Solved'>, 0, True, False)
    """
    n0, n1 = (points, points) if np.isscalar(points) else points
    (a0, b0), (a1, b1) = ranges
    axes = [(int(states[0]), float(a0), float(b0), int(n0)), (int(states[1]), float(a1), float(b1), int(n1))]
    defaults = {k: p.default for k, p in inspect.signature(simulate).parameters.items() if p.kind is p.KEYWORD_ONLY and k != "x0"}
    unknown = set(options) - set(defaults)
    if unknown:
        raise TypeError(f"stability_region got unexpected options {sorted(unknown)}")
    args = _loop_args(plant, model, design, **{**defaults, **options})
    b = None if base is None else [float(v) for v in np.asarray(base, dtype=float).ravel()]
    ub = None if input_bound is None else [float(v) for v in np.ravel(input_bound)]
    m = _tpkit.stability_region(model._native, axes, b, float(convergence), float(decay_rate), ub, args)
    shape = (len(m.values0), len(m.values1))
    level = m.level.reshape(shape)
    points_, certified, converged, bad = m.counts
    return StabilityRegion(
        states=m.states, values0=m.values0, values1=m.values1,
        observed=np.array([Observed(o) for o in m.observed], dtype=object).reshape(shape), level=level,
        certified=np.nan_to_num(level, nan=np.inf) <= 1.0, time_outside_domain=m.time_outside_domain.reshape(shape),
        certificate=LmiStatus(m.certificate), certificate_matrix=m.certificate_matrix, reference_scale=m.reference_scale,
        corner_scale=m.corner_scale,
        boundary=m.boundary,
        counts={"points": points_, "certified": certified, "converged": converged, "certified_not_converged": bad})


def simulate_wing(model, synthesis, *, speed: float = 20.0, x0=(0.01, 0.1, 0.0, 0.0), t_final: float = 5.0,
                  dt: float = 1e-4, scheduling: Scheduling = "true_state", plant_sign: SignModel = "smooth",
                  x0_estimate=None, record_every: int = 10, params: dict | None = None,
                  set: str | None = None, weight_update: WeightUpdate = "stage") -> ClosedLoopResponse:
    """RK4 simulation of the nonlinear wing with the observer-based TP controller of ``synthesis``.

    A thin wrapper over :func:`simulate` with :func:`wing_plant`: p = (U, alpha, hdot, alphadot)
    with U held at ``speed``, y = (h, alpha).

    Parameters
    ----------
    model : TPModel
        The convex TP model (p = U, alpha, hdot, alphadot) the design was made on.
    synthesis : Synthesis
        An output-feedback design (its fingerprint is checked against ``model``).
    speed : float
        Free-stream speed U, m/s (inside the model's U interval).
    x0 : array_like, shape (4,)
        Initial plant state (h, alpha, hdot, alphadot).
    t_final, dt : float
        Horizon and RK4 step, s.
    scheduling : {"true_state", "estimated"}
        Schedule on the true state (the paper) or on the observer's estimate.
    plant_sign : {"smooth", "true"}
        The plant's friction sign: smoothed as in the qLPV model, or discontinuous.
    x0_estimate : array_like, optional
        The observer's initial state (default 0).
    record_every : int
        Keep every k-th step.
    params : dict, optional
        Wing parameters replacing the plant's by name.
    set : {"a", "b"}, optional
        The plant's parameter set. Default: the parameters ``model`` was built from (an error
        when they cannot be known).
    weight_update : {"stage", "step"}
        The weights at every RK4 stage (default) or held over each step, as in :func:`simulate`
        (``"step"``: 0.7-0.8x the time, the trajectory O(dt) away).

    Returns
    -------
    ClosedLoopResponse

    Raises
    ------
    DesignMismatchError
        When the design was made on other vertex systems (or another vertex order).
    DomainError
        When ``speed`` is outside the model's U interval.
    ShapeError
        When the model is not the wing's 4-parameter model.
    InvalidInputError
        For bad settings, or plant parameters that cannot be known.

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> tp = tpkit.transform(tpkit.models.aeroelastic_wing(), [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], 8)
    >>> cno = tp.hull("cno")
    >>> design = tpkit.output_feedback(*tpkit.vertex_systems(cno, 4, 1, C=np.eye(2, 4)), 1.0, 3.0, model=cno)
    >>> tpkit.simulate_wing(cno, design, t_final=0.2).status
    <SimStatus.COMPLETED: 'Completed'>
    """
    if model.nparams != 4 or model.shape[1] != 5:
        raise ShapeError(f"simulate_wing needs the wing's model with p = (U, alpha, hdot, alphadot) and S(p) 4 x 5; "
                         f"this one has {model.nparams} parameters and S(p) {model.shape}: use tpkit.simulate for other systems")
    u_lo, u_hi = model.domain[0]
    if not (u_lo <= float(speed) <= u_hi):
        raise DomainError(f"speed {speed} m/s is outside the model's U interval [{u_lo}, {u_hi}]")
    synthesis.bind(model, C=_WING_C)  # the design's vertices first: the clearer error
    plant = wing_plant(speed, model=model, set=set, params=params, plant_sign=plant_sign)
    return simulate(plant, model, synthesis, x0=x0, t_final=t_final, dt=dt, scheduling=scheduling, schedule_states=(1, 2, 3),
                    fixed_params={0: float(speed)}, C=_WING_C, x0_estimate=x0_estimate, record_every=record_every,
                    weight_update=weight_update)


def signal_metrics(t, y, *, settling_band: float = 0.02) -> SignalMetrics:
    """Settling time, overshoot, oscillations, final error and peak of y(t) regulated to 0.

    Parameters
    ----------
    t, y : array_like
        Time points and the signal (same length). NaN in y is an error, not a metric.
    settling_band : float
        The band, as a fraction of |y(0)|.

    Returns
    -------
    SignalMetrics
    """
    return _tpkit.signal_metrics([float(v) for v in np.ravel(t)], [float(v) for v in np.ravel(y)], settling_band=float(settling_band))


def response_metrics(resp: ClosedLoopResponse, *, settling_band: float = 0.02) -> dict:
    """The paper's Sec. 5.4 criteria of a wing response: pitch and plunge metrics and peak |u|.

    A run that did not complete has no metrics (``None``), not zeros.

    Parameters
    ----------
    resp : ClosedLoopResponse
        A wing response (states h, alpha, hdot, alphadot).
    settling_band : float
        The settling band, as a fraction of the initial value.

    Returns
    -------
    dict
        ``pitch`` and ``plunge`` (:class:`SignalMetrics` or None), ``peak_control`` (float or
        None) and ``success``.
    """
    if not resp.success:
        return {"pitch": None, "plunge": None, "peak_control": None, "success": False}
    return {
        "pitch": signal_metrics(resp.time, resp.states[:, 1], settling_band=settling_band),
        "plunge": signal_metrics(resp.time, resp.states[:, 0], settling_band=settling_band),
        "peak_control": float(np.max(np.abs(resp.inputs))),
        "success": True,
    }


__all__ = ["ClosedLoopResponse", "SignalMetrics", "Plant", "wing_plant", "simulate", "simulate_batch", "BatchResult",
           "stability_region", "StabilityRegion",
           "simulate_wing", "signal_metrics", "response_metrics"]
