"""Sampling a model on an executor: the points of every batch the transformation asks for go out
in chunks to any :class:`concurrent.futures.Executor` (a ``ProcessPoolExecutor``, Dask's
``distributed.Client(...).get_executor()``, joblib/loky's or Ray's executor wrappers), with
retries, an optional content-addressed on-disk cache and progress.

The transformation itself runs natively and asks for one batch at a time (a slab of the streamed
grid, or the fibres of a cross-approximation sweep), so memory stays bounded by a batch; within a
batch the chunks run concurrently and their results are written as they arrive.
"""
from __future__ import annotations

import concurrent.futures as cf
import hashlib
import os
import sys
import tempfile
import time
from typing import Any, Callable

import numpy as np

from . import _tpkit
from .exceptions import ModelEvaluationError

#: Seconds between two looks for Ctrl-C while chunks are running.
POLL_SECONDS = 0.1


def evaluate_chunk(model: Callable, points: np.ndarray, vectorized: bool) -> np.ndarray:
    """S(p) at every row of ``points`` as an (n, rows, cols) array (what a worker runs).

    Parameters
    ----------
    model : callable
        The user's model: ``f(P) -> (n, rows, cols)`` when ``vectorized``, else ``f(p) -> (rows, cols)``.
    points : numpy.ndarray, shape (n, N)
        The parameter points.
    vectorized : bool
        Whether ``model`` takes all points at once.

    Returns
    -------
    numpy.ndarray
        The samples, float64.
    """
    if vectorized:
        return np.asarray(model(points), dtype=float)
    return np.stack([np.asarray(model(p), dtype=float) for p in points])


