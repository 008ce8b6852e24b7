"""Built-in models: the aeroelastic wing's qLPV form and the friction laws (paper Secs. 2, 4, 5)."""
from __future__ import annotations

import json
import math

from . import _tpkit
from .exceptions import InvalidInputError

Model = _tpkit.Model


def _params_json(params: dict) -> str:
    """The overrides as JSON, with a non-finite number named rather than left to the JSON parser
    (JSON has no NaN or Inf)."""
    for k, v in params.items():
        if isinstance(v, (int, float)) and not isinstance(v, bool) and not math.isfinite(v):
            raise InvalidInputError(f"model parameter {k!r} must be finite, got {v}")
    return json.dumps(params)


def wing_params(set: str = "a") -> dict:
    """The wing's parameters: set 'a' (TP Tool's, the default) or 'b' (rig masses)."""
    return _tpkit.wing_params(set)


def aeroelastic_wing(set: str = "a", **params) -> Model:
    """The 2-DoF wing's [A(p) B(p)] (4 x 5) with p = (U, alpha, hdot, alphadot); keyword arguments
    override parameters by name (``m_w``, ``friction_h``, ``sign_slope``, ... see ``wing_params()``)."""
    return _tpkit.builtin_model("wing", _params_json(params), set)


def coulomb(**params) -> Model:
    """Coulomb friction, eq. (12): ``fc`` (1.0), ``slope`` (1000)."""
    return _tpkit.builtin_model("coulomb", _params_json(params))


def viscous(**params) -> Model:
    """Viscous friction, eq. (2): ``fv`` (0.4)."""
    return _tpkit.builtin_model("viscous", _params_json(params))


def coulomb_viscous(**params) -> Model:
    """Coulomb + viscous, eq. (17): ``fc``, ``fv``, ``slope``."""
    return _tpkit.builtin_model("coulomb_viscous", _params_json(params))


def stribeck(form: str = "rational", **params) -> Model:
    """Stribeck friction: ``form='rational'`` (eq. 19) or ``'exp'`` (eq. 3, with ``delta``)."""
    name = {"rational": "stribeck_rational", "exp": "stribeck_exp"}.get(form)
    if name is None:
        raise ValueError(f"form must be 'rational' or 'exp', got {form!r}")
    return _tpkit.builtin_model(name, _params_json(params))


def lugre(**params) -> Model:
    """LuGre static map F(v, z) of eq. (21), with g(v) from the LuGre definition:
    ``delta0``, ``delta1``, ``delta2``, ``fc``, ``fs``, ``vs``."""
    return _tpkit.builtin_model("lugre", _params_json(params))


__all__ = ["Model", "wing_params", "aeroelastic_wing", "coulomb", "viscous", "coulomb_viscous", "stribeck", "lugre"]
