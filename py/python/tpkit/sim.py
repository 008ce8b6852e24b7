"""Closed-loop simulation of the wing under a TP controller and observer, and response metrics."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _tpkit
from .exceptions import DomainError, InvalidInputError, ShapeError, SimulationError
from .options import Scheduling, SignModel, SimStatus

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
    status: SimStatus
    stopped_at: Optional[float]
    reason: Optional[str]
    time_outside_domain: float

    @classmethod
    def _of(cls, r) -> "ClosedLoopResponse":
        return cls(time=r.time, states=r.states, estimates=r.estimates, inputs=r.inputs, outputs=r.outputs,
                   status=SimStatus(r.status), stopped_at=r.stopped_at, reason=r.reason,
                   time_outside_domain=r.time_outside_domain)

    @property
    def success(self) -> bool:
        """Whether the run reached the horizon."""
        return self.status is SimStatus.COMPLETED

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


def simulate_wing(model, synthesis, *, speed: float = 20.0, x0=(0.01, 0.1, 0.0, 0.0), t_final: float = 5.0,
                  dt: float = 1e-4, scheduling: Scheduling = "true_state", plant_sign: SignModel = "smooth",
                  x0_estimate=None, record_every: int = 10, params: dict | None = None,
                  set: str = "a") -> ClosedLoopResponse:
    """RK4 simulation of the nonlinear wing with the observer-based TP controller of ``synthesis``.

    Parameters
    ----------
    model : TPModel
        The convex TP model (p = U, alpha, hdot, alphadot) the design was made on.
    synthesis : Synthesis
        An output-feedback design. Its fingerprint is checked against ``model``'s vertex
        systems with the wing's C (h and alpha measured).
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
        Wing parameters replacing those of ``set`` by name (see :func:`tpkit.models.wing_params`).
    set : {"a", "b"}
        The base parameter set.

    Returns
    -------
    ClosedLoopResponse

    Raises
    ------
    DesignMismatchError
        When the design was made on other vertex systems (or another vertex order).
    DomainError
        When ``speed`` is outside the model's U interval.
    InvalidInputError, ShapeError
        For bad settings.

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> tp = tpkit.transform(tpkit.models.aeroelastic_wing(), [(14, 25), (-0.1, 0.1), (-2.5, 2.5), (-2.5, 2.5)], 8)
    >>> cno = tp.hull("cno")
    >>> design = tpkit.output_feedback(*tpkit.vertex_systems(cno, 4, 1, C=np.eye(2, 4)), 1.0, 3.0, model=cno)
    >>> tpkit.simulate_wing(cno, design, t_final=0.2).status
    <SimStatus.COMPLETED: 'Completed'>
    """
    bound = synthesis.bind(model, C=_WING_C)
    F, K = bound.controller_gains, bound.observer_gains
    if F is None or K is None:
        raise ShapeError(f"the synthesis has no controller/observer gains ({synthesis.status})")
    if int(record_every) < 1:
        raise InvalidInputError(f"record_every must be a positive integer, got {record_every}")
    u_lo, u_hi = model.domain[0]
    if not (u_lo <= float(speed) <= u_hi):
        raise DomainError(f"speed {speed} m/s is outside the model's U interval [{u_lo}, {u_hi}]")
    x0 = [float(v) for v in np.asarray(x0, dtype=float).ravel()]
    if len(x0) != 4:
        raise ShapeError(f"x0 must have 4 components (h, alpha, hdot, alphadot), got {len(x0)}")
    est = None if x0_estimate is None else [float(v) for v in np.asarray(x0_estimate, dtype=float).ravel()]
    r = _tpkit.simulate_wing(model._native, np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(K, dtype=float),
                             speed=float(speed), x0=x0, params=params, set=set, t_final=float(t_final), dt=float(dt),
                             scheduling=str(scheduling), plant_sign=str(plant_sign), x0_estimate=est,
                             record_every=int(record_every))
    return ClosedLoopResponse._of(r)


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


__all__ = ["ClosedLoopResponse", "SignalMetrics", "simulate_wing", "signal_metrics", "response_metrics"]
