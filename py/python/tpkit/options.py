"""The option values and statuses of the API: one spelling each, defined once in Rust.

Options (inputs) are strings typed as :data:`typing.Literal`; statuses (outputs) are
:class:`enum.Enum` members whose values are the Rust names, so ``status == "Solved"`` and
``status is LmiStatus.SOLVED`` both hold. ``tests/test_options.py`` checks every list here
against the native module's :func:`tpkit._tpkit.option_names`.
"""
from __future__ import annotations

import enum
from typing import Literal

HullKind = Literal["sn", "nn", "snnn", "ino", "irno", "cno", "no", "mvs", "box"]
"""Hull kinds (Definitions 8-10 of the paper, plus MVS and the bounding box; ``"rno"`` is read
as ``"irno"`` and case is ignored)."""
MaskSource = Literal["auto", "model", "none"]
"""Where the dependency mask of the transformation comes from."""
Objective = Literal["feasibility", "min_input"]
"""What the controller LMIs optimise."""
ObserverObjective = Literal["feasibility", "min_gain"]
"""What the observer LMIs optimise."""
DesignKind = Literal["state_feedback", "observer", "output_feedback"]
"""Which design a decay-rate search targets."""
SearchMethod = Literal["margin", "bisection"]
"""How the largest decay rate is searched."""
Scheduling = Literal["true_state", "estimated"]
"""Which state schedules the controller and observer."""
Integrator = Literal["rk4", "midpoint", "heun", "euler"]
"""The fixed-step method of a closed-loop simulation."""
WeightUpdate = Literal["stage", "step"]
"""When a closed-loop simulation evaluates the vertex weights: every stage, or once per step held through it."""
SignModel = Literal["smooth", "true"]
"""The sign function of the plant's friction."""
Relaxation = Literal["plain", "tuan", "slack"]
"""How vertex-pair conditions are written: Tanaka-Wang's plain pairs, Tuan et al.'s (2001) or Liu & Zhang's slack matrices (2003)."""


class LmiStatus(str, enum.Enum):
    """How an LMI design ended. Only ``SOLVED`` and ``SOLVED_INACCURATE`` give usable gains."""

    SOLVED = "Solved"
    """Clarabel solved the LMIs and every block passed the independent verification."""
    SOLVED_INACCURATE = "SolvedInaccurate"
    """Clarabel stopped short of its tolerances (``AlmostSolved``), but every block and the
    decay-rate certificate passed verification: usable."""
    INFEASIBLE = "Infeasible"
    """The LMIs have no solution, by Clarabel's certificate of infeasibility."""
    INFEASIBLE_INACCURATE = "InfeasibleInaccurate"
    """Only an approximate infeasibility certificate: probably infeasible, not a proof (retried
    once with another state scaling before it is reported)."""
    UNBOUNDED = "Unbounded"
    """The objective is unbounded below (dual infeasibility)."""
    VERIFICATION_FAILED = "VerificationFailed"
    """Clarabel returned a point, but some block violates its margin: do not use the gains."""
    SOLVER_FAILED = "SolverFailed"
    """Iteration or time limit, numerical error or lack of progress."""

    @property
    def is_feasible(self) -> bool:
        """Whether the gains satisfy every LMI."""
        return self in (LmiStatus.SOLVED, LmiStatus.SOLVED_INACCURATE)

    def __str__(self) -> str:
        return self.value


class SearchOutcome(str, enum.Enum):
    """How a decay-rate search ended."""

    FOUND = "Found"
    """The largest rate was bracketed to the tolerance and a verified design solved below it."""
    AT_MAX_RATE = "AtMaxRate"
    """Even ``max_rate`` is feasible: the verified design is at (about) ``max_rate``."""
    NO_STABILISING_DESIGN = "NoStabilisingDesign"
    """Not even rate 0 is feasible: no stabilising design exists for these vertices."""
    DESIGN_FAILED = "DesignFailed"
    """A rate was bracketed but no design at or below it could be verified."""
    BUDGET_EXHAUSTED = "BudgetExhausted"
    """The solve budget ran out before the bracket closed; the design is the best verified one."""

    def __str__(self) -> str:
        return self.value


class SimStatus(str, enum.Enum):
    """How a simulation ended."""

    COMPLETED = "Completed"
    """Reached the horizon."""
    DIVERGED = "Diverged"
    """Stopped early: a non-finite state or one beyond the divergence bound."""
    LEFT_DOMAIN = "LeftDomain"
    """Stopped because the scheduling parameters left the TP model's domain (only when asked)."""

    def __str__(self) -> str:
        return self.value


class Observed(str, enum.Enum):
    """What a simulation showed from one initial state of a stability map."""

    CONVERGED = "converged"
    """Completed, and the state came within the convergence band of 0."""
    NOT_CONVERGED = "not_converged"
    """Completed without converging (slow, or a limit cycle)."""
    LEFT_DOMAIN = "left_domain"
    """Stopped because p left Omega (only with ``stop_outside_domain``)."""
    DIVERGED = "diverged"
    """Diverged."""

    def __str__(self) -> str:
        return self.value


__all__ = [
    "HullKind", "MaskSource", "Objective", "ObserverObjective", "DesignKind", "SearchMethod", "Scheduling", "SignModel",
    "Integrator", "WeightUpdate", "Relaxation", "LmiStatus", "SearchOutcome", "SimStatus", "Observed",
]
