"""LMI synthesis on polytopic (TP) models: the paper's Theorem 1 and its companions.

Every design returns a :class:`Synthesis`: its status (an :class:`~tpkit.LmiStatus`), the
controller and observer halves (:class:`DesignPart`: gains, Lyapunov matrix, bound,
verification) and the fingerprint of the vertex systems it was designed on, so that it is never
combined with another model's vertices by mistake.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Optional

import numpy as np

from . import _tpkit
from .exceptions import DesignMismatchError, InvalidInputError, ShapeError, SolverError
from .options import DesignKind, LmiStatus, Objective, ObserverObjective, Relaxation, SearchMethod, SearchOutcome

DesignPart = _tpkit.DesignPart
Verification = _tpkit.Verification
BlockCheck = _tpkit.BlockCheck
SearchStep = _tpkit.SearchStep


def _stack(name: str, x) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=float)
    if a.ndim == 2:
        a = a[None]
    if a.ndim != 3:
        raise ShapeError(f"{name} must have shape (R, rows, cols) (or one matrix), got {a.shape}")
    return a


def _output_stack(C, vertices: int, n_states: int) -> np.ndarray:
    """C as an (R, q, n) stack: one constant (q, n) matrix is used at every vertex."""
    if C is None:
        return np.broadcast_to(np.eye(n_states), (vertices, n_states, n_states)).copy()
    c = np.asarray(C, dtype=float)
    if c.ndim == 2:
        c = np.broadcast_to(c, (vertices,) + c.shape)
    c = _stack("C", c)
    if c.shape[0] != vertices:
        raise ShapeError(f"C has {c.shape[0]} vertices, A has {vertices}: give one matrix or one per vertex")
    return np.ascontiguousarray(c)


class VertexSystems(tuple):
    """The vertex systems (A_r, B_r, C_r) of a TP model, in its vertex order.

    A 3-tuple, so ``A, B, C = vertex_systems(...)`` works; ``model`` is the TP model they came
    from and ``fingerprint`` identifies the vertex data (see :attr:`Synthesis.fingerprint`).
    """

    def __new__(cls, A: np.ndarray, B: np.ndarray, C: np.ndarray, model=None):
        self = super().__new__(cls, (A, B, C))
        self.model = model
        return self

    @property
    def A(self) -> np.ndarray:
        """A_r, shape (R, n, n)."""
        return self[0]

    @property
    def B(self) -> np.ndarray:
        """B_r, shape (R, n, m)."""
        return self[1]

    @property
    def C(self) -> np.ndarray:
        """C_r, shape (R, q, n)."""
        return self[2]

    @property
    def fingerprint(self) -> str:
        """16 hex digits identifying the vertex data and its order."""
        return _tpkit.fingerprint(self[0], self[1], self[2])


def vertex_systems(model, n_states: int, n_inputs: int, C=None) -> VertexSystems:
    """The (A, B, C) vertex stacks of a TP model whose S(p) is [A B] or [A B; C D].

    Parameters
    ----------
    model : TPModel
        The (convex) TP model.
    n_states, n_inputs : int
        n and m: S(p) has n + m columns.
    C : array_like, optional
        The output matrix: one (q, n) matrix or one per vertex (R, q, n). Needed when S(p)
        holds only [A B]; otherwise C_r is read from the rows below A.

    Returns
    -------
    VertexSystems
        ``(A, B, C, model)`` with shapes (R, n, n), (R, n, m), (R, q, n).

    Raises
    ------
    ShapeError
        When the columns of S(p) are not n + m, or C is missing or of the wrong shape.
    """
    v = np.asarray(model.vertices)
    rows, cols = v.shape[1:]
    if cols != n_states + n_inputs:
        raise ShapeError(f"S(p) has {cols} columns, expected n_states + n_inputs = {n_states + n_inputs}")
    A = np.ascontiguousarray(v[:, :n_states, :n_states])
    B = np.ascontiguousarray(v[:, :n_states, n_states:])
    if C is None:
        if rows == n_states:
            raise ShapeError("S(p) holds only [A B]: pass the constant output matrix C")
        Cs = np.ascontiguousarray(v[:, n_states:, :n_states])
    else:
        Cs = _output_stack(C, v.shape[0], n_states)
    return VertexSystems(A, B, Cs, model)


@dataclass
class Synthesis:
    """The result of an LMI design.

    ``success`` is the one boolean to check: True only when the LMIs were solved and every
    block passed the independent verification (``status`` ``SOLVED`` or ``SOLVED_INACCURATE``).
    Infeasible LMIs are an outcome, not an exception: :meth:`ensure_success` raises for callers
    who want one.

    Attributes
    ----------
    status : LmiStatus
        The overall status (the failing half's when one failed).
    message : str
        One line: what was solved, or which half failed and where.
    controller, observer : DesignPart or None
        The halves designed: status, rates, ``gains`` (F_r: (R, m, n); K_r: (R, n, q)),
        ``lyapunov``, ``bound``, ``verification``.
    fingerprint : str
        Of the vertex systems (A_r, B_r, C_r) designed on, in their order.
    pairs : bool
        Whether the vertex-pair conditions were imposed. Without them the LMIs are necessary
        but not sufficient for the scheduled closed loop: ``guaranteed`` is then False.
    failed_part : str or None
        "controller" or "observer" when one half failed.
    C : numpy.ndarray
        The output matrices used, (R, q, n).
    model : TPModel or None
        The TP model the design is bound to (for :meth:`controller_gain`, :meth:`observer_gain`
        and the simulations); see :meth:`bind`.
    model_info : dict or None
        The ranks, grid sizes and hull kinds of the model it was designed on, when known.
    """

    status: LmiStatus
    message: str
    controller: Optional[DesignPart]
    observer: Optional[DesignPart]
    fingerprint: str
    pairs: bool = True
    failed_part: Optional[str] = None
    C: Optional[np.ndarray] = None
    model: object = field(default=None, repr=False)
    model_info: Optional[dict] = None
    replaced_gains: Optional[tuple] = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        """Whether the LMIs were solved and verified (usable gains); False once the gains were
        replaced by :meth:`with_gains`."""
        return LmiStatus(self.status).is_feasible and self.replaced_gains is None

    def with_gains(self, controller=None, observer=None) -> "Synthesis":
        """A copy whose gains are replaced (for experiments: a detuned or perturbed controller).

        The copy keeps the fingerprint, so it runs on the same model, but it is no longer the
        verified design: its ``success`` and ``guaranteed`` are False.

        Parameters
        ----------
        controller : array_like, optional
            F_r, shape (R, m, n) (default: keep).
        observer : array_like, optional
            K_r, shape (R, n, q) (default: keep).

        Returns
        -------
        Synthesis
        """
        F = self.controller_gains if controller is None else np.asarray(controller, dtype=float)
        K = self.observer_gains if observer is None else np.asarray(observer, dtype=float)
        for name, new, old in (("controller", F, self.controller_gains), ("observer", K, self.observer_gains)):
            if new is not None and old is not None and np.shape(new) != np.shape(old):
                raise ShapeError(f"{name} gains must keep their shape {np.shape(old)}, got {np.shape(new)}")
        return replace(self, replaced_gains=(F, K), message=self.message + " (gains replaced: not the verified design)")

    @property
    def guaranteed(self) -> bool:
        """Whether the polytopic guarantee holds: ``success`` with the pair conditions imposed."""
        return self.success and self.pairs

    @property
    def controller_gains(self) -> np.ndarray | None:
        """F_r, shape (R, m, n), when the controller was solved (``u = -F(p) x_hat``)."""
        if self.replaced_gains is not None:
            return self.replaced_gains[0]
        return None if self.controller is None else self.controller.gains

    @property
    def observer_gains(self) -> np.ndarray | None:
        """K_r, shape (R, n, q), when the observer was solved."""
        if self.replaced_gains is not None:
            return self.replaced_gains[1]
        return None if self.observer is None else self.observer.gains

    @property
    def input_bound(self) -> float | None:
        """The controller's input bound mu, when minimised."""
        return None if self.controller is None else self.controller.bound

    @property
    def observer_gain_bound(self) -> float | None:
        """The observer's gain bound kappa (||K_r|| <= kappa), when minimised."""
        return None if self.observer is None else self.observer.bound

    @property
    def verification(self) -> dict:
        """The :class:`Verification` of each half designed, by part name."""
        return {p.part: p.verification for p in (self.controller, self.observer) if p is not None}

    def ensure_success(self) -> "Synthesis":
        """This design, or :class:`SolverError` when it is not usable.

        Raises
        ------
        SolverError
            Unless the LMIs were solved and verified.
        """
        if not self.success:
            raise SolverError(f"LMIs not solved: {self.status} ({self.message})")
        return self

    def bind(self, model, C=None) -> "Synthesis":
        """This design bound to ``model``, after checking it was designed on its vertices.

        Parameters
        ----------
        model : TPModel
            The TP model whose vertex systems the gains belong to.
        C : array_like, optional
            Its output matrix, when S(p) holds only [A B] (default: the one designed with).

        Returns
        -------
        Synthesis
            A copy with ``model`` set.

        Raises
        ------
        DesignMismatchError
            When the model's vertex systems (in its vertex order) are not those designed on.
        """
        n, m = self._sizes()
        return self._bind(model, n, m, C)

    def _bind(self, model, n: int, m: int, C=None) -> "Synthesis":
        vs = vertex_systems(model, n, m, self.C[0] if C is None and self.C is not None else C)
        if vs.fingerprint != self.fingerprint:
            raise DesignMismatchError(
                f"the design was made on vertex systems {self.fingerprint}, this model's are {vs.fingerprint} "
                f"(ranks {model.ranks}, hull {model.hull_kinds}): the gains belong to other vertices or another vertex order"
                + ("" if self.model_info is None else f"; designed on ranks {self.model_info['ranks']}, hull {self.model_info['hull']}"))
        return replace(self, model=model)

    def controller_gain(self, p) -> np.ndarray:
        """The scheduled controller gain F(p) = sum_r w_r(p) F_r of the bound model.

        Parameters
        ----------
        p : array_like, shape (N,)
            The scheduling parameters.

        Returns
        -------
        numpy.ndarray, shape (m, n)

        Raises
        ------
        InvalidInputError
            When the design is not bound to a model (:meth:`bind`) or has no controller.
        """
        return self._scheduled(self.controller_gains, "controller", p)

    def observer_gain(self, p) -> np.ndarray:
        """The scheduled observer gain K(p) = sum_r w_r(p) K_r of the bound model.

        Parameters
        ----------
        p : array_like, shape (N,)
            The scheduling parameters.

        Returns
        -------
        numpy.ndarray, shape (n, q)
        """
        return self._scheduled(self.observer_gains, "observer", p)

    def to_iosystem(self, model=None, *, schedule_states=None, fixed_params=None, C=None, name: str = "tp_controller"):
        """The TP observer and controller as a python-control ``NonlinearIOSystem``.

        States x_hat (n), input the measurement y (q), output u = -F(p) x_hat (m), with
        ``x_hat' = A(p) x_hat + B(p) u + K(p) (y - C x_hat)`` and p from the estimate (the only
        state a controller has): connect it to your plant with ``control.interconnect``.

        Parameters
        ----------
        model : TPModel, optional
            The model to bind to (default: the bound one).
        schedule_states : sequence of int, optional
            The estimate's index of each parameter that is not fixed (default 0, 1, ...).
        fixed_params : dict, optional
            Parameters held constant, by parameter index.
        C : array_like, optional
            The measured output matrix (default: the design's).
        name : str
            The system's name in an interconnection.

        Returns
        -------
        control.NonlinearIOSystem

        Raises
        ------
        ImportError
            With an install hint when python-control is not installed.
        DesignMismatchError
            When ``model``'s vertices are not the design's.
        """
        from .interop import python_control
        from .sim import _sources

        control = python_control("to_iosystem")

        bound = self if model is None and self.model is not None else self.bind(model if model is not None else self.model, C=C)
        tp = bound.model
        F, K = bound.controller_gains, bound.observer_gains
        n, m, q = F.shape[2], F.shape[1], K.shape[2]
        Cm = np.atleast_2d(bound.C[0] if C is None else np.asarray(C, dtype=float))
        V = np.asarray(tp.vertices)
        A, B = V[:, :n, :n], V[:, :n, n:n + m]
        states, values = _sources(tp, n, schedule_states, fixed_params)

        def weights(xh):
            p = [values[k] if s is None else float(xh[s]) for k, s in enumerate(states)]
            return tp.vertex_weights(p, clamp=True)

        def control_law(xh, w):
            return -np.tensordot(w, F, axes=1) @ xh

        def update(t, xh, y, params):
            w = weights(xh)
            u = control_law(xh, w)
            return np.tensordot(w, A, axes=1) @ xh + np.tensordot(w, B, axes=1) @ u + np.tensordot(w, K, axes=1) @ (np.atleast_1d(y) - Cm @ xh)

        def output(t, xh, y, params):
            return control_law(xh, weights(xh))

        return control.nlsys(update, output, states=n, inputs=[f"y[{i}]" for i in range(q)],
                             outputs=[f"u[{j}]" for j in range(m)], name=name)

    def save(self, path) -> None:
        """Writes the design to a file (JSON, format ``tpkit.design``).

        Read it with :func:`tpkit.load`. The bound model is not saved: bind the loaded design
        again (its fingerprint is checked then).

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.
        """
        info = None if self.model_info is None else (self.model_info["ranks"], self.model_info["grid"], self.model_info["hull"])
        _tpkit.save_design(str(path), fingerprint=self.fingerprint, status=str(self.status), message=self.message,
                           pairs=self.pairs, controller=self.controller, observer=self.observer, model=info,
                           c=None if self.C is None else np.ascontiguousarray(self.C, dtype=float))

    def _sizes(self) -> tuple[int, int]:
        if self.controller_gains is not None:
            _, m, n = self.controller_gains.shape
            return n, m
        if self.observer_gains is not None:
            raise InvalidInputError("an observer-only design has no input count: use vertex_systems and compare fingerprints")
        raise InvalidInputError(f"the design has no gains ({self.status}): nothing to bind")

    def _scheduled(self, gains, part: str, p) -> np.ndarray:
        if gains is None:
            raise InvalidInputError(f"the design has no {part} gains ({self.status})")
        if self.model is None:
            raise InvalidInputError("the design is not bound to a model: design.bind(model) first (or design with model=...)")
        w = self.model.vertex_weights(p)
        return np.tensordot(w, gains, axes=1)

    def __repr__(self) -> str:
        return f"Synthesis(status={str(self.status)!r}, success={self.success}, fingerprint={self.fingerprint!r})"


def _phi(objective: str, initial_state_bound):
    """The one rule for the state bound phi: ``min_input`` bounds the input for
    ||x(0)|| <= phi, with phi = 1 unless given; ``feasibility`` uses phi only when given."""
    if objective == "min_input" and initial_state_bound is None:
        return 1.0
    return None if initial_state_bound is None else float(initial_state_bound)


def _info(model) -> dict | None:
    if model is None:
        return None
    return {"ranks": list(model.ranks), "grid": [len(model.grid_points(n)) for n in range(model.nparams)], "hull": model.hull_kinds}


def _synthesis(parts, A, B, C, pairs: bool, model) -> Synthesis:
    status, failed, message, ctrl, obs = parts
    if not pairs:
        message += " (pair conditions off: no guarantee for the scheduled loop)"
    s = Synthesis(status=LmiStatus(status), message=message, controller=ctrl, observer=obs,
                  fingerprint=_tpkit.fingerprint(A, B, C), pairs=pairs, failed_part=failed, C=C, model_info=_info(model))
    # The sizes come from the vertex data, so a design whose controller failed (no gains) is
    # still bound and returned as the outcome it is.
    return s if model is None else s._bind(model, A.shape[1], B.shape[2])


@dataclass(frozen=True)
class PoleRegion:
    """Where every frozen closed loop's poles must lie, besides Re z < -alpha.

    The intersection of the regions that are set, imposed as LMI regions (Chilali & Gahinet,
    IEEE TAC 41(3), 1996) over every vertex and vertex pair with the design's common Lyapunov
    matrix, so that every blend A(w) - B(w) F(w) (or A(w) - K(w) C(w)) has its poles inside.

    Attributes
    ----------
    disk : tuple of float, optional
        ``(center, radius)``: |z - center| < radius (center real).
    min_damping : float, optional
        zeta in (0, 1]: every pole's damping ratio is at least zeta.
    max_speed : float, optional
        h > 0: Re z > -h, no pole faster than h (keeps gains and control effort moderate).

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> A = np.array([[[0.0, 1.0], [0.0, 0.0]]]); B = np.array([[[0.0], [1.0]]])
    >>> region = tpkit.PoleRegion(min_damping=0.7, max_speed=5.0)
    >>> s = tpkit.state_feedback(A, B, 0.5, pole_region=region)
    >>> poles = np.linalg.eigvals(A[0] - B[0] @ s.controller_gains[0])
    >>> bool(all(region.contains(z) and z.real < -0.5 for z in poles))
    True
    """

    disk: Optional[tuple] = None
    min_damping: Optional[float] = None
    max_speed: Optional[float] = None

    def contains(self, z: complex) -> bool:
        """Whether a complex number lies in the (open) region.

        Parameters
        ----------
        z : complex
            The point (a pole).

        Returns
        -------
        bool

        Examples
        --------
        >>> import tpkit
        >>> r = tpkit.PoleRegion(disk=(-3.0, 2.0), min_damping=0.5)
        >>> r.contains(-2 + 0.5j), r.contains(-0.5)
        (True, False)
        """
        z = complex(z)
        if self.disk is not None and not abs(z - float(self.disk[0])) < float(self.disk[1]):
            return False
        if self.min_damping is not None and not (z.real < 0 and -z.real >= self.min_damping * abs(z)):
            return False
        return self.max_speed is None or z.real > -self.max_speed

    def _native(self) -> tuple:
        disk = None if self.disk is None else (float(self.disk[0]), float(self.disk[1]))
        return (disk, None if self.min_damping is None else float(self.min_damping),
                None if self.max_speed is None else float(self.max_speed))


def _region(region) -> tuple | None:
    if region is None:
        return None
    if not isinstance(region, PoleRegion):
        raise InvalidInputError(f"a pole region must be a tpkit.PoleRegion, got {type(region).__name__}")
    return region._native()


def _relaxation(relaxation) -> str:
    return "plain" if relaxation is None else str(relaxation)


def _design(A, B, C, decay_rate, observer_decay_rate, which, *, objective="feasibility", initial_state_bound=None,
            input_bound=None, output_bound=None, observer_objective="min_gain", pairs=True, relaxation=None,
            pole_region=None, observer_pole_region=None, strict_margin=0.0, scaling=True, model=None) -> Synthesis:
    A = _stack("A", A)
    B = _stack("B", B)
    C = _output_stack(C, A.shape[0], A.shape[1])
    d = _tpkit.synthesize(A, B, C, float(decay_rate), float(observer_decay_rate), objective=str(objective),
                          initial_state_bound=_phi(objective, initial_state_bound), input_bound=input_bound,
                          output_bound=output_bound, observer_objective=str(observer_objective), pairs=bool(pairs),
                          relaxation=_relaxation(relaxation), pole_region=_region(pole_region),
                          observer_pole_region=_region(observer_pole_region), strict_margin=float(strict_margin), which=which,
                          scaling_on=bool(scaling))
    return _synthesis(d, A, B, C, bool(pairs), model)


def output_feedback(A, B, C, decay_rate: float, observer_decay_rate: float | None = None, *,
                    objective: Objective = "min_input", initial_state_bound: float | None = None,
                    input_bound: float | None = None, output_bound: float | None = None,
                    observer_objective: ObserverObjective = "min_gain", pairs: bool = True,
                    relaxation: Relaxation | None = None, pole_region: PoleRegion | None = None,
                    observer_pole_region: PoleRegion | None = None, strict_margin: float = 0.0, scaling: bool = True,
                    model=None) -> Synthesis:
    """Theorem 1: the decay-rate controller and observer LMIs on vertex systems.

    Solved as the two independent problems they are: ``u = -F(p) x_hat`` with F_r = M_r X^-1,
    and the observer gain K_r = P^-1 N_r.

    Parameters
    ----------
    A, B : array_like
        Vertex matrices, shapes (R, n, n) and (R, n, m) (one matrix is one vertex).
    C : array_like
        Output matrices (R, q, n), or one constant (q, n) used at every vertex.
    decay_rate : float
        The controller's decay rate alpha >= 0, 1/s.
    observer_decay_rate : float, optional
        The observer's rate (default ``decay_rate``).
    objective : {"min_input", "feasibility"}
        ``min_input`` minimises the input bound mu for ||x(0)|| <= ``initial_state_bound``;
        ``feasibility`` normalises by X >= I.
    initial_state_bound : float, optional
        phi. With ``min_input`` it defaults to 1 (the same rule in every design function); with
        ``feasibility`` it is used only when given (phi^2 I <= X).
    input_bound, output_bound : float, optional
        Bounds on ||u|| and ||y|| for ||x(0)|| <= phi.
    observer_objective : {"min_gain", "feasibility"}
        ``min_gain`` minimises kappa with ||K_r|| <= kappa.
    pairs : bool
        Impose the vertex-pair conditions (default). ``False`` keeps only the vertex
        conditions: necessary, not sufficient for the scheduled loop, so the result's
        ``guaranteed`` is False and its message says so.
    relaxation : {None, "plain", "tuan", "slack"}
        How the pair conditions are written: ``None``/``"plain"`` Tanaka-Wang's
        Gamma_rs + Gamma_sr <= 0 (r < s); ``"tuan"`` Tuan et al. (IEEE TFS 9(2), 2001):
        (2/(R-1)) Gamma_rr + Gamma_rs + Gamma_sr <= 0 (r != s), no new variables, never more
        conservative, twice the pair blocks; ``"slack"`` Liu & Zhang (Automatica 39(9), 2003):
        slack matrices Gamma_rr <= Z_rr, Gamma_rs + Gamma_sr <= Z_rs + Z_rs', [Z_rs] <= 0, never
        more conservative than plain, R(R+1)/2 more n x n variables and one Rn x Rn block.
    pole_region, observer_pole_region : PoleRegion, optional
        Where the controller's closed-loop poles (A - B F) and the estimation error's poles
        (A - K C) must lie, at every frozen blend, besides their decay rates.
    strict_margin : float
        An extra absolute margin epsilon of the vertex blocks.
    scaling : bool
        Apply an exact power-of-two state scaling first (default); False solves the data as given.
    model : TPModel, optional
        The TP model the vertices came from: the result is bound to it (checked by fingerprint).

    Returns
    -------
    Synthesis

    Raises
    ------
    ShapeError
        For inconsistent shapes.
    InvalidInputError
        For bad settings (unknown objective names list the valid ones).

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> A = np.array([[[0.0, 1.0], [-1.0, 0.0]]]); B = np.array([[[0.0], [1.0]]])
    >>> s = tpkit.output_feedback(A, B, np.array([[1.0, 0.0]]), 0.5)
    >>> s.success, s.controller_gains.shape, s.observer_gains.shape
    (True, (1, 1, 2), (1, 2, 1))
    """
    obs = decay_rate if observer_decay_rate is None else observer_decay_rate
    return _design(A, B, C, decay_rate, obs, "output_feedback", objective=objective, initial_state_bound=initial_state_bound,
                   input_bound=input_bound, output_bound=output_bound, observer_objective=observer_objective, pairs=pairs,
                   relaxation=relaxation, pole_region=pole_region, observer_pole_region=observer_pole_region,
                   strict_margin=strict_margin, scaling=scaling, model=model)


def state_feedback(A, B, decay_rate: float, *, C=None, objective: Objective = "feasibility",
                   initial_state_bound: float | None = None, input_bound: float | None = None,
                   output_bound: float | None = None, pairs: bool = True, relaxation: Relaxation | None = None,
                   pole_region: PoleRegion | None = None, strict_margin: float = 0.0, scaling: bool = True,
                   model=None) -> Synthesis:
    """Decay-rate state feedback (Tanaka-Wang) on vertex systems (A_r, B_r).

    Parameters
    ----------
    A, B : array_like
        Vertex matrices, shapes (R, n, n) and (R, n, m).
    decay_rate : float
        alpha >= 0, 1/s.
    C : array_like, optional
        Output matrices (for ``output_bound``); default the identity.
    objective, initial_state_bound, input_bound, output_bound, pairs, relaxation, strict_margin, scaling, model
        As in :func:`output_feedback` (``objective`` defaults to ``feasibility`` here).
    pole_region : PoleRegion, optional
        Where every frozen closed loop's poles must lie, besides Re z < -decay_rate.

    Returns
    -------
    Synthesis
        With ``controller`` only.
    """
    return _design(A, B, C, decay_rate, decay_rate, "state_feedback", objective=objective,
                   initial_state_bound=initial_state_bound, input_bound=input_bound, output_bound=output_bound,
                   pairs=pairs, relaxation=relaxation, pole_region=pole_region, strict_margin=strict_margin,
                   scaling=scaling, model=model)


def observer(A, C, decay_rate: float, *, objective: ObserverObjective = "min_gain", pairs: bool = True,
             relaxation: Relaxation | None = None, pole_region: PoleRegion | None = None, strict_margin: float = 0.0,
             scaling: bool = True) -> Synthesis:
    """Decay-rate observer on vertex systems (A_r, C_r).

    Parameters
    ----------
    A : array_like
        Vertex matrices, shape (R, n, n).
    C : array_like
        Output matrices (R, q, n), or one constant (q, n).
    decay_rate : float
        The estimation error's decay rate, 1/s.
    objective : {"min_gain", "feasibility"}
        What the observer LMIs optimise.
    pairs, relaxation, strict_margin, scaling
        As in :func:`output_feedback`.
    pole_region : PoleRegion, optional
        Where the estimation error's poles (every frozen A - K C) must lie.

    Returns
    -------
    Synthesis
        With ``observer`` only.
    """
    A = _stack("A", A)
    B = np.zeros((A.shape[0], A.shape[1], 1))
    return _design(A, B, C, 0.0, decay_rate, "observer", observer_objective=objective, pairs=pairs,
                   relaxation=relaxation, observer_pole_region=pole_region, strict_margin=strict_margin, scaling=scaling)


@dataclass
class DecayRateSearch:
    """The result of :func:`max_decay_rate`.

    Attributes
    ----------
    rate : float or None
        The decay rate of the verified design (the controller's for output feedback), or None
        when no design was found (see ``outcome``).
    observer_rate : float or None
        The observer's rate of that design.
    bracket : tuple of float
        ``(solved, unsolved)``: the largest rate certified during the search and the smallest
        rate found infeasible (``inf`` when ``max_rate`` itself was feasible).
    solves : int
        Clarabel solves in all.
    steps : list of SearchStep
        Every solve: part, kind, rule, rate, margin, certified rate, feasibility, status.
    outcome : SearchOutcome
        How the search ended.
    message : str
        One line on the outcome.
    limited_by : str or None
        The half whose LMIs limit the rate, when known.
    design : Synthesis
        The design solved at ``rate`` (its status and verification are that solve's).
    """

    rate: Optional[float]
    observer_rate: Optional[float]
    bracket: tuple
    solves: int
    steps: list
    outcome: SearchOutcome
    message: str
    limited_by: Optional[str]
    design: Synthesis

    @property
    def success(self) -> bool:
        """Whether a verified design was found."""
        usable = (SearchOutcome.FOUND, SearchOutcome.AT_MAX_RATE, SearchOutcome.BUDGET_EXHAUSTED)
        return self.outcome in usable and self.design.success


def _decay_search_native(A, B, C, design, objective, initial_state_bound, observer_objective, observer_factor, pairs, relaxation,
                         pole_region, observer_pole_region, tol, max_rate, method, scaling, reporter):
    """The native search with the checked arguments of :func:`max_decay_rate`."""
    return _tpkit.decay_search(A, B, C, design=str(design), objective=str(objective),
                                initial_state_bound=_phi(objective, initial_state_bound),
                                observer_objective=str(observer_objective), observer_factor=float(observer_factor),
                                pairs=bool(pairs), relaxation=_relaxation(relaxation),
                                pole_region=_region(pole_region), observer_pole_region=_region(observer_pole_region),
                                tol=float(tol), max_rate=float(max_rate), method=str(method),
                                scaling_on=bool(scaling), progress=reporter)


def _reporter(progress: bool):
    """A :class:`tpkit.progress.ProgressReporter` when ``progress``, else None."""
    if not progress:
        return None
    from .progress import ProgressReporter

    return ProgressReporter()


def max_decay_rate(A, B, C=None, *, design: DesignKind = "state_feedback", objective: Objective = "feasibility",
                   initial_state_bound: float | None = None, observer_objective: ObserverObjective = "min_gain",
                   observer_factor: float = 3.0, pairs: bool = True, relaxation: Relaxation | None = None,
                   pole_region: PoleRegion | None = None, observer_pole_region: PoleRegion | None = None,
                   tol: float = 1e-3,
                   max_rate: float = 1e3, method: SearchMethod = "margin", scaling: bool = True,
                   model=None, progress: bool = False) -> DecayRateSearch:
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
    initial_state_bound : float, optional
        phi, by the rule of :func:`output_feedback`.
    observer_objective : {"min_gain", "feasibility"}
        The observer's objective.
    observer_factor : float
        Observer rate / controller rate for ``output_feedback``.
    pairs : bool
        Impose the vertex-pair conditions (see :func:`output_feedback`).
    relaxation : {None, "plain", "tuan", "slack"}
        How the pair conditions are written (see :func:`output_feedback`).
    pole_region, observer_pole_region : PoleRegion, optional
        Pole regions of the halves (see :func:`output_feedback`); with either, the rate is
        searched by bisection on the design itself.
    tol : float
        Absolute tolerance of the bracket around the largest rate, 1/s.
    max_rate : float
        Upper end of the search, 1/s.
    method : {"margin", "bisection"}
        ``margin``: certified-rate steps and bracketing with few solves (default);
        ``bisection``: bisection on the verified design.
    scaling : bool
        Apply the exact power-of-two state scaling before the LMIs (default).
    model : TPModel, optional
        Bind the design to the model the vertices came from.
    progress : bool
        Report the solves as they are made (a tqdm bar when tqdm is installed, else a line on
        stderr).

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
    (<SearchOutcome.AT_MAX_RATE: 'AtMaxRate'>, True)
    """
    A, B = _stack("A", A), _stack("B", B)
    C = _output_stack(C, A.shape[0], A.shape[1])
    reporter = _reporter(progress)
    try:
        found = _decay_search_native(A, B, C, design, objective, initial_state_bound, observer_objective, observer_factor, pairs,
                                     relaxation, pole_region, observer_pole_region, tol, max_rate, method, scaling, reporter)
    finally:
        if reporter is not None:
            reporter.close()
    rep, ctrl, obs = found
    halves = [p for p in (ctrl, obs) if p is not None]
    failing = next((p for p in halves if not LmiStatus(p.status).is_feasible), None)
    status = (failing or (halves[0] if halves else None))
    status = LmiStatus.SOLVER_FAILED if status is None else LmiStatus(status.status)
    syn = _synthesis((status.value, None if failing is None else failing.part, rep.message, ctrl, obs), A, B, C, bool(pairs), model)
    return DecayRateSearch(rate=rep.decay_rate, observer_rate=rep.observer_decay_rate, bracket=rep.bracket, solves=rep.solves,
                           steps=rep.steps, outcome=SearchOutcome(rep.outcome), message=rep.message, limited_by=rep.limited_by,
                           design=syn)


__all__ = ["PoleRegion", "DesignPart", "Verification", "BlockCheck", "SearchStep", "VertexSystems", "vertex_systems", "Synthesis",
           "output_feedback", "state_feedback", "observer", "DecayRateSearch", "max_decay_rate"]
