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
        loop's L2 gain at the study's speed, in the report's ``guarantee``), ``observer_start``
        ("zero", default, or "output": x_hat(0) = C^+ y(0)), ``weight_update`` ("stage", default:
        the simulated loop's weights at every RK4 stage, or "step": held from each step's first,
        first order in dt).

    Returns
    -------
    dict
        The report, as the CLI writes it to ``report.json``.

    Raises
    ------
    InvalidInputError
        For an unknown setting (the message lists the known ones) or a bad value.
    """
    settings = _study_settings(decay, decay_tol, decay_max, settings)
    return _tpkit.wing_study(settings)


_OBSERVER_STARTS = {"zero": "Zero", "output": "FromOutput", "from_output": "FromOutput"}


def _study_settings(decay, decay_tol, decay_max, settings: dict) -> dict:
    if decay is None:
        settings["decay"] = {"Largest": {"tol": float(decay_tol), "max": float(decay_max)}}
    elif isinstance(decay, (int, float)) and not isinstance(decay, bool):
        settings["decay"] = {"Fixed": float(decay)}
    else:
        raise InvalidInputError(f"decay must be a number or None (the largest verified rate), got {decay!r}")
    if isinstance(settings.get("hull"), str) and settings["hull"].lower() == "auto":
        del settings["hull"]
        settings["hull_auto"] = True
    if "observer_start" in settings:
        start = settings["observer_start"]
        if not isinstance(start, str) or start.lower() not in _OBSERVER_STARTS:
            raise InvalidInputError(f"observer_start must be one of {sorted(_OBSERVER_STARTS)}, got {start!r}")
        settings["observer_start"] = _OBSERVER_STARTS[start.lower()]
    if "params" in settings:
        base = _tpkit.wing_params("a")
        unknown = set(settings["params"]) - set(base)
        if unknown:
            raise InvalidInputError(f"unknown wing parameters {sorted(unknown)}")
        settings["params"] = {**base, **settings["params"]}
    return settings


def _region_dict(region) -> dict:
    from .lmi import PoleRegion
    if not isinstance(region, PoleRegion):
        raise InvalidInputError(f"a pole region must be a tpkit.PoleRegion, got {type(region).__name__}")
    disk, zeta, h = region._native()
    return {"disk": None if disk is None else {"center": disk[0], "radius": disk[1]}, "min_damping": zeta, "max_speed": h}


def wing_design(*, hulls=("snnn", "ino", "irno", "cno", "mvs", "box", "auto"), rate_fractions=(0.5, 0.8, 0.97),
                objectives=("min_input", "feasibility"), refine: int = 3, passes: int = 2,
                observer_factors=(1.5, 6.0),
                pole_regions=None, input_bounds=(52.0,), tuan: bool = True, parameter_dependent: bool = True,
                **settings) -> dict:
    """The design search for the paper's closed-loop figures (the CLI's ``tpkit wing --design paper``).

    Every hull's ceiling (the largest verified state-feedback decay rate) first; then Theorem 1
    at ``rate_fractions`` of it with each gain normalisation; around the ``refine`` designs
    closest to the paper's targets (pitch settling <= 0.2 s without overshoot, plunge settling
    <= 0.75 s, plunge overshoot <= 110 %, max |u| <= 52) one lever at a time: the observer's
    rate, Tuan's pairs, pole regions, input bounds and a Lyapunov function of the airspeed mode.
    Each design is verified (its certified decay rate and the certified multiple of x(0)) and
    simulated on the nonlinear wing from x_hat(0) = 0 and from y(0), scheduled on the true state
    and on the estimate.

    Parameters
    ----------
    hulls : sequence of str
        Hull kinds; ``"auto"`` is the hull chosen by the largest verified decay rate.
    rate_fractions : sequence of float
        Controller rates as fractions of each hull's ceiling, in (0, 1].
    objectives : sequence of {"min_input", "feasibility"}
        The gains' normalisations of the base designs.
    refine : int
        How many of the closest designs are refined per pass.
    passes : int
        Refinement passes (each refines the closest designs not refined before).
    observer_factors : sequence of float
        Observer rate multiples tried in the refinement.
    pole_regions : sequence of PoleRegion, optional
        Controller pole regions tried in the refinement (default: damping >= 0.1; Re z > -200).
    input_bounds : sequence of float
        Input bounds ||u|| <= b for ||x(0)|| tried in the refinement (feasibility gains).
    tuan : bool
        Try Tuan et al.'s pair conditions in the refinement.
    parameter_dependent : bool
        Try the airspeed-dependent Lyapunov function in the refinement.
    **settings
        The study's settings, as :func:`wing_study` takes them (``grid_points``, ``speed``,
        ``initial_state``, ``t_final``, ``dt``, ``observer_factor`` of the base designs, ...),
        except the levers the search sets itself (``decay``, ``hull``, ``controller_objective``,
        ``relaxation``, ``pole_region``, ``observer_start``: an error).

    Returns
    -------
    dict
        The report, as the CLI writes it to ``report.json``: the closest design's study (its
        ``settings``, ``hull``, ``lmi``, ``metrics``, ``guarantee``) and ``design_search`` with
        ``ceilings``, ``designs`` (levers, status, certified rates, certified multiples, runs),
        ``frontier`` (one point per verified design and observer start, with ``pareto_plunge``,
        ``pareto_pitch``, ``violation``, ``meets``), ``best``, ``targets_met``, ``targets`` (per
        target: the paper's value, ``met_by``, ``best``, ``best_meeting_others``) and
        ``conclusion``.

    Raises
    ------
    InvalidInputError
        For an unknown setting or a bad value.

    Examples
    --------
    >>> import tpkit
    >>> rep = tpkit.wing_design(grid_points=8, hulls=["box"], rate_fractions=[0.9], objectives=["feasibility"],
    ...                         refine=0, t_final=1.0, guarantee=False)
    >>> d = rep["design_search"]
    >>> len(d["designs"]), len(d["frontier"]), d["targets"][2]["target"]
    (1, 2, 'PlungeSettling')
    """
    names = [str(h).lower() for h in hulls]
    search = {
        "hulls": [h for h in names if h != "auto"],
        "auto_hull": "auto" in names,
        "rate_fractions": [float(f) for f in rate_fractions],
        "objectives": [str(o) for o in objectives],
        "refine": int(refine),
        "passes": int(passes),
        "observer_factors": [float(f) for f in observer_factors],
        "input_bounds": [float(b) for b in input_bounds],
        "tuan": bool(tuan),
        "parameter_dependent": bool(parameter_dependent),
    }
    if pole_regions is not None:
        search["pole_regions"] = [_region_dict(r) for r in pole_regions]
    levers = sorted(set(settings) & {"decay", "decay_tol", "decay_max", "hull", "hull_auto", "controller_objective",
                                     "relaxation", "pole_region", "observer_start"})
    if levers:
        raise InvalidInputError(f"wing_design searches {levers} itself: drop them (or use wing_study)")
    decay = settings.pop("decay", None)
    study = _study_settings(decay, settings.pop("decay_tol", 1e-3), settings.pop("decay_max", 20.0), settings)
    return _tpkit.wing_design(study, search)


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
