"""TP model transformation (paper Sec. 3): sampling, HOSVD canonical form, weighting functions."""
from __future__ import annotations

import warnings
from typing import Callable, Sequence, Union

import numpy as np

from . import _tpkit
from .exceptions import DomainError, InvalidInputError, PrecisionWarning, ShapeError

TPModel = _tpkit.TPModel
Model = _tpkit.Model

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
    mask: str = "auto",
    accuracy_points: int = 200,
    seed: int = 1,
    max_samples: int | None = 10**9,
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
    ranks : sequence of int, optional
        Rank cap per mode (truncation; the discarded singular values bound the error).
    tol : float, optional
        Keep singular values above ``tol * sigma_1`` of each mode.
    mask : {'auto', 'model', 'none'}
        Dependency mask: detect by probing (default), only the model's own, or stream the grid.
        A detected mask is checked on held-out grid points; entries it got wrong are widened to
        every parameter (listed in ``report["mask_widened"]``).

    Notes
    -----
    Results are converted to float64 before sampling. A callable returning float32 or float16
    gets ``tol`` = that dtype's machine epsilon unless ``tol`` or ``ranks`` is given (its
    round-off would otherwise show as extra ranks), with a :class:`tpkit.PrecisionWarning`.
    Complex results are refused. The samples are scaled by a power of two before any norm or
    factorisation, so models of magnitude 1e-300 … 1e300 transform as accurately as order one.
    accuracy_points : int
        Seeded random points of the accuracy report (0 skips it).
    seed : int
        Seed of the accuracy points.
    max_samples : int or None
        Refuse (with an estimate of the run time) a transformation that would evaluate the model
        more often than this, all passes together; ``None`` lifts the limit. Ctrl-C stops a
        running transformation within about a second either way.

    Returns
    -------
    TPModel
        HOSVD-based canonical form with ``singular_values``, ``weights(n)``, ``core``,
        ``vertices`` and ``report``.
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
    return _tpkit.transform(
        model, dom, points, shape=tuple(int(x) for x in shp), nparams=nparams, vectorized=vectorized,
        ranks=None if ranks is None else [_count("ranks", r, 1) for r in ranks], tol=tol, mask=mask,
        accuracy_points=_count("accuracy_points", accuracy_points, 0), seed=_count("seed", seed, 0),
        max_samples=None if max_samples is None else _count("max_samples", max_samples, 1),
    )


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


def hull(model: TPModel, kind: Union[str, Sequence[str]] = "cno", *, seed: int = 0) -> TPModel:
    """Convex hull of every mode of a TP model (``kind`` for all, or one per mode).

    Kinds: ``sn``, ``nn``, ``snnn``, ``ino``, ``rno``, ``irno``, ``cno``, ``no``, ``mvs``, ``box``.
    The result's ``hull_report`` holds the diagnostics per mode.
    """
    kinds = [kind] if isinstance(kind, str) else list(kind)
    return model.hull(kinds, _count("seed", seed, 0))


def hull_weights(u, kind: str = "cno", *, seed: int = 0):
    """Hull of a bare weighting matrix ``u`` (M x r): returns ``(W, T, diagnostics)`` with U = W T."""
    a = np.ascontiguousarray(u, dtype=float)
    if a.ndim != 2:
        raise ShapeError(f"u must be a 2-D (M, r) array, got shape {a.shape}")
    return _tpkit.hull_weights(a, kind, _count("seed", seed, 0))
