"""The paper's wing study end to end (the CLI's ``tpkit wing``) and the conservatism ladder of
its LMI conditions (the CLI's ``tpkit ladder``)."""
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
        Other settings by their Rust names: ``grid_points``, ``hull`` ("cno", ..., or "auto": every
        kind scored by the largest verified controller decay rate, the table and the gridded bound
        in the report's ``hull_choice``), ``speed``,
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
    if isinstance(settings.get("hull"), str) and settings["hull"].lower() == "auto":
        del settings["hull"]
        settings["hull_auto"] = True
    if "params" in settings:
        base = _tpkit.wing_params("a")
        unknown = set(settings["params"]) - set(base)
        if unknown:
            raise InvalidInputError(f"unknown wing parameters {sorted(unknown)}")
        settings["params"] = {**base, **settings["params"]}
    return _tpkit.wing_study(settings)


def conservatism_ladder(*, grid_points: int = 102, hulls=("cno", "snnn", "irno", "mvs"), parameter_dependent: bool = True,
                        pitch_rate_bound: float = 2.5, **settings) -> dict:
    """The conservatism ladder on the wing, per hull.

    The largest verified controller decay rate with one common quadratic Lyapunov function and
    plain, Tuan and slack pairs (slack refused, with the reason, when its block is too large; the
    three also on the slice at ``slice_speed``, U held constant, where slack runs),
    with parameter-dependent Lyapunov functions of the airspeed mode (rate 0), of the airspeed
    and pitch modes with ``|d alpha/dt| <= pitch_rate_bound``, and with the pitch frozen (a
    bound, not a guarantee for a moving pitch); then a sweep of pole-region Theorem 1 designs
    simulated from the paper's initial state, and the fastest-settling one below the paper's
    control peak of 52.

    Parameters
    ----------
    grid_points : int
        Grid points per axis (the paper's 102).
    hulls : sequence of str
        The hulls compared.
    parameter_dependent : bool
        Include the parameter-dependent rungs (20-190 s each on the wing).
    pitch_rate_bound : float
        The pitch-rate bound of the pitch-dependent Lyapunov function, rad/s.
    **settings
        Other settings by their Rust names: ``tol``, ``pole_decay_rate``, ``pole_regions``
        (a list of ``(max_speed, min_damping)``, either None), ``peak_limit``, ``slice_speed``.

    Returns
    -------
    dict
        The report, as the CLI writes it to ``ladder.json``: ``rows`` per hull with ``plain``,
        ``tuan``, ``slack``, ``pdlf_speed``, ``pdlf_pitch``, ``pdlf_frozen`` (each ``rate``,
        ``solves``, ``seconds``, ``note``), ``slice`` (plain, Tuan, slack on the slice),
        ``pole_candidates`` and ``pole_best``.

    Raises
    ------
    InvalidInputError
        For an unknown setting or a bad value.
    """
    settings.update(grid_points=int(grid_points), hulls=[str(h) for h in hulls], parameter_dependent=bool(parameter_dependent),
                    pitch_rate_bound=float(pitch_rate_bound))
    return _tpkit.ladder_study(settings)
