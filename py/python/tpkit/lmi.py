"""LMI synthesis on polytopic (TP) models: the paper's Theorem 1 and its companions."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _tpkit
from .exceptions import ShapeError, SolverError


def _stack(name: str, x, ndim_last: tuple | None = None) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3:
        raise ShapeError(f"{name} must have shape (R, rows, cols) (or one matrix), got {a.shape}")
    return a


def vertex_systems(model, n_states: int, n_inputs: int, C=None):
    """(A, B, C) vertex stacks of a TP model whose S(p) is [A B] (with constant ``C``) or [A B; C D]."""
    v = np.asarray(model.vertices)
    rows, cols = v.shape[1:]
    if cols != n_states + n_inputs:
        raise ShapeError(f"S(p) has {cols} columns, expected n_states + n_inputs = {n_states + n_inputs}")
    A = v[:, :n_states, :n_states]
    B = v[:, :n_states, n_states:]
    if C is None:
        if rows == n_states:
            raise ShapeError("S(p) holds only [A B]: pass the constant output matrix C")
        Cs = v[:, n_states:, :n_states]
    else:
        Cs = np.broadcast_to(np.asarray(C, dtype=float), (v.shape[0],) + np.shape(C)).copy()
    return np.ascontiguousarray(A), np.ascontiguousarray(B), np.ascontiguousarray(Cs)


@dataclass
class Synthesis:
    """Result of an LMI design. ``success`` is False for infeasible or failed solves."""

    status: str
    success: bool
    controller_gains: np.ndarray | None = None
    observer_gains: np.ndarray | None = None
    input_bound: float | None = None
    observer_gain_bound: float | None = None
    verification: dict = field(default_factory=dict)
    raw: dict[str, Any] = field(default_factory=dict)

    def ensure_success(self) -> "Synthesis":
        """Raise :class:`SolverError` unless the LMIs were solved and verified."""
        if not self.success:
            raise SolverError(f"LMIs not solved: {self.status}")
        return self

    def __repr__(self) -> str:
        return f"Synthesis(status={self.status!r}, success={self.success})"


_FEASIBLE = ("Solved", "SolvedInaccurate")


def _part(d: dict | None):
    if d is None or d.get("gains") is None:
        return None
    return np.asarray(d["gains"], dtype=float)


def output_feedback(A, B, C, decay_rate: float, observer_decay_rate: float | None = None, *,
                    objective: str = "min_input", initial_state_bound: float | None = None,
                    input_bound: float | None = None, output_bound: float | None = None,
                    observer_objective: str = "min_gain", pairs: bool = True,
                    strict_margin: float = 1e-6) -> Synthesis:
    """Theorem 1: decay-rate controller and observer LMIs on vertex systems (solved as the two
    independent problems they are). ``u = -F(p) x_hat``, ``F_r = M_r X^-1``, ``K_r = P^-1 N_r``.

    ``objective='min_input'`` minimises the input bound mu for ``||x(0)|| <= initial_state_bound``
    (default 1 when omitted); ``'feasibility'`` normalises by X >= I.
    """
    A, B, C = _stack("A", A), _stack("B", B), _stack("C", C)
    if objective == "min_input" and initial_state_bound is None:
        initial_state_bound = 1.0
    d = _tpkit.synthesize(A, B, C, float(decay_rate), float(decay_rate if observer_decay_rate is None else observer_decay_rate),
                          objective=objective, initial_state_bound=initial_state_bound, input_bound=input_bound,
                          output_bound=output_bound, observer_objective=observer_objective, pairs=pairs,
                          strict_margin=strict_margin, which="both")
    c, o = d["controller"], d["observer"]
    return Synthesis(status=d["status"], success=d["status"] in _FEASIBLE, controller_gains=_part(c), observer_gains=_part(o),
                     input_bound=c.get("input_bound"), observer_gain_bound=o.get("gain_bound"),
                     verification={"controller": c["solution"]["verification"], "observer": o["solution"]["verification"]}, raw=d)


def state_feedback(A, B, decay_rate: float, *, C=None, objective: str = "feasibility", initial_state_bound=None,
                   input_bound=None, output_bound=None, pairs: bool = True, strict_margin: float = 1e-6) -> Synthesis:
    """Decay-rate state feedback (Tanaka-Wang) on vertex systems (A_r, B_r)."""
    A, B = _stack("A", A), _stack("B", B)
    C = _stack("C", np.eye(A.shape[1])[None].repeat(A.shape[0], 0) if C is None else C)
    d = _tpkit.synthesize(A, B, C, float(decay_rate), float(decay_rate), objective=objective, initial_state_bound=initial_state_bound,
                          input_bound=input_bound, output_bound=output_bound, pairs=pairs, strict_margin=strict_margin, which="controller")
    return Synthesis(status=d["status"], success=d["status"] in _FEASIBLE, controller_gains=_part(d), input_bound=d.get("input_bound"),
                     verification={"controller": d["solution"]["verification"]}, raw=d)


def observer(A, C, decay_rate: float, *, objective: str = "min_gain", pairs: bool = True, strict_margin: float = 1e-6) -> Synthesis:
    """Decay-rate observer on vertex systems (A_r, C_r)."""
    A, C = _stack("A", A), _stack("C", C)
    B = np.zeros((A.shape[0], A.shape[1], 1))
    d = _tpkit.synthesize(A, B, C, 0.0, float(decay_rate), observer_objective=objective, pairs=pairs, strict_margin=strict_margin, which="observer")
    return Synthesis(status=d["status"], success=d["status"] in _FEASIBLE, observer_gains=_part(d), observer_gain_bound=d.get("gain_bound"),
                     verification={"observer": d["solution"]["verification"]}, raw=d)
