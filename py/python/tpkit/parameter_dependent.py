"""State feedback with a parameter-dependent (fuzzy) Lyapunov function.

One common quadratic Lyapunov function caps the decay rate a polytopic design can guarantee.
``V = x' (sum_l wbar_l(p) P_l) x`` moves with the weights and can do better when they change
slowly: the design needs bounds ``|d wbar_l / dt| <= phi_l``, which
:func:`lyapunov_dependence` computes from the TP model and bounds on ``|dp_n/dt|``. The LMIs
are those of Mozelli, Palhares & Avellar (Information Sciences 179(8), 2009; after Tanaka, Hori
& Wang, IEEE TFS 11(4), 2003) with a decay rate; the gains are blended by the model's weights
like every tpkit controller (a PDC law), and the guarantee holds along every trajectory whose
weights obey the rate bounds.

Where the bounds come from: a parameter held constant in a run (the wing's airspeed) has rate 0
and costs nothing; a parameter that is a state (the wing's pitch) is bounded by the rate state's
range in Omega; a parameter whose rate is an acceleration needs a bound over the region the
trajectories stay in. A guarantee with such bounds is regional: it holds while they hold.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from . import _tpkit
from .exceptions import InvalidInputError
from .lmi import Synthesis, _output_stack, _relaxation, _stack, _synthesis
from .options import LmiStatus, Relaxation

FinslerRate = _tpkit.FinslerRate


@dataclass(frozen=True)
class LyapunovDependence:
    """How the Lyapunov matrix depends on the weights.

    Vertex ``r`` uses ``P[assignment[r]]``; the weight of ``P_l`` (the sum of its vertices'
    weights) changes at most at the rate ``rate_bounds[l]``.

    Attributes
    ----------
    assignment : numpy.ndarray of int, shape (R,)
        The Lyapunov matrix of every vertex, in 0..L-1.
    rate_bounds : numpy.ndarray, shape (L,)
        phi_l >= 0, 1/s.
    modes : tuple of int or None
        The TP model's modes the function depends on, when built by :func:`lyapunov_dependence`.

    Examples
    --------
    >>> import tpkit
    >>> d = tpkit.LyapunovDependence.per_vertex([0.5, 0.5, 1.0])
    >>> d.assignment.tolist(), d.groups
    ([0, 1, 2], 3)
    """

    assignment: np.ndarray
    rate_bounds: np.ndarray
    modes: Optional[tuple] = None

    @classmethod
    def common(cls, vertices: int) -> "LyapunovDependence":
        """One matrix for every vertex: a common quadratic Lyapunov function.

        Parameters
        ----------
        vertices : int
            R, the number of vertex systems.

        Returns
        -------
        LyapunovDependence

        Examples
        --------
        >>> import tpkit
        >>> tpkit.LyapunovDependence.common(4).groups
        1
        """
        return cls(np.zeros(int(vertices), dtype=int), np.zeros(1), ())

    @classmethod
    def per_vertex(cls, rate_bounds) -> "LyapunovDependence":
        """One matrix per vertex, with the vertex weights' rate bounds.

        Parameters
        ----------
        rate_bounds : array_like, shape (R,)
            |dw_r/dt| <= rate_bounds[r], 1/s.

        Returns
        -------
        LyapunovDependence

        Examples
        --------
        >>> import tpkit
        >>> tpkit.LyapunovDependence.per_vertex([0.0, 0.0]).assignment.tolist()
        [0, 1]
        """
        phi = np.asarray(rate_bounds, dtype=float).ravel()
        return cls(np.arange(phi.size), phi)

    @property
    def groups(self) -> int:
        """L, the number of Lyapunov matrices."""
        return int(np.asarray(self.rate_bounds).size)

    def _native(self) -> dict:
        a = np.asarray(self.assignment)
        if a.ndim != 1 or not np.issubdtype(a.dtype, np.integer) or (a < 0).any():
            raise InvalidInputError(f"assignment must be a 1-D array of non-negative integers, got {a!r}")
        return dict(assignment=[int(v) for v in a], rate_bounds=[float(v) for v in np.asarray(self.rate_bounds, dtype=float).ravel()])


def lyapunov_dependence(model, parameter_rates: Sequence[float], *, modes: Sequence[int] | None = None) -> LyapunovDependence:
    """The Lyapunov weights of a convex TP model over some modes, with their rate bounds.

    ``wbar_l(p) = prod_{n in modes} w_{n, i_n}(p_n)`` and
    ``phi_l = sum_n rho_n max|w'_{n,i_n}| prod_{m != n} max|w_{m,i_m}|`` with the slopes of the
    interpolated weights over every grid cell (exact for the weights a controller uses).

    Parameters
    ----------
    model : TPModel
        A convex TP model (its weights sum to one: apply a hull first).
    parameter_rates : sequence of float, length N
        rho_n >= 0, bounds on |dp_n/dt| (entries of modes not in ``modes`` are not read and may
        be ``inf``).
    modes : sequence of int, optional
        The modes the Lyapunov function depends on (default: all).

    Returns
    -------
    LyapunovDependence

    Raises
    ------
    InvalidInputError
        For a bad mode, a bad rate or weights that are not sum-normalised.

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> f = lambda p: np.array([[0.0, 1.0, 0.0], [-1.0 - p[0], -1.0, 1.0]])
    >>> tp = tpkit.transform(f, [(0.0, 1.0)], 11).hull("snnn")
    >>> d = tpkit.lyapunov_dependence(tp, [2.0])
    >>> d.groups, bool(d.rate_bounds.max() > 0)
    (2, True)
    """
    rates = [float(v) for v in parameter_rates]
    chosen = list(range(model.nparams)) if modes is None else [int(m) for m in modes]
    got, assignment, bounds = model._native.weight_rates(chosen, rates)
    return LyapunovDependence(np.asarray(assignment, dtype=int), np.asarray(bounds, dtype=float), tuple(got))


def _dependence(dependence) -> dict:
    if not isinstance(dependence, LyapunovDependence):
        raise InvalidInputError(f"dependence must be a tpkit.LyapunovDependence, got {type(dependence).__name__}")
    return dependence._native()


def parameter_dependent_state_feedback(A, B, decay_rate: float, *, dependence: LyapunovDependence, finsler: float = 0.01,
                                       pairs: bool = True, relaxation: Relaxation | None = None, scaling: bool = True,
                                       model=None) -> Synthesis:
    """Decay-rate state feedback with a parameter-dependent Lyapunov function.

    Parameters
    ----------
    A, B : array_like
        Vertex matrices, shapes (R, n, n) and (R, n, m).
    decay_rate : float
        alpha >= 0, 1/s: V decays at least like exp(-2 alpha t) while the rate bounds hold.
    dependence : LyapunovDependence
        Which matrix every vertex uses and the rate bounds of their weights.
    finsler : float
        mu > 0, the scale of Finsler's multiplier, s (search it with
        :func:`max_parameter_dependent_rate`).
    pairs : bool
        Impose the vertex-pair conditions.
    relaxation : {None, "plain", "tuan"}
        How the pair conditions are written.
    scaling : bool
        Apply the exact power-of-two state scaling first.
    model : TPModel, optional
        Bind the design to the model the vertices came from.

    Returns
    -------
    Synthesis
        With ``controller`` only; its ``lyapunov`` is the stack of P_l, (L, n, n).

    Raises
    ------
    InvalidInputError
        For bad shapes, settings or dependence.

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> A = np.array([[[0.0, 1.0], [1.0, 0.0]], [[0.0, 1.0], [2.0, 0.0]]]); B = np.array([[[0.0], [1.0]]] * 2)
    >>> s = tpkit.parameter_dependent_state_feedback(A, B, 1.0, dependence=tpkit.LyapunovDependence.per_vertex([0.5, 0.5]))
    >>> s.success, s.controller.lyapunov.shape
    (True, (2, 2, 2))
    """
    A, B = _stack("A", A), _stack("B", B)
    C = _output_stack(None, A.shape[0], A.shape[1])
    d = _tpkit.parameter_dependent(A, B, C, float(decay_rate), **_dependence(dependence), finsler=float(finsler),
                                   pairs=bool(pairs), relaxation=_relaxation(relaxation), scaling_on=bool(scaling))
    return _synthesis(d, A, B, C, bool(pairs), model)


@dataclass
class ParameterDependentRate:
    """The result of :func:`max_parameter_dependent_rate`.

    Attributes
    ----------
    rate : float or None
        The largest verified decay rate over all Finsler scales (None: no design).
    design : Synthesis
        The design at ``rate`` (its controller's ``lyapunov_dependence`` holds the mu it used).
    per_finsler : list of FinslerRate
        What every mu gave, in the order tried (``complete`` False: stopped once it could not
        beat an earlier mu).
    solves : int
        Clarabel solves in all.
    seconds : float
        Wall time.
    """

    rate: Optional[float]
    design: Synthesis
    per_finsler: list
    solves: int
    seconds: float

    @property
    def success(self) -> bool:
        """Whether a verified design was found."""
        return self.rate is not None and self.design.success


def max_parameter_dependent_rate(A, B, *, dependence: LyapunovDependence,
                                 finsler: Sequence[float] = (1e-4, 1e-3, 1e-2, 1e-1, 1.0), refine: bool = True,
                                 tol: float = 1e-3, max_rate: float = 1e3, pairs: bool = True,
                                 relaxation: Relaxation | None = None, scaling: bool = True, model=None) -> ParameterDependentRate:
    """The largest decay rate with a parameter-dependent Lyapunov function.

    For the first mu a bisection on the verified design; every later mu is first tried just
    above the best rate so far and searched only if it beats it; with ``refine`` the geometric
    midpoints between the best mu and its neighbours follow.

    Parameters
    ----------
    A, B : array_like
        Vertex matrices, shapes (R, n, n) and (R, n, m).
    dependence : LyapunovDependence
        Which matrix every vertex uses and the rate bounds of their weights.
    finsler : sequence of float
        The Finsler scales mu tried, s.
    refine : bool
        Refine mu once around the best.
    tol : float
        Tolerance of the rate, relative to max(1, rate).
    max_rate : float
        Upper end of the search, 1/s.
    pairs, relaxation, scaling, model
        As in :func:`parameter_dependent_state_feedback`.

    Returns
    -------
    ParameterDependentRate

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> A = np.array([[[0.0, 1.0], [1.0, 0.0]], [[0.0, 1.0], [2.0, 0.0]]]); B = np.array([[[0.0], [1.0]]] * 2)
    >>> r = tpkit.max_parameter_dependent_rate(A, B, dependence=tpkit.LyapunovDependence.common(2), max_rate=5.0)
    >>> r.success, r.rate >= 5.0 - 1e-2
    (True, True)
    """
    A, B = _stack("A", A), _stack("B", B)
    C = _output_stack(None, A.shape[0], A.shape[1])
    rep, ctrl = _tpkit.parameter_dependent_search(A, B, C, **_dependence(dependence),
                                                  finsler=[float(m) for m in finsler], refine=bool(refine), tol=float(tol),
                                                  max_rate=float(max_rate), pairs=bool(pairs), relaxation=_relaxation(relaxation),
                                                  scaling_on=bool(scaling))
    status = LmiStatus.INFEASIBLE if ctrl is None else LmiStatus(ctrl.status)
    message = f"parameter-dependent rate search: {rep.rate} after {rep.solves} solves"
    syn = _synthesis((status.value, None, message, ctrl, None), A, B, C, bool(pairs), model)
    return ParameterDependentRate(rate=rep.rate, design=syn, per_finsler=rep.per_finsler, solves=rep.solves, seconds=rep.seconds)


__all__ = ["LyapunovDependence", "lyapunov_dependence", "parameter_dependent_state_feedback", "ParameterDependentRate",
           "max_parameter_dependent_rate", "FinslerRate"]
