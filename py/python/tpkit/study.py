"""The paper's wing study end to end (the CLI's ``tpkit wing``)."""
from __future__ import annotations

import json

from . import _tpkit


def wing_study(**settings) -> dict:
    """Runs the whole pipeline (102^4 transform, CNO hull, Theorem 1, both simulations) and returns
    the same report as the CLI's ``report.json``. Keyword arguments override the defaults by name
    (``grid_points``, ``speed``, ``t_final``, ``dt``, ``observer_factor``, ``decay={'Fixed': 1.5}``, ...)."""
    return _tpkit.wing_study(json.dumps(settings))
