"""Optional interoperability with python-control (``pip install control``)."""
from __future__ import annotations

import numpy as np


def python_control(feature: str):
    """The ``control`` module, or ImportError saying that ``feature`` needs it and how to install it."""
    try:
        import control
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError(f"{feature} needs python-control: pip install control") from e
    return control


def to_control(model, n_states: int, n_inputs: int, C=None, D=None):
    """The vertex systems of a TP model as python-control state-space systems.

    Parameters
    ----------
    model : TPModel
        The TP model.
    n_states, n_inputs : int
        n and m (S(p) has n + m columns).
    C : array_like, optional
        The output matrix (one or one per vertex), when S(p) holds only [A B].
    D : array_like, optional
        The feedthrough (default zero).

    Returns
    -------
    list of control.StateSpace
        One per vertex, in the model's vertex order.

    Raises
    ------
    ImportError
        With an install hint when python-control is not installed.
    """
    control = python_control("to_control")
    from .lmi import vertex_systems

    A, B, Cs = vertex_systems(model, n_states, n_inputs, C)
    q = Cs.shape[1]
    Dm = np.zeros((q, n_inputs)) if D is None else np.asarray(D, dtype=float)
    return [control.ss(A[r], B[r], Cs[r], Dm) for r in range(A.shape[0])]
