"""Closed-loop simulation of the wing under a TP controller and observer, and response metrics."""
from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from . import _tpkit
from .exceptions import DomainError, InvalidInputError, ShapeError, SimulationError


@dataclass
class ClosedLoopResponse:
    """Time response (python-control's names). ``success`` is False for a diverged run, whose
    trajectory is kept up to the divergence."""

    time: np.ndarray
    states: np.ndarray
    estimates: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    status: object
    time_outside_domain: float

    @property
    def success(self) -> bool:
        return self.status == "Completed"

    def ensure_completed(self) -> "ClosedLoopResponse":
        if not self.success:
            raise SimulationError(f"simulation diverged: {self.status}")
        return self


def simulate_wing(model, synthesis, *, speed: float = 20.0, x0=(0.01, 0.1, 0.0, 0.0), t_final: float = 5.0,
                  dt: float = 1e-4, scheduling: str = "true_state", true_sign: bool = False, x0_estimate=None,
                  record_every: int = 10, params: dict | None = None) -> ClosedLoopResponse:
    """RK4 simulation of the nonlinear wing with the observer-based TP controller of ``synthesis``
    (gains in ``model``'s vertex order). ``scheduling`` is 'true_state' (the paper) or 'estimated'."""
    F, K = synthesis.controller_gains, synthesis.observer_gains
    if F is None or K is None:
        raise ShapeError("the synthesis has no controller/observer gains (was it successful?)")
    if int(record_every) < 1:
        raise InvalidInputError(f"record_every must be a positive integer, got {record_every}")
    u_grid = np.asarray(model.grid_points(0))
    if not (u_grid[0] <= float(speed) <= u_grid[-1]):
        raise DomainError(f"speed {speed} m/s is outside the model's U interval [{u_grid[0]}, {u_grid[-1]}]")
    x0 = [float(v) for v in np.asarray(x0, dtype=float).ravel()]
    if len(x0) != 4:
        raise ShapeError(f"x0 must have 4 components (h, alpha, hdot, alphadot), got {len(x0)}")
    p = _tpkit.wing_params("a")
    if params:
        unknown = set(params) - set(p)
        if unknown:
            raise ValueError(f"unknown wing parameters {sorted(unknown)}")
        bad = [k for k, v in params.items() if isinstance(v, (int, float)) and not np.isfinite(v)]
        if bad:
            raise InvalidInputError(f"wing parameter {bad[0]!r} must be finite, got {params[bad[0]]}")
        p.update(params)
    d = _tpkit.simulate_wing(model, np.asarray(F).tolist(), np.asarray(K).tolist(), speed=float(speed), x0=x0,
                             params_json=json.dumps(p), t_final=float(t_final), dt=float(dt), scheduling=scheduling,
                             true_sign=true_sign, x0_estimate=None if x0_estimate is None else [float(v) for v in x0_estimate],
                             record_every=int(record_every))
    return ClosedLoopResponse(time=np.asarray(d["time"]), states=np.asarray(d["states"]), estimates=np.asarray(d["estimates"]),
                              inputs=np.asarray(d["inputs"]), outputs=np.asarray(d["outputs"]), status=d["status"],
                              time_outside_domain=d["time_outside_domain"])


def signal_metrics(t, y, *, settling_band: float = 0.02) -> dict:
    """Settling time (band relative to |y(0)|), overshoot %, oscillations, final error, peak."""
    return _tpkit.signal_metrics([float(v) for v in np.ravel(t)], [float(v) for v in np.ravel(y)], settling_band)


def response_metrics(resp: ClosedLoopResponse, *, settling_band: float = 0.02) -> dict:
    """The paper's Sec. 5.4 criteria for a wing response: pitch and plunge metrics and peak |u|.
    A run that did not complete has no metrics (``None``), not zeros."""
    if not resp.success:
        return {"pitch": None, "plunge": None, "peak_control": None, "success": False}
    return {
        "pitch": signal_metrics(resp.time, resp.states[:, 1], settling_band=settling_band),
        "plunge": signal_metrics(resp.time, resp.states[:, 0], settling_band=settling_band),
        "peak_control": float(np.max(np.abs(resp.inputs))),
        "success": resp.success,
    }
