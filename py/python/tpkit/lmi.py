"""LMI synthesis on polytopic (TP) models: the paper's Theorem 1 and its companions."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _tpkit
from .exceptions import ShapeError, SolverError


def _stack(name: str, x) -> np.ndarray:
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
"""Statuses whose gains satisfy every LMI (``Solved``; ``SolvedInaccurate``: the solver stopped
short of its tolerances but every block and the decay-rate certificate passed). The others:
``Infeasible`` (a certificate of infeasibility), ``InfeasibleInaccurate`` (an approximate one, not a
proof), ``VerificationFailed`` (a returned point that fails a block or the certificate),
``Unbounded``, ``SolverFailed``."""


def _part(d: dict | None):
    if d is None or d.get("gains") is None:
        return None
    return np.asarray(d["gains"], dtype=float)


def output_feedback(A, B, C, decay_rate: float, observer_decay_rate: float | None = None, *,
                    objective: str = "min_input", initial_state_bound: float | None = None,
                    input_bound: float | None = None, output_bound: float | None = None,
                    observer_objective: str = "min_gain", pairs: bool = True,
                    strict_margin: float = 0.0, scaling: bool = True) -> Synthesis:
    """Theorem 1: decay-rate controller and observer LMIs on vertex systems (solved as the two
    independent problems they are). ``u = -F(p) x_hat``, ``F_r = M_r X^-1``, ``K_r = P^-1 N_r``.

    ``objective='min_input'`` minimises the input bound mu for ``||x(0)|| <= initial_state_bound``
    (default 1 when omitted); ``'feasibility'`` normalises by X >= I. ``scaling=False`` solves the
    vertex data as given (by default an exact power-of-two state scaling is applied first).
    """
    A, B, C = _stack("A", A), _stack("B", B), _stack("C", C)
    if objective == "min_input" and initial_state_bound is None:
        initial_state_bound = 1.0
    d = _tpkit.synthesize(A, B, C, float(decay_rate), float(decay_rate if observer_decay_rate is None else observer_decay_rate),
                          objective=objective, initial_state_bound=initial_state_bound, input_bound=input_bound,
                          output_bound=output_bound, observer_objective=observer_objective, pairs=pairs,
                          strict_margin=strict_margin, which="both", scaling=scaling)
    c, o = d["controller"], d["observer"]
    return Synthesis(status=d["status"], success=d["status"] in _FEASIBLE, controller_gains=_part(c), observer_gains=_part(o),
                     input_bound=c.get("input_bound"), observer_gain_bound=o.get("gain_bound"),
                     verification={"controller": c["solution"]["verification"], "observer": o["solution"]["verification"]}, raw=d)


def state_feedback(A, B, decay_rate: float, *, C=None, objective: str = "feasibility", initial_state_bound=None,
                   input_bound=None, output_bound=None, pairs: bool = True, strict_margin: float = 0.0,
                   scaling: bool = True) -> Synthesis:
    """Decay-rate state feedback (Tanaka-Wang) on vertex systems (A_r, B_r); ``scaling`` as in
    :func:`output_feedback`."""
    A, B = _stack("A", A), _stack("B", B)
    C = _stack("C", np.eye(A.shape[1])[None].repeat(A.shape[0], 0) if C is None else C)
    d = _tpkit.synthesize(A, B, C, float(decay_rate), float(decay_rate), objective=objective, initial_state_bound=initial_state_bound,
                          input_bound=input_bound, output_bound=output_bound, pairs=pairs, strict_margin=strict_margin, which="controller",
                          scaling=scaling)
    return Synthesis(status=d["status"], success=d["status"] in _FEASIBLE, controller_gains=_part(d), input_bound=d.get("input_bound"),
                     verification={"controller": d["solution"]["verification"]}, raw=d)


def observer(A, C, decay_rate: float, *, objective: str = "min_gain", pairs: bool = True, strict_margin: float = 0.0,
             scaling: bool = True) -> Synthesis:
    """Decay-rate observer on vertex systems (A_r, C_r); ``scaling`` as in :func:`output_feedback`."""
    A, C = _stack("A", A), _stack("C", C)
    B = np.zeros((A.shape[0], A.shape[1], 1))
    d = _tpkit.synthesize(A, B, C, 0.0, float(decay_rate), observer_objective=objective, pairs=pairs, strict_margin=strict_margin, which="observer",
                          scaling=scaling)
    return Synthesis(status=d["status"], success=d["status"] in _FEASIBLE, observer_gains=_part(d), observer_gain_bound=d.get("gain_bound"),
                     verification={"observer": d["solution"]["verification"]}, raw=d)


@dataclass
class DecayRateSearch:
    """Result of :func:`max_decay_rate`.

    Attributes
    ----------
    rate : float or None
        The decay rate of the verified design (the controller's for output feedback), or None when
        no design was found (see ``outcome``).
    observer_rate : float or None
        The observer's rate of that design.
    bracket : tuple of float
        ``(solved, unsolved)``: the largest rate certified during the search and the smallest rate
        found infeasible (``inf`` when ``max_rate`` itself was feasible).
    solves : int
        Clarabel solves in all.
    steps : list of dict
        Every solve: part, kind, rule, rate, margin, certified rate, feasibility, status.
    outcome : str
        ``Found``, ``AtMaxRate``, ``NoStabilisingDesign``, ``DesignFailed`` or ``BudgetExhausted``.
    design : Synthesis
        The design solved at ``rate`` (its status and verification are that solve's).
    """

    rate: float | None
    observer_rate: float | None
    bracket: tuple
    solves: int
    steps: list
    outcome: str
    message: str
    design: Synthesis

    @property
    def success(self) -> bool:
        """Whether a verified design was found."""
        return self.outcome in ("Found", "AtMaxRate", "BudgetExhausted") and self.design.success


def max_decay_rate(A, B, C=None, *, design: str = "state_feedback", objective: str = "feasibility",
                   initial_state_bound: float | None = None, observer_objective: str = "min_gain",
                   observer_factor: float = 3.0, pairs: bool = True, tol: float = 1e-3,
                   max_rate: float = 1e3, method: str = "margin", scaling: bool = True) -> DecayRateSearch:
    """The largest decay rate of a design on vertex systems, and the verified design at it.

    Parameters
    ----------
    A, B : array_like
        Vertex matrices, shapes (R, n, n) and (R, n, m) (one matrix is one vertex).
    C : array_like, optional
        Output matrices (R, q, n) or one constant (q, n); needed for ``observer`` and
        ``output_feedback``.
    design : {"state_feedback", "observer", "output_feedback"}
        What is designed. For ``output_feedback`` the observer is held at ``observer_factor``
        times the controller's rate.
    objective : {"feasibility", "min_input"}
        The controller's objective (``min_input`` with ``initial_state_bound``, default 1).
    observer_objective : {"min_gain", "feasibility"}
        The observer's objective.
    tol : float
        Absolute tolerance of the bracket around the largest rate, 1/s.
    max_rate : float
        Upper end of the search, 1/s.
    method : {"margin", "bisection"}
        ``margin``: certified-rate steps and bracketing with few solves (default); ``bisection``:
        bisection on the verified design.
    scaling : bool
        Apply the exact power-of-two state scaling before the LMIs (default); False solves the
        vertex data as given.

    Returns
    -------
    DecayRateSearch

    Raises
    ------
    InvalidInputError
        For bad shapes or settings. No stabilising design is an outcome, not an error.

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> A = np.array([[[0.0, 1.0], [0.0, 0.0]]]); B = np.array([[[0.0], [1.0]]])
    >>> r = tpkit.max_decay_rate(A, B, max_rate=5.0)
    >>> r.outcome, r.success
    ('AtMaxRate', True)
    """
    A, B = _stack("A", A), _stack("B", B)
    if C is None:
        C = np.eye(A.shape[1])[None].repeat(A.shape[0], 0)
    C = np.asarray(C, dtype=float)
    if C.ndim == 2:
        C = np.broadcast_to(C, (A.shape[0],) + C.shape).copy()
    C = _stack("C", C)
    d = _tpkit.decay_search(A, B, C, design=design, objective=objective, initial_state_bound=initial_state_bound,
                            observer_objective=observer_objective, observer_factor=float(observer_factor), pairs=pairs,
                            tol=float(tol), max_rate=float(max_rate), method=method, scaling=bool(scaling))
    rep = d["report"]
    c, o = d.get("controller"), d.get("observer")
    statuses = [p["status"] for p in (c, o) if p is not None]
    status = next((st for st in statuses if st not in _FEASIBLE), statuses[0] if statuses else "SolverFailed")
    syn = Synthesis(status=status, success=all(st in _FEASIBLE for st in statuses) and bool(statuses),
                    controller_gains=_part(c), observer_gains=_part(o),
                    input_bound=(c or {}).get("input_bound"), observer_gain_bound=(o or {}).get("gain_bound"),
                    verification={k: p["solution"]["verification"] for k, p in (("controller", c), ("observer", o)) if p is not None},
                    raw=d)
    hi = rep["bracket"][1]
    return DecayRateSearch(rate=rep["decay_rate"], observer_rate=rep["observer_decay_rate"],
                           bracket=(rep["bracket"][0], float("inf") if hi is None else hi), solves=rep["solves"],
                           steps=rep["steps"], outcome=rep["outcome"], message=rep["message"], design=syn)
