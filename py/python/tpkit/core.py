"""TP model transformation (paper Sec. 3): sampling, HOSVD canonical form, weighting functions."""
from __future__ import annotations

import warnings
from typing import Callable, Literal, Sequence, Union

import numpy as np

from . import _tpkit
from .exceptions import DomainError, InvalidInputError, PrecisionWarning, ShapeError
from .options import HullKind, MaskSource

Model = _tpkit.Model
HullDiagnostics = _tpkit.HullDiagnostics
StartSpread = _tpkit.StartSpread
HullChoice = _tpkit.HullChoice
HullCandidate = _tpkit.HullCandidate
DecayBound = _tpkit.DecayBound
TransformReport = _tpkit.TransformReport
AccuracyReport = _tpkit.AccuracyReport


class TPModel:
    """A TP model S(p) = S x_1 w_1(p_1) ... x_N w_N(p_N) (paper eq. 7): a core tensor of vertex
    systems and one weighting matrix per parameter, sampled on a grid over Omega.

    Made by :func:`transform`, :func:`transform_samples`, :meth:`from_arrays`, :func:`hull` or
    :func:`load`; never constructed directly.

    Examples
    --------
    >>> import tpkit
    >>> tp = tpkit.transform(lambda p: [[1.0 + p[0] * p[1]]], [(0, 1), (0, 1)], 11)
    >>> tp.ranks, tp.vertex_count, tp.shape
    ([2, 2], 4, (1, 1))
    >>> float(tp.evaluate([0.5, 0.5])[0, 0])
    1.25
    """

    __slots__ = ("_native", "_choice")

    def __init__(self, native: _tpkit.TPModel, choice: "HullChoice | None" = None):
        if not isinstance(native, _tpkit.TPModel):
            raise TypeError("TPModel is made by tpkit.transform, transform_samples, TPModel.from_arrays or tpkit.load")
        self._native = native
        self._choice = choice

    @classmethod
    def from_arrays(cls, core, weights: Sequence, grid: Sequence) -> "TPModel":
        """A TP model from its parts.

        Parameters
        ----------
        core : array_like, shape (I_1, ..., I_N, rows, cols)
            The core tensor: vertex system ``core[i_1, ..., i_N]``.
        weights : sequence of array_like, shapes (M_n, I_n)
            The weighting functions of each parameter sampled on its grid points.
        grid : sequence of array_like, shapes (M_n,)
            Increasing grid points per parameter; Omega spans the first to the last.

        Returns
        -------
        TPModel

        Raises
        ------
        ShapeError
            When the shapes disagree.
        DomainError
            For grid points that are not finite and strictly increasing.
        InvalidInputError
            For NaN or Inf in the core or the weights.

        Examples
        --------
        >>> import numpy as np, tpkit
        >>> x = np.linspace(0.0, 1.0, 5)
        >>> tp = tpkit.TPModel.from_arrays(np.array([[[0.0]], [[2.0]]]), [np.c_[1 - x, x]], [x])
        >>> float(tp.evaluate([0.25])[0, 0])
        0.5
        """
        pts = [np.asarray(g, dtype=float) for g in grid]
        for k, g in enumerate(pts):
            if g.ndim != 1 or g.size < 2:
                raise DomainError(f"axis {k}: grid points must be a 1-D array of at least 2 points, got shape {g.shape}")
        w = [np.ascontiguousarray(x, dtype=float) for x in weights]
        for k, x in enumerate(w):
            if x.ndim != 2:
                raise ShapeError(f"weights[{k}] must be a 2-D (M_n, I_n) array, got shape {x.shape}")
        if len(w) != len(pts):
            raise ShapeError(f"one weighting matrix per grid axis: {len(w)} weights, {len(pts)} axes")
        c = np.ascontiguousarray(core, dtype=float)
        bounds = [(float(g[0]), float(g[-1])) for g in pts]
        return cls(_tpkit.tp_model_from_arrays(c, w, bounds, [g.tolist() for g in pts]))

    @property
    def ranks(self) -> list[int]:
        """Number of weighting functions per parameter (I_1, ..., I_N)."""
        return self._native.ranks

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols) of S(p)."""
        return self._native.shape

    @property
    def nparams(self) -> int:
        """Number of parameters N."""
        return self._native.nparams

    @property
    def vertex_count(self) -> int:
        """Number of vertex systems R = I_1 ... I_N."""
        return self._native.vertex_count

    @property
    def domain(self) -> list[tuple[float, float]]:
        """Omega: (lower, upper) per parameter."""
        return self._native.domain

    @property
    def core(self) -> np.ndarray:
        """The core tensor, shape (I_1, ..., I_N, rows, cols)."""
        return self._native.core

    @property
    def vertices(self) -> np.ndarray:
        """The vertex systems, shape (R, rows, cols), C order over the multi-index."""
        return self._native.vertices

    @property
    def singular_values(self) -> list[np.ndarray] | None:
        """HOSVD singular values per mode (every computed one), when made by a transformation."""
        return self._native.singular_values

    @property
    def report(self) -> TransformReport | None:
        """What the transformation did (None for models from arrays or files)."""
        return self._native.report

    @property
    def hull_report(self) -> list[HullDiagnostics] | None:
        """Hull diagnostics per mode (None before a hull and after loading from a file)."""
        return self._native.hull_report

    @property
    def hull_choice(self) -> HullChoice | None:
        """What ``hull(..., "auto")`` chose: ``modes``, ``value``, every scored ``candidates``
        entry, ``refused`` options and the gridded decay-rate ``bounds`` (None for other models)."""
        return self._choice

    @property
    def hull_kinds(self) -> list[str] | None:
        """The hull kind of each mode (None when the weights are not a hull)."""
        return self._native.hull_kinds

    def weights(self, n: int) -> np.ndarray:
        """The weighting matrix of a mode on its grid points.

        Parameters
        ----------
        n : int
            The mode (parameter index), 0 <= n < N.

        Returns
        -------
        numpy.ndarray, shape (M_n, I_n)
            Column j is the weighting function w_{n,j} at the grid points of parameter n.
        """
        return self._native.weights(n)

    def grid_points(self, n: int) -> np.ndarray:
        """The grid points of a mode.

        Parameters
        ----------
        n : int
            The mode (parameter index), 0 <= n < N.

        Returns
        -------
        numpy.ndarray, shape (M_n,)
        """
        return self._native.grid_points(n)

    def weights_at(self, p, *, exact: bool = False, clamp: bool = False) -> list[np.ndarray]:
        """The weights of every mode at ``p``.

        Parameters
        ----------
        p : array_like, shape (N,)
            The parameter point.
        exact : bool
            Use the exact weighting functions of eq. (10) from the original model (needs it)
            instead of the linear interpolation of the discretised ones.
        clamp : bool
            Clamp a point outside Omega onto it (the weights saturate) instead of raising.

        Returns
        -------
        list of numpy.ndarray
            One array of length I_n per mode.

        Raises
        ------
        DomainError
            For a point outside Omega when ``clamp`` is False.
        """
        return self._native.weights_at(_point(p), exact=exact, clamp=clamp)

    def evaluate(self, p, *, exact: bool = False, clamp: bool = False) -> np.ndarray:
        """S(p) of the TP model.

        Parameters
        ----------
        p : array_like, shape (N,)
            The parameter point.
        exact, clamp : bool
            As in :meth:`weights_at`.

        Returns
        -------
        numpy.ndarray, shape (rows, cols)
        """
        return self._native.evaluate(_point(p), exact=exact, clamp=clamp)

    def vertex_weights(self, p, *, clamp: bool = False) -> np.ndarray:
        """The vertex weights prod_n w_n(p_n) at a point.

        Parameters
        ----------
        p : array_like, shape (N,)
            The parameter point.
        clamp : bool
            As in :meth:`weights_at`.

        Returns
        -------
        numpy.ndarray, shape (R,)
            In the order of :attr:`vertices`; they sum to 1 for a convex model.
        """
        return self._native.vertex_weights(_point(p), clamp=clamp)

    def hull(self, kind: HullKind | Sequence[HullKind] = "cno", *, seed: int = 0) -> "TPModel":
        """The convex hull of every mode.

        Parameters
        ----------
        kind : str or sequence of str
            One hull kind for every mode or one per mode (see :func:`tpkit.hull`).
        seed : int
            Seed of the CNO/MVS multistart.

        Returns
        -------
        TPModel
        """
        return hull(self, kind, seed=seed)

    def accuracy(self, points: int = 200, *, seed: int = 1) -> AccuracyReport:
        """Max and mean error against the original model on seeded random points of Omega.

        Parameters
        ----------
        points : int
            How many random points.
        seed : int
            Their seed.

        Returns
        -------
        AccuracyReport

        Raises
        ------
        InvalidInputError
            When the model was not made from a model (arrays, samples, a file).
        """
        return self._native.accuracy(_count("points", points, 1), _count("seed", seed, 0))

    def save(self, path) -> None:
        """Writes the model to a file (JSON, format ``tpkit.tp_model``, version 1).

        :func:`tpkit.load` reads it back to the same bits; the hull kinds are kept, the original
        model and the reports are not. The Rust side reads it with ``tpkit::io::read``.

        Parameters
        ----------
        path : str or os.PathLike
            The file to write.
        """
        self._native.save(str(path))

    def plot_weights(self, **kwargs):
        """The weighting functions of every mode (the paper's Fig. 3); see :func:`tpkit.plot.weights`."""
        from .plot import weights

        return weights(self, **kwargs)

    def __repr__(self) -> str:
        return repr(self._native)


def _point(p) -> list[float]:
    a = np.asarray(p, dtype=float).ravel()
    return [float(x) for x in a]

GridSpec = Union[int, Sequence[int], Sequence[Sequence[float]]]


def _grid_points(domain, grid: GridSpec) -> list[list[float]]:
    n = len(domain)
    if isinstance(grid, (int, np.integer)):
        grid = [int(grid)] * n
    grid = list(grid)
    if len(grid) != n:
        raise ShapeError(f"grid: expected one entry per parameter ({n}), got {len(grid)}")
    out = []
    for k, (g, (lo, hi)) in enumerate(zip(grid, domain)):
        if isinstance(g, (int, np.integer)):
            if g < 2:
                raise DomainError(f"axis {k}: a grid axis needs at least 2 points, got {g}")
            pts = np.linspace(lo, hi, int(g))
        else:
            pts = np.asarray(g, dtype=float)
            if pts.ndim != 1:
                raise ShapeError(f"axis {k}: grid points must be 1-D, got shape {pts.shape}")
        out.append([float(x) for x in pts])
    return out


def _domain(domain) -> list[tuple[float, float]]:
    try:
        d = np.asarray(domain, dtype=float)
    except (TypeError, ValueError) as e:
        raise DomainError(f"domain must be a sequence of (lower, upper) pairs: {e}") from None
    if d.ndim != 2 or d.shape[1] != 2:
        raise ShapeError(f"domain must have shape (N, 2), got {d.shape}")
    for k, (a, b) in enumerate(d):
        if not (np.isfinite(a) and np.isfinite(b) and a < b):
            raise DomainError(f"axis {k}: interval [{a}, {b}] is not a finite interval with lower < upper")
    return [(float(a), float(b)) for a, b in d]


def transform(
    model: Union[Callable, Model],
    domain,
    grid: GridSpec = 51,
    *,
    shape: tuple[int, int] | None = None,
    vectorized: bool = False,
    ranks: Sequence[int] | None = None,
    tol: float | None = None,
    mask: MaskSource = "auto",
    accuracy_points: int = 200,
    seed: int = 1,
    max_samples: int | None = 10**9,
    sampling: Literal["full", "cross"] = "full",
    check_points: int = 500,
    executor=None,
    chunk: int = 1024,
    retries: int = 2,
    cache=None,
    progress: bool = False,
) -> TPModel:
    """TP model transformation of ``model`` over ``domain`` (paper Sec. 3.1, Steps 1-3).

    Parameters
    ----------
    model : callable or tpkit.Model
        Either a built-in model (``tpkit.models.*``) or a Python callable. Point-wise:
        ``f(p) -> (rows, cols)`` for ``p`` of shape ``(N,)``. Vectorised (``vectorized=True``, the
        fast path): ``f(P) -> (n, rows, cols)`` for ``P`` of shape ``(n, N)``. A scalar function
        may return a scalar / ``(n,)``.
    domain : sequence of (lower, upper)
        The hyper-rectangle Omega.
    grid : int, sequence of int, or sequence of point arrays
        Points per axis (equidistant with endpoints), or explicit increasing points per axis.
    shape : (rows, cols), optional
        Output shape of a callable; inferred by one call at the centre of Omega when omitted.
    vectorized : bool
        The callable takes an (n, N) array of points and returns (n, rows, cols) (the fast path).
    ranks : sequence of int, optional
        Rank cap per mode (truncation; the discarded singular values bound the error).
    tol : float, optional
        Keep singular values above ``tol * sigma_1`` of each mode.
    mask : {'auto', 'model', 'none'}
        Dependency mask: detect by probing (default), only the model's own, or stream the grid.
        A detected mask is checked on held-out grid points; entries it got wrong are widened to
        every parameter (listed in ``report.mask_widened``).

    accuracy_points : int
        Seeded random points of the accuracy report (0 skips it).
    seed : int
        Seed of the accuracy points (and of the cross approximation's random fibres and check
        points).
    max_samples : int or None
        Refuse (with an estimate of the run time) a transformation that would evaluate the model
        more often than this, all passes together; ``None`` lifts the limit. Ctrl-C stops a
        running transformation within about a second either way. With ``sampling="cross"`` the
        limit is checked before each batch of fibres (no run-time estimate).
    sampling : {'full', 'cross'}
        ``'full'`` samples every grid point (streamed, or per entry on a dependency mask).
        ``'cross'`` is a Tucker cross approximation for expensive black boxes: the model is
        evaluated only on chosen fibres (pivots of maximal volume plus seeded random fibres,
        sweeps until no rank changes), exact when the sampled tensor has exactly low multilinear
        rank and a heuristic otherwise; ``mask`` does not apply. ``report.cross`` tells the
        evaluations made, the ranks per sweep and an a-posteriori check on held-out grid points.
    check_points : int
        Held-out random grid points of the cross approximation's check (0 skips it).
    executor : concurrent.futures.Executor, optional
        Evaluate a callable model on this executor: a ``ProcessPoolExecutor``, Dask's
        ``distributed.Client(...).get_executor()``, joblib/loky's or Ray's executor wrappers (tpkit
        depends on none of them). Each batch the transformation asks for (a slab of the streamed
        grid, the fibres of a cross sweep) goes out in chunks of ``chunk`` points whose results are
        written as they arrive, so memory stays bounded by a batch. The model must be picklable
        for process-based executors. Not for built-in models (they run natively).
    chunk : int
        Points per submitted chunk.
    retries : int
        Times a failed chunk is submitted again; then the transformation fails with
        ``ModelEvaluationError`` naming the chunk's points.
    cache : str or os.PathLike, optional
        A directory of finished chunks, content-addressed (SHA-256 of the model's module and
        name, its shape and the chunk's points): an interrupted transformation run again with the
        same settings reads them instead of evaluating again. Use one directory per model.
    progress : bool
        Report the progress of the sampling (points evaluated, of how many when known): a tqdm bar
        when tqdm is installed, else a line on stderr.

    Returns
    -------
    TPModel
        HOSVD-based canonical form with ``singular_values``, ``weights(n)``, ``core``,
        ``vertices`` and ``report``.

    Raises
    ------
    DomainError
        For a bad domain or grid.
    ShapeError
        When the model's results do not have one shape.
    ModelEvaluationError
        When the model returns NaN or Inf (the message names the point).
    InvalidInputError
        For bad settings, complex results, or more samples than ``max_samples``.

    Notes
    -----
    Results are converted to float64 before sampling. A callable returning float32 or float16
    gets ``tol`` = that dtype's machine epsilon unless ``tol`` or ``ranks`` is given (its
    round-off would otherwise show as extra ranks), with a :class:`tpkit.PrecisionWarning`.
    Complex results are refused. The samples are scaled by a power of two before any norm or
    factorisation, so models of magnitude 1e-300 … 1e300 transform as accurately as order one.

    Examples
    --------
    >>> import tpkit
    >>> tp = tpkit.transform(tpkit.models.coulomb(), [(-1, 1)], 200)
    >>> tp.ranks
    [1]
    """
    dom = _domain(domain)
    points = _grid_points(dom, grid)
    if isinstance(model, Model):
        nparams, shp = model.nparams, model.shape
        if nparams != len(dom):
            raise ShapeError(f"the model has {nparams} parameters but the domain has {len(dom)} axes")
    else:
        if not callable(model):
            raise TypeError(f"model must be callable or a tpkit.Model, got {type(model).__name__}")
        nparams = len(dom)
        centre = np.array([(a + b) / 2 for a, b in dom])
        probe = np.asarray(model(centre[None, :]) if vectorized else model(centre))
        tol = _precision_floor(probe.dtype, tol, ranks)
        if shape is None:
            arr = np.asarray(probe, dtype=float)
            if vectorized:
                arr = arr[0] if arr.ndim >= 1 else arr
            shp = (1, 1) if arr.ndim == 0 else (arr.shape + (1,))[:2] if arr.ndim == 1 else arr.shape
            if len(shp) != 2:
                raise ShapeError(f"the model must return a matrix, got shape {arr.shape}")
        else:
            shp = tuple(int(x) for x in shape)
    sampler = None
    if executor is not None or cache is not None:
        if isinstance(model, Model):
            raise InvalidInputError("executor and cache apply to Python callables; built-in models are evaluated natively")
        from .executor import ExecutorSampler, InlineExecutor, model_key

        sampler = ExecutorSampler(model, vectorized=vectorized, shape=tuple(int(x) for x in shp),
                                  executor=executor if executor is not None else InlineExecutor(),
                                  chunk=_count("chunk", chunk, 1), retries=_count("retries", retries, 0), cache=cache,
                                  cache_key=model_key(model), progress=False)
        model, vectorized = sampler, True
    reporter = None
    if progress:
        from .progress import ProgressReporter

        reporter = ProgressReporter()
    try:
        return _transform_native(model, dom, points, shp, nparams, vectorized, ranks, tol, mask, accuracy_points, seed,
                                 max_samples, sampling, check_points, reporter)
    finally:
        if sampler is not None:
            sampler.close()
        if reporter is not None:
            reporter.close()


def _transform_native(model, dom, points, shp, nparams, vectorized, ranks, tol, mask, accuracy_points, seed, max_samples,
                      sampling, check_points, reporter) -> TPModel:
    """The native transformation with the checked arguments of :func:`transform`."""
    return TPModel(_tpkit.transform(
        model, dom, points, shape=tuple(int(x) for x in shp), nparams=nparams, vectorized=vectorized,
        ranks=None if ranks is None else [_count("ranks", r, 1) for r in ranks], tol=tol, mask=mask,
        accuracy_points=_count("accuracy_points", accuracy_points, 0), seed=_count("seed", seed, 0),
        max_samples=None if max_samples is None else _count("max_samples", max_samples, 1),
        sampling=sampling, check_points=_count("check_points", check_points, 0), progress=reporter,
    ))


def _precision_floor(dtype: np.dtype, tol, ranks):
    """The rank tolerance for a callable whose results have ``dtype``.

    Complex results are refused (a qLPV model is real). Results of lower precision than float64
    are converted to float64 before sampling; their round-off (about eps(dtype) times the largest
    singular value) would otherwise count as extra ranks, so the exact-rank floor becomes the
    dtype's machine epsilon unless the caller chose ``tol`` or ``ranks``, with a
    :class:`PrecisionWarning` either way.
    """
    if dtype.kind == "c":
        raise InvalidInputError(f"the model returned complex values (dtype {dtype}); tpkit needs real matrices")
    if dtype.kind not in "biuf":
        return tol
    if dtype.kind == "f" and dtype.itemsize < 8:
        eps = float(np.finfo(dtype).eps)
        chosen = tol is not None or ranks is not None
        warnings.warn(
            f"the model returns {dtype} (machine epsilon {eps:.1e}); its values are converted to float64 and "
            + ("singular values near the round-off may count as ranks" if chosen else
               f"singular values below {eps:.1e}·σ₁ are treated as zero (tol={eps:.1e})"),
            PrecisionWarning, stacklevel=3)
        if not chosen:
            return eps
    return tol


def _count(name: str, value, least: int) -> int:
    """An integer option, checked here so that a bad one is an InvalidInputError naming it (not a
    raw OverflowError from the native layer)."""
    if isinstance(value, bool) or int(value) != value or int(value) < least:
        raise InvalidInputError(f"{name} must be an integer >= {least}, got {value!r}")
    return int(value)


def hull(model: TPModel, kind: HullKind | Literal["auto"] | Sequence[HullKind] = "cno", *, seed: int = 0,
         objective: Callable[[TPModel], float | None] | None = None, n_states: int | None = None,
         n_inputs: int | None = None, kinds: Sequence[HullKind] | None = None, seeds: Sequence[int] = (0, 1, 2),
         polygon_vertices: Sequence[int] = (4, 5, 6), bounds: bool = True, tol: float = 1e-3,
         max_rate: float = 1e3) -> TPModel:
    """The convex hull of every mode of a TP model (paper Sec. 3.2, Definitions 8-10).

    Parameters
    ----------
    model : TPModel
        The model, usually the HOSVD-based form from :func:`transform`.
    kind : str or sequence of str
        One hull kind for every mode, or one per mode: ``sn``, ``nn``, ``snnn``, ``ino``,
        ``irno`` (``rno``), ``cno``, ``no``, ``mvs``, ``box``; or ``"auto"``: the hull of every
        mode chosen by ``objective`` among ``kinds`` (CNO and MVS for every seed of ``seeds``, and
        tight polygons of ``polygon_vertices`` vertices on modes whose weights span a plane).
    seed : int
        Seed of the CNO/MVS multistart (same seed, same vertices).
    objective : callable, optional
        ``"auto"`` only: scores a convex TPModel, larger is better, None for no value. Default:
        the largest verified state-feedback decay rate of its vertex systems (needs ``n_states``
        and ``n_inputs``).
    n_states, n_inputs : int, optional
        ``"auto"`` with the decay-rate objective: S(p) = [A B] or [A B; C D] with A n x n.
    kinds : sequence of str, optional
        ``"auto"``: the kinds tried (default snnn, ino, irno, cno, mvs, box).
    seeds : sequence of int
        ``"auto"``: seeds of the CNO/MVS candidates.
    polygon_vertices : sequence of int
        ``"auto"``: vertex counts of the polygon candidates (modes of affine dimension 2).
    bounds : bool
        ``"auto"`` with the decay-rate objective: also compute the gridded bound along every mode of
        affine dimension >= 2 (every grid point of that mode with the end points of the others,
        one free gain per point): no hull of any kind certifies a larger rate.
    tol, max_rate : float
        ``"auto"`` with the decay-rate objective: the search's tolerance and upper end, 1/s.

    Returns
    -------
    TPModel
        The same S(p) with convex weights; ``hull_report`` holds the diagnostics per mode
        (objective, spread over the starts, vertex spread, warnings) and, for ``"auto"``,
        ``hull_choice`` the table of candidates.

    Raises
    ------
    InvalidInputError
        For an unknown kind (the message lists the valid ones), or ``"auto"`` without an
        objective or the system's sizes.
    HullError
        When the weights cannot be made convex as asked.

    Examples
    --------
    >>> import tpkit
    >>> tp = tpkit.transform(lambda p: [[p[0] ** 2]], [(-1, 1)], 21)
    >>> cvx = tpkit.hull(tp, "snnn")
    >>> cvx.hull_kinds, bool(cvx.weights(0).min() >= 0)
    (['snnn'], True)

    The hull chosen by the largest verified state-feedback decay rate:

    >>> sys = tpkit.transform(lambda p: [[0.0, 1.0, 0.0], [-1 - p[0] ** 2, -1.0, 1.0]], [(-1, 1)], 41)
    >>> best = tpkit.hull(sys, "auto", n_states=2, n_inputs=1, kinds=["cno", "snnn"], seeds=[0])
    >>> best.hull_choice.value > 0, len(best.hull_choice.candidates) >= 1
    (True, True)
    """
    if not isinstance(model, TPModel):
        raise TypeError(f"model must be a tpkit.TPModel, got {type(model).__name__}")
    if isinstance(kind, str) and kind.lower() == "auto":
        return _auto_hull(model, objective=objective, n_states=n_states, n_inputs=n_inputs, kinds=kinds,
                          seeds=seeds, polygon_vertices=polygon_vertices, bounds=bounds, tol=tol, max_rate=max_rate)
    if objective is not None or kinds is not None:
        raise InvalidInputError('objective= and kinds= apply to kind="auto" only')
    kinds_ = [kind] * model.nparams if isinstance(kind, str) else list(kind)
    if len(kinds_) != model.nparams:
        raise ShapeError(f"one hull kind per mode: {len(kinds_)} kinds for {model.nparams} modes")
    return TPModel(model._native.hull([str(k) for k in kinds_], seed=_count("seed", seed, 0)))


def _auto_hull(model: TPModel, *, objective, n_states, n_inputs, kinds, seeds, polygon_vertices, bounds, tol,
               max_rate) -> TPModel:
    if objective is None and (n_states is None or n_inputs is None):
        raise InvalidInputError('hull(..., "auto") needs n_states and n_inputs for the decay-rate objective, '
                                'or objective=')
    if objective is not None and not callable(objective):
        raise InvalidInputError(f"objective must be callable (TPModel -> float | None), got {type(objective).__name__}")

    def score(native):
        v = objective(TPModel(native))
        return None if v is None else float(v)

    seeds_ = [_count("seeds", s, 0) for s in seeds]
    poly = [_count("polygon_vertices", k, 3) for k in polygon_vertices]
    if not seeds_:
        raise InvalidInputError("seeds must name at least one seed")
    native, choice = model._native.auto_hull(
        states=None if n_states is None else _count("n_states", n_states, 1),
        inputs=None if n_inputs is None else _count("n_inputs", n_inputs, 1),
        objective=None if objective is None else score,
        kinds=None if kinds is None else [str(k) for k in kinds], seeds=seeds_, polygon_vertices=poly,
        bounds=bool(bounds), tol=float(tol), max_rate=float(max_rate))
    return TPModel(native, choice)


def hull_weights(u, kind: HullKind = "cno", *, seed: int = 0) -> tuple[np.ndarray, np.ndarray, HullDiagnostics]:
    """The hull of a bare weighting matrix.

    Parameters
    ----------
    u : array_like, shape (M, r)
        Weighting functions sampled on M points.
    kind : str
        The hull kind (see :func:`hull`).
    seed : int
        Seed of the CNO/MVS multistart.

    Returns
    -------
    W : numpy.ndarray, shape (M, r')
        The convex weights.
    T : numpy.ndarray, shape (r', r)
        The transformation with ``u = W @ T``.
    diagnostics : HullDiagnostics
        What the hull achieved.
    """
    a = np.ascontiguousarray(u, dtype=float)
    if a.ndim != 2:
        raise ShapeError(f"u must be a 2-D (M, r) array, got shape {a.shape}")
    return _tpkit.hull_weights(a, str(kind), seed=_count("seed", seed, 0))


def transform_samples(samples, grid: Sequence, *, ranks: Sequence[int] | None = None, tol: float | None = None) -> TPModel:
    """The TP model transformation of samples you already have (TP Tool's ``hosvd_lpv``).

    Parameters
    ----------
    samples : array_like, shape (M_1, ..., M_N, rows, cols)
        S(p) on every grid point: ``samples[i_1, ..., i_N]`` is S at
        ``(grid[0][i_1], ..., grid[N-1][i_N])``.
    grid : sequence of array_like
        Increasing grid points per parameter; Omega spans the first to the last.
    ranks : sequence of int, optional
        Rank cap per mode.
    tol : float, optional
        Keep singular values above ``tol * sigma_1`` of each mode.

    Returns
    -------
    TPModel
        The HOSVD-based form, with ``report`` (no accuracy report: samples have no values
        between the grid points) and no original model (no exact weights).

    Raises
    ------
    ShapeError
        When ``samples`` does not have the grid's shape plus (rows, cols).
    ModelEvaluationError
        For NaN or Inf samples (the message names the grid point).

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> x, y = np.linspace(0, 1, 6), np.linspace(-1, 1, 5)
    >>> S = (1 + np.multiply.outer(x, y))[..., None, None]
    >>> tpkit.transform_samples(S, [x, y]).ranks
    [2, 2]
    """
    pts = [np.asarray(g, dtype=float) for g in grid]
    for k, g in enumerate(pts):
        if g.ndim != 1 or g.size < 2:
            raise DomainError(f"axis {k}: grid points must be a 1-D array of at least 2 points, got shape {g.shape}")
    s = np.asarray(samples)
    if s.dtype.kind == "c":
        raise InvalidInputError(f"the samples are complex (dtype {s.dtype}); tpkit needs real matrices")
    s = np.ascontiguousarray(s, dtype=float)
    bounds = [(float(g[0]), float(g[-1])) for g in pts]
    return TPModel(_tpkit.transform_samples(s, bounds, [g.tolist() for g in pts],
                                            ranks=None if ranks is None else [_count("ranks", r, 1) for r in ranks], tol=tol))
