"""How well, not only how fast: H-infinity (L2 gain) and H2 state feedback on vertex systems, and
the L2 gain of a given controller or observer-based loop (``tp_lmi::performance``).

The vertex systems get a disturbance input w and a performance output z::

    xdot = A(p) x + B(p) u + Bw(p) w,    z = Cz(p) x + Dzu(p) u + Dzw(p) w,    u = -F(p) x

each of ``Bw``, ``Cz``, ``Dzu``, ``Dzw`` one matrix (constant) or one per vertex. By default the
disturbance enters with the input (``Bw = B``) and ``z = (x, u)``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from . import _tpkit
from .exceptions import ShapeError
from .lmi import _output_stack, _relaxation, _stack
from .options import LmiStatus, Relaxation


@dataclass
class PerformanceDesign:
    """An H-infinity / H2 design or analysis.

    Attributes
    ----------
    kind : str
        ``"hinf"``, ``"h2"``, ``"hinf_analysis"``, ``"hinf_loop"`` or ``"region"``.
    status : LmiStatus
        Solved, or why not.
    bound : float or None
        The L2 gain bound gamma (H-infinity), the H2 norm bound sqrt(tr W) (H2), or the certified
        multiple t of x0 (region).
    gains : numpy.ndarray or None, shape (R, m, n)
        The state-feedback gains F_r (designed, or the analysed ones).
    X : numpy.ndarray or None
        The Lyapunov matrix P^-1 (n x n; 2n x 2n over (x, x - x_hat) for the observer loop).
    solver_status : str
        Clarabel's own status.
    """

    kind: str
    status: LmiStatus
    bound: Optional[float]
    gains: Optional[np.ndarray]
    X: Optional[np.ndarray]
    solver_status: str

    @property
    def success(self) -> bool:
        """Whether the LMIs were solved and verified."""
        return self.status in (LmiStatus.SOLVED, LmiStatus.SOLVED_INACCURATE)


def _channels(A, B, Bw, Cz, Dzu, Dzw):
    """The four channels as (R or 1, rows, cols) stacks, with the defaults filled in."""
    R, n, m = A.shape[0], A.shape[1], B.shape[2]
    bw = B if Bw is None else _stack("Bw", Bw)
    cz = np.vstack([np.eye(n), np.zeros((m, n))])[None] if Cz is None else _stack("Cz", Cz)
    nz, nw = cz.shape[1], bw.shape[2]
    if Dzu is None:
        if cz.shape[1] != n + m:
            raise ShapeError(f"give Dzu for a Cz of {cz.shape[1]} rows (the default Dzu = [0; I] fits z = (x, u))")
        dzu = np.vstack([np.zeros((n, m)), np.eye(m)])[None]
    else:
        dzu = _stack("Dzu", Dzu)
    dzw = np.zeros((1, nz, nw)) if Dzw is None else _stack("Dzw", Dzw)
    return [np.ascontiguousarray(x) for x in (bw, cz, dzu, dzw)]


def _run(kind, A, B, C, *, Bw=None, Cz=None, Dzu=None, Dzw=None, Q=None, R=None, F=None, K=None, pairs=True,
         relaxation=None, scaling=True) -> PerformanceDesign:
    A, B = _stack("A", A), _stack("B", B)
    Cs = _output_stack(C, A.shape[0], A.shape[1])
    if Q is not None or R is not None:
        if Q is None or R is None or any(v is not None for v in (Cz, Dzu, Dzw)):
            raise ShapeError("give Q and R together, and not with Cz, Dzu, Dzw")
        bw = np.eye(A.shape[1])[None] if Bw is None else _stack("Bw", Bw)
        chans = dict(bw=np.ascontiguousarray(bw), cz=None, dzu=None, dzw=None,
                     q=np.ascontiguousarray(np.atleast_2d(Q), dtype=float), r=np.ascontiguousarray(np.atleast_2d(R), dtype=float))
    else:
        bw, cz, dzu, dzw = _channels(A, B, Bw, Cz, Dzu, Dzw)
        chans = dict(bw=bw, cz=cz, dzu=dzu, dzw=dzw, q=None, r=None)
    d = _tpkit.performance(A, B, Cs, kind=kind, **chans, f=None if F is None else _stack("F", F),
                           k=None if K is None else _stack("K", K), pairs=bool(pairs),
                           relaxation=_relaxation(relaxation), scaling_on=bool(scaling))
    return PerformanceDesign(kind=kind, status=LmiStatus(d.status), bound=d.bound, gains=d.gains, X=d.x,
                             solver_status=d.solver_status)


def hinf_state_feedback(A, B, *, Bw=None, Cz=None, Dzu=None, Dzw=None, pairs: bool = True, relaxation: Relaxation | None = None,
                        scaling: bool = True) -> PerformanceDesign:
    """H-infinity state feedback: the vertex gains minimising the L2 gain bound gamma from w to z.

    The bounded real lemma on every vertex pair (Boyd et al. 1994, Sec. 7.5.1), with a decay
    margin of 2.5e-4 1/s that makes the loop strictly stable; gamma holds for every admissible
    p(t) (true-state scheduling).

    Parameters
    ----------
    A, B : array_like, shape (R, n, n) and (R, n, m)
        The vertex systems.
    Bw : array_like, optional
        (n, nw) or (R, n, nw). Default ``B`` (the disturbance enters with the input).
    Cz, Dzu, Dzw : array_like, optional
        The performance output z = Cz x + Dzu u + Dzw w. Default z = (x, u), Dzw = 0.
    pairs : bool
        Use the vertex-pair conditions (needed when B or the channels vary).
    relaxation : {None, "plain", "tuan"}
        How the pair conditions are written: Tanaka-Wang's plain pairs (default) or Tuan et al.'s
        (IEEE TFS 9(2), 2001), never more conservative.
    scaling : bool
        Solve in the equilibrated state scaling (gamma is invariant).

    Returns
    -------
    PerformanceDesign
        ``bound`` is gamma, ``gains`` the F_r.

    Raises
    ------
    ShapeError
        For channels that do not fit the vertex systems.

    Examples
    --------
    >>> import tpkit
    >>> d = tpkit.hinf_state_feedback([[[-1.0]]], [[[1.0]]])  # xdot = -x + u + w, z = (x, u)
    >>> round(d.bound, 3), round(float(d.gains[0, 0, 0]), 2)  # the optimum: 1/sqrt(2) at F = 1
    (0.707, 1.0)
    """
    return _run("hinf", A, B, None, Bw=Bw, Cz=Cz, Dzu=Dzu, Dzw=Dzw, pairs=pairs, relaxation=relaxation, scaling=scaling)


def h2_state_feedback(A, B, *, Bw=None, Cz=None, Dzu=None, Q=None, R=None, pairs: bool = True, relaxation: Relaxation | None = None,
                      scaling: bool = True) -> PerformanceDesign:
    """H2 (guaranteed quadratic cost) state feedback: minimise tr W (Boyd et al. 1994, Sec. 7.2).

    The H2 norm from w to z is below sqrt(tr W) at every frozen p. With cost matrices ``Q``,
    ``R`` the output is z = (Q^1/2 x, R^1/2 u) and ``Bw`` defaults to the identity: tr W bounds the
    cost integral of x'Qx + u'Ru summed over unit initial states.

    Parameters
    ----------
    A, B : array_like, shape (R, n, n) and (R, n, m)
        The vertex systems.
    Bw : array_like, optional
        Disturbance directions (default ``B``, or the identity with ``Q``/``R``).
    Cz, Dzu : array_like, optional
        The performance output z = Cz x + Dzu u (default z = (x, u)); not with ``Q``/``R``.
    Q, R : array_like, optional
        Cost matrices (Q >= 0, R > 0).
    pairs : bool
        Use the vertex-pair conditions.
    relaxation : {None, "plain", "tuan"}
        How the pair conditions are written: Tanaka-Wang's plain pairs (default) or Tuan et al.'s
        (IEEE TFS 9(2), 2001), never more conservative.
    scaling : bool
        Solve in the equilibrated state scaling.

    Returns
    -------
    PerformanceDesign
        ``bound`` is sqrt(tr W).

    Raises
    ------
    ShapeError
        For channels or cost matrices that do not fit.
    InvalidInputError
        For Q not >= 0 or R not > 0.

    Examples
    --------
    >>> import tpkit
    >>> d = tpkit.h2_state_feedback([[[-1.0]]], [[[1.0]]], Q=[[1.0]], R=[[1.0]])
    >>> round(d.bound ** 2, 3), round(float(d.gains[0, 0, 0]), 3)  # LQR: sqrt(2) - 1 both (+ the rate margin)
    (0.414, 0.414)
    """
    return _run("h2", A, B, None, Bw=Bw, Cz=Cz, Dzu=Dzu, Q=Q, R=R, pairs=pairs, relaxation=relaxation, scaling=scaling)


def hinf_analysis(A, B, F, *, Bw=None, Cz=None, Dzu=None, Dzw=None, pairs: bool = True, relaxation: Relaxation | None = None,
                  scaling: bool = True) -> PerformanceDesign:
    """The L2 gain bound gamma of given state-feedback gains F_r (u = -F(p) x).

    Parameters
    ----------
    A, B : array_like, shape (R, n, n) and (R, n, m)
        The vertex systems.
    F : array_like, shape (R, m, n)
        The vertex gains (a decay-rate design's ``controller.gains``, say).
    Bw, Cz, Dzu, Dzw : array_like, optional
        The channels, as in :func:`hinf_state_feedback`.
    pairs : bool
        Use the vertex-pair conditions.
    relaxation : {None, "plain", "tuan"}
        How the pair conditions are written: Tanaka-Wang's plain pairs (default) or Tuan et al.'s
        (IEEE TFS 9(2), 2001), never more conservative.
    scaling : bool
        Solve in the equilibrated state scaling.

    Returns
    -------
    PerformanceDesign

    Raises
    ------
    ShapeError
        For gains or channels that do not fit.
    """
    return _run("hinf_analysis", A, B, None, Bw=Bw, Cz=Cz, Dzu=Dzu, Dzw=Dzw, F=F, pairs=pairs, relaxation=relaxation, scaling=scaling)


def hinf_observer_loop(A, B, C, design, *, Bw=None, Cz=None, Dzu=None, Dzw=None, pairs: bool = True, relaxation: Relaxation | None = None,
                       scaling: bool = True) -> PerformanceDesign:
    """The L2 gain bound gamma of an observer-based TP loop (paper eqs. 25-26) from w to z.

    Analysed in (x, e), e = x - x_hat, over every vertex pair of plant and gains, with
    true-state scheduling; the observer does not see w. With an H-infinity state feedback as the
    controller this is the gamma of an observer-based H-infinity design built by separation: a
    valid bound of the loop as it runs, needing no structure of B, C or D.

    Parameters
    ----------
    A, B, C : array_like
        The vertex systems (R, n, n), (R, n, m), (R, q, n) or one (q, n).
    design : Synthesis
        An output-feedback design with controller and observer gains.
    Bw, Cz, Dzu, Dzw : array_like, optional
        The channels, as in :func:`hinf_state_feedback` (z = (x, u) by default).
    pairs : bool
        Use the vertex-pair conditions.
    relaxation : {None, "plain", "tuan"}
        How the pair conditions are written: Tanaka-Wang's plain pairs (default) or Tuan et al.'s
        (IEEE TFS 9(2), 2001), never more conservative.
    scaling : bool
        Solve in a balanced scaling of the loop.

    Returns
    -------
    PerformanceDesign
        ``X`` is 2n x 2n.

    Raises
    ------
    ShapeError
        When the design lacks controller or observer gains, or sizes disagree.
    """
    F, K = getattr(design, "controller_gains", None), getattr(design, "observer_gains", None)
    if F is None or K is None:
        raise ShapeError("the observer-based loop needs a design with controller and observer gains")
    return _run("hinf_loop", A, B, C, Bw=Bw, Cz=Cz, Dzu=Dzu, Dzw=Dzw, F=F, K=K, pairs=pairs, relaxation=relaxation, scaling=scaling)


def state_feedback_for_region(A, B, *, box, x0, decay_rate: float = 0.0, input_bound=None,
                              pairs: bool = True, relaxation: Relaxation | None = None) -> PerformanceDesign:
    """State-feedback gains whose invariant ellipsoid inside Omega certifies the largest multiple
    t * x0 of an initial state (``tp_lmi::state_feedback_for_region``).

    max t subject to the decay conditions on every vertex pair, the ellipsoid inside the faces
    ``box`` (and |u_j| <= ``input_bound[j]`` on it) and t * x0 inside it: t >= 1 certifies x0.

    Parameters
    ----------
    A, B : array_like, shape (R, n, n) and (R, n, m)
        The vertex systems.
    box : sequence of (int, float, float)
        (state, lo, hi) for each scheduling parameter that is a state (lo < 0 < hi).
    x0 : array_like, shape (n,)
        The initial state to certify.
    decay_rate : float
        The decay rate V must have on the ellipsoid.
    input_bound : sequence of float, optional
        One bound per input.
    pairs : bool
        Use the vertex-pair conditions.
    relaxation : {None, "plain", "tuan"}
        How the pair conditions are written: Tanaka-Wang's plain pairs (default) or Tuan et al.'s
        (IEEE TFS 9(2), 2001), never more conservative.

    Returns
    -------
    PerformanceDesign
        ``bound`` is t, ``gains`` the F_r, ``X`` the ellipsoid {x' X^-1 x <= 1}.

    Raises
    ------
    InvalidInputError
        For faces that do not contain 0, a zero x0, or bad bounds.

    Examples
    --------
    >>> import tpkit
    >>> d = tpkit.state_feedback_for_region([[[1.0]]], [[[1.0]]], box=[(0, -1.0, 1.0)], x0=[1.0], input_bound=[3.0])
    >>> round(d.bound, 4)  # |x| <= 1 itself: any gain in (1, 3] certifies it
    1.0
    """
    A, B = _stack("A", A), _stack("B", B)
    d = _tpkit.region_design(A, B, faces=[(int(i), float(lo), float(hi)) for i, lo, hi in box],
                             x0=[float(v) for v in np.ravel(x0)], decay_rate=float(decay_rate),
                             input_bound=None if input_bound is None else [float(v) for v in np.ravel(input_bound)],
                             pairs=bool(pairs), relaxation=_relaxation(relaxation))
    return PerformanceDesign(kind="region", status=LmiStatus(d.status), bound=d.bound, gains=d.gains, X=d.x,
                             solver_status=d.solver_status)


@dataclass(frozen=True)
class InvariantEllipsoid:
    """An invariant ellipsoid E = {x' X^-1 x <= 1} of a TP state-feedback loop inside Omega.

    Attributes
    ----------
    status : LmiStatus
        Whether it was found (only ``SOLVED`` and ``SOLVED_INACCURATE`` carry one).
    X : numpy.ndarray
        The ellipsoid's matrix (n x n).
    scale : float
        The largest beta with beta * x0 in E (0 without a certificate): x0 is certified when
        ``scale >= 1``.
    reference_scale : float
        The objective: the largest t with X >= t R for the reference shape R of x0
        (``tp_lmi::invariant``).
    """

    status: LmiStatus
    X: np.ndarray
    scale: float
    reference_scale: float

    @property
    def success(self) -> bool:
        """Whether an ellipsoid was certified."""
        return self.status.is_feasible


def state_feedback_ellipsoid(A, B, F, *, box, x0, decay_rate: float = 0.0, input_bound=None,
                             relaxation: Relaxation | None = None) -> InvariantEllipsoid:
    """The largest invariant ellipsoid of the loop u = -F(p) x inside Omega's state faces,
    enlarged towards x0 (``tp_lmi::state_feedback_ellipsoid``; Boyd et al. 1994, Sec. 5.2).

    Invariant for every vertex pair A_r - B_r F_s at ``decay_rate`` (plus the rate margin), inside
    the faces ``box`` and, with ``input_bound``, with |u_j| <= ``input_bound[j]`` on it; checked on
    its own terms and shrunk exactly onto the faces after the solve.

    Parameters
    ----------
    A, B : array_like, shape (R, n, n) and (R, n, m)
        The vertex systems.
    F : array_like, shape (R, m, n)
        The controller's vertex gains (u = -F(p) x).
    box : sequence of (int, float, float)
        (state, lo, hi) for each scheduling parameter that is a state (lo < 0 < hi).
    x0 : array_like, shape (n,)
        The direction to enlarge E towards (the initial state to certify).
    decay_rate : float
        The decay rate V must have on E.
    input_bound : sequence of float, optional
        One bound per input.
    relaxation : {None, "plain", "tuan"}
        How the pair conditions are written (Tuan et al. 2001: never more conservative).

    Returns
    -------
    InvariantEllipsoid

    Raises
    ------
    InvalidInputError
        For faces that do not contain 0, a zero x0, or shapes that disagree.

    Examples
    --------
    >>> import tpkit
    >>> e = tpkit.state_feedback_ellipsoid([[[1.0]]], [[[1.0]]], [[[3.0]]], box=[(0, -1.0, 1.0)], x0=[0.5])
    >>> e.success, round(e.scale, 4)  # a stable scalar loop: E is the face |x| <= 1, twice x0
    (True, 2.0)
    """
    A, B, F = _stack("A", A), _stack("B", B), _stack("F", F)
    st, X, scale, ref = _tpkit.state_feedback_ellipsoid(
        A, B, F, faces=[(int(i), float(lo), float(hi)) for i, lo, hi in box], x0=[float(v) for v in np.ravel(x0)],
        decay_rate=float(decay_rate), input_bound=None if input_bound is None else [float(v) for v in np.ravel(input_bound)],
        relaxation=_relaxation(relaxation))
    return InvariantEllipsoid(status=LmiStatus(st), X=X, scale=scale, reference_scale=ref)


__all__ = ["PerformanceDesign", "hinf_state_feedback", "h2_state_feedback", "hinf_analysis", "hinf_observer_loop",
           "state_feedback_for_region", "InvariantEllipsoid", "state_feedback_ellipsoid"]
