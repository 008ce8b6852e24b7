"""Integral action for set-point tracking (``tp_lmi::integral``): integrators of chosen outputs,
xi' = r - C_i x, appended to the model, and the gains split back into u = -F_x x - F_i xi.

At any equilibrium of the loop xi' = 0, so C_i x = r whatever the observer's bias.
"""
from __future__ import annotations

import numpy as np

from .exceptions import ShapeError


def _outputs(outputs, n_states: int) -> np.ndarray:
    ci = np.atleast_2d(np.asarray(outputs, dtype=float))
    if ci.ndim != 2 or ci.shape[1] != n_states or ci.shape[0] == 0:
        raise ShapeError(f"outputs must be (k, {n_states}) with k >= 1, got {ci.shape}")
    return ci


def integral_action(A, B, C, outputs):
    """Vertex systems extended with integrators xi' = r - C_i x of chosen outputs.

    Parameters
    ----------
    A, B, C : array_like, shapes (R, n, n), (R, n, m), (R, q, n)
        The vertex systems.
    outputs : array_like, shape (k, n)
        C_i, the outputs to integrate.

    Returns
    -------
    tuple of numpy.ndarray
        ``[A 0; -C_i 0]`` (R, n+k, n+k), ``[B; 0]`` (R, n+k, m) and ``[C 0; 0 I]``
        (R, q+k, n+k): the controller knows xi, so it is measured.

    Raises
    ------
    ShapeError
        For sizes that disagree.

    Examples
    --------
    >>> import tpkit
    >>> A, B, C = tpkit.integral_action([[[-1.0]]], [[[1.0]]], [[[1.0]]], [[1.0]])
    >>> A[0].tolist(), B[0].tolist(), C[0].tolist()
    ([[-1.0, 0.0], [-1.0, 0.0]], [[1.0], [0.0]], [[1.0, 0.0], [0.0, 1.0]])
    """
    A, B, C = (np.asarray(v, dtype=float) for v in (A, B, C))
    if A.ndim != 3 or B.ndim != 3 or C.ndim != 3 or not (A.shape[0] == B.shape[0] == C.shape[0]):
        raise ShapeError(f"A, B, C must be (R, ., .) stacks of one R, got {A.shape}, {B.shape}, {C.shape}")
    R, n, m, q = A.shape[0], A.shape[1], B.shape[2], C.shape[1]
    ci = _outputs(outputs, n)
    k = ci.shape[0]
    Aa = np.zeros((R, n + k, n + k))
    Aa[:, :n, :n] = A
    Aa[:, n:, :n] = -ci
    Ba = np.zeros((R, n + k, m))
    Ba[:, :n] = B
    Ca = np.zeros((R, q + k, n + k))
    Ca[:, :q, :n] = C
    Ca[:, q:, n:] = np.eye(k)
    return Aa, Ba, Ca


def with_integrators(model, n_states: int, outputs):
    """The TP model with integrators: S(p) = [A(p) 0 B(p); -C_i 0 0] (same weights), for
    simulating and designing a tracking loop.

    Parameters
    ----------
    model : TPModel
        A model whose S(p) is [A(p) B(p)] in its first ``n_states`` rows.
    n_states : int
        n.
    outputs : array_like, shape (k, n)
        C_i, the outputs to integrate.

    Returns
    -------
    TPModel
        (n+k) rows, n+k+m columns.

    Raises
    ------
    ShapeError
        For sizes that disagree.

    Examples
    --------
    >>> import tpkit
    >>> tp = tpkit.transform(lambda p: [[-1 + 0.5 * p[0], 1.0]], [(-1, 1)], 11).hull("cno")
    >>> tpkit.with_integrators(tp, 1, [[1.0]]).shape
    (2, 3)
    """
    from .core import TPModel

    core = np.asarray(model.core)
    rows, cols = core.shape[-2:]
    n = int(n_states)
    if rows < n or cols <= n:
        raise ShapeError(f"S(p) is {rows} x {cols}: not [A B] for {n} states")
    m = cols - n
    ci = _outputs(outputs, n)
    k = ci.shape[0]
    aug = np.zeros(core.shape[:-2] + (n + k, n + k + m))
    aug[..., :n, :n] = core[..., :n, :n]
    aug[..., :n, n + k:] = core[..., :n, n:]
    # -C_i is constant: every vertex has it, and the weights sum to 1 (a convex model).
    aug[..., n:, :n] = -ci
    weights = [model.weights(j) for j in range(model.nparams)]
    if not all(np.allclose(w.sum(axis=1), 1.0, atol=1e-9) for w in weights):
        raise ShapeError("with_integrators needs a convex TP model (weights summing to 1): take a hull first")
    grid = [model.grid_points(j) for j in range(model.nparams)]
    return TPModel.from_arrays(aug, weights, grid)


def split_integral_gains(F, n_states: int):
    """The gains of an extended design split into u = -F_x x - F_i xi.

    Parameters
    ----------
    F : array_like, shape (R, m, n+k)
        Gains designed on :func:`integral_action`'s systems.
    n_states : int
        n.

    Returns
    -------
    tuple of numpy.ndarray
        F_x (R, m, n) and F_i (R, m, k).

    Raises
    ------
    ShapeError
        When F has no more than n columns.

    Examples
    --------
    >>> import numpy as np, tpkit
    >>> Fx, Fi = tpkit.split_integral_gains(np.array([[[2.0, 3.0]]]), 1)
    >>> Fx.tolist(), Fi.tolist()
    ([[[2.0]]], [[[3.0]]])
    """
    F = np.asarray(F, dtype=float)
    if F.ndim != 3 or F.shape[2] <= int(n_states):
        raise ShapeError(f"F must be (R, m, n+k) with k >= 1, got {F.shape}")
    return F[:, :, :n_states], F[:, :, n_states:]


__all__ = ["integral_action", "with_integrators", "split_integral_gains"]
