"""The paper's wing study end to end (the CLI's ``tpkit wing``)."""
from __future__ import annotations

from . import _tpkit
from .exceptions import InvalidInputError


def wing_study(*, decay: float | None = None, decay_tol: float = 1e-3, decay_max: float = 20.0, **settings) -> dict:
    """The whole pipeline: 102^4 transform, CNO hull, Theorem 1, both closed-loop simulations.

    Parameters
    ----------
    decay : float, optional
        The controller's decay rate; ``None`` (default) searches the largest verified one.
    decay_tol, decay_max : float
        Tolerance and upper end of that search, 1/s.
    **settings
        Other settings by their Rust names: ``grid_points``, ``hull`` ("cno", ...), ``speed``,
        ``t_final``, ``dt``, ``observer_factor``, ``controller_objective`` ("min_input" or
        ``"feasibility"``), ``plant_sign`` ("smooth" or "true"), ``initial_state``, ``params``
        (a dict of wing parameters), ``no_mask``, ``exact_weights``, ``scaling``, ``relaxation``
        ("plain" or "tuan"), ``guarantee`` (default True: the certified multiple of x(0) and the
        loop's L2 gain at the study's speed, in the report's ``guarantee``).

    Returns
    -------
    dict
        The report, as the CLI writes it to ``report.json``.

    Raises
    ------
    InvalidInputError
        For an unknown setting (the message lists the known ones) or a bad value.
    """
    if decay is None:
        settings["decay"] = {"Largest": {"tol": float(decay_tol), "max": float(decay_max)}}
    elif isinstance(decay, (int, float)) and not isinstance(decay, bool):
        settings["decay"] = {"Fixed": float(decay)}
    else:
        raise InvalidInputError(f"decay must be a number or None (the largest verified rate), got {decay!r}")
    if "params" in settings:
        base = _tpkit.wing_params("a")
        unknown = set(settings["params"]) - set(base)
        if unknown:
            raise InvalidInputError(f"unknown wing parameters {sorted(unknown)}")
        settings["params"] = {**base, **settings["params"]}
    return _tpkit.wing_study(settings)