class _Progress:
    """Points evaluated so far: a tqdm bar when tqdm is installed, else a line on stderr."""

    def __init__(self, enabled: bool):
        self.enabled, self.done, self.bar, self.t0, self.last = enabled, 0, None, time.monotonic(), 0.0
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(unit=" points", desc="tpkit sampling")
            except ImportError:
                self.bar = None

    def add(self, n: int) -> None:
        if not self.enabled:
            return
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            return
        now = time.monotonic()
        if now - self.last >= 1.0:
            self.last = now
            rate = self.done / max(now - self.t0, 1e-9)
            print(f"\rtpkit sampling: {self.done} points ({rate:.3g}/s)", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.close()
        else:
            print(f"\rtpkit sampling: {self.done} points, done", file=sys.stderr, flush=True)


class ExecutorSampler:
    """A vectorised model (``f(P) -> (n, rows, cols)``) that evaluates each batch on an executor.

    Parameters
    ----------
    model : callable
        The user's model (picklable for process-based executors).
    vectorized : bool
        Whether ``model`` takes an (n, N) array of points.
    shape : (rows, cols)
        The model's output shape.
    executor : concurrent.futures.Executor
        Where the chunks run.
    chunk : int
        Points per chunk.
    retries : int
        Times a failed chunk is submitted again before the transformation fails.
    cache : str or os.PathLike, optional
        A directory of finished chunks, keyed by ``cache_key``, the shape and the points
        themselves (SHA-256): a rerun with the same settings reads them instead of evaluating.
    cache_key : str
        What identifies the model in the cache keys (one directory per model is safest).
    progress : bool
        Report the points evaluated.
    """

    def __init__(self, model: Callable, *, vectorized: bool, shape: tuple[int, int], executor: cf.Executor, chunk: int,
                 retries: int, cache: str | os.PathLike | None, cache_key: str, progress: bool):
        self.model, self.vectorized, self.shape, self.executor = model, vectorized, tuple(shape), executor
        self.chunk, self.retries, self.cache_key = chunk, retries, cache_key
        self.cache = None if cache is None else os.fspath(cache)
        if self.cache is not None:
            os.makedirs(self.cache, exist_ok=True)
        self.progress = _Progress(progress)
        self.evaluated = 0
        self.cached = 0
        self.retried = 0

    def _key(self, pts: np.ndarray) -> str:
        h = hashlib.sha256()
        h.update(self.cache_key.encode())
        h.update(repr(self.shape).encode())
        h.update(np.ascontiguousarray(pts, dtype=float).tobytes())
        return h.hexdigest()

    def _load(self, key: str) -> np.ndarray | None:
        if self.cache is None:
            return None
        path = os.path.join(self.cache, key + ".npy")
        try:
            return np.load(path)
        except (OSError, ValueError):
            return None

    def _store(self, key: str, values: np.ndarray) -> None:
        if self.cache is None:
            return
        fd, tmp = tempfile.mkstemp(dir=self.cache, suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            np.save(fh, values)
        os.replace(tmp, os.path.join(self.cache, key + ".npy"))

    def __call__(self, points: np.ndarray) -> np.ndarray:
        pts = np.asarray(points, dtype=float)
        n = len(pts)
        out = np.empty((n, *self.shape))
        spans = [(i, min(i + self.chunk, n)) for i in range(0, n, self.chunk)]
        keys = [self._key(pts[a:b]) for a, b in spans]
        pending: dict[cf.Future, tuple[int, int]] = {}
        for j, (a, b) in enumerate(spans):
            hit = self._load(keys[j])
            if hit is not None and hit.shape == (b - a, *self.shape):
                out[a:b] = hit
                self.cached += b - a
                self.progress.add(b - a)
                continue
            pending[self.executor.submit(evaluate_chunk, self.model, pts[a:b], self.vectorized)] = (j, 0)
        try:
            while pending:
                done, _ = cf.wait(list(pending), timeout=POLL_SECONDS, return_when=cf.FIRST_COMPLETED)
                if _tpkit.interrupt_requested():
                    raise KeyboardInterrupt("tpkit: sampling interrupted")
                for fut in done:
                    j, tries = pending.pop(fut)
                    a, b = spans[j]
                    try:
                        values = np.asarray(fut.result(), dtype=float).reshape(b - a, *self.shape)
                    except Exception as err:  # the chunk failed on its worker
                        if tries < self.retries:
                            self.retried += 1
                            pending[self.executor.submit(evaluate_chunk, self.model, pts[a:b], self.vectorized)] = (j, tries + 1)
                            continue
                        raise ModelEvaluationError(
                            f"a chunk of {b - a} points failed {tries + 1} times (retries={self.retries}); its points run "
                            f"from {pts[a].tolist()} to {pts[b - 1].tolist()}: {type(err).__name__}: {err}") from err
                    out[a:b] = values
                    self._store(keys[j], values)
                    self.evaluated += b - a
                    self.progress.add(b - a)
        finally:
            for fut in pending:
                fut.cancel()
        return out

    def close(self) -> None:
        """Ends the progress report; later calls (the TP model's exact weights, say, after the
        executor has shut down) evaluate in this process."""
        self.progress.close()
        self.progress = _Progress(False)
        self.executor = InlineExecutor()


class InlineExecutor(cf.Executor):
    """Runs each submitted call at once in this process (sampling with progress or a cache but
    without workers)."""

    def submit(self, fn, /, *args, **kwargs):  # noqa: D102 (concurrent.futures.Executor's)
        fut: cf.Future = cf.Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as err:  # noqa: BLE001 (the future carries it)
            fut.set_exception(err)
        return fut


def model_key(model: Any) -> str:
    """A default cache key of a model: its module and qualified name.

    Parameters
    ----------
    model : callable
        The model.

    Returns
    -------
    str
        ``module.qualname`` (or the type's when the object has none).
    """
    target = model if hasattr(model, "__qualname__") else type(model)
    return f"{getattr(target, '__module__', '?')}.{getattr(target, '__qualname__', '?')}"


__all__ = ["ExecutorSampler", "InlineExecutor", "evaluate_chunk", "model_key", "POLL_SECONDS"]
