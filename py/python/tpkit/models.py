"""Built-in models: the aeroelastic wing's qLPV form and the friction laws (paper Secs. 2, 4, 5)."""
from __future__ import annotations

from . import _tpkit

Model = _tpkit.Model


def wing_params(set: str = "a") -> dict:
    """The wing's parameters by their Rust names.

    Parameters
    ----------
    set : {"a", "b"}
        Set A (TP Tool's, the default) or B (the rig's masses).

    Returns
    -------
    dict
        Every parameter (``m_w``, ``a``, ``friction_h``, ``sign_slope``, ...).

    Examples
    --------
    >>> import tpkit
    >>> tpkit.models.wing_params()["a"]
    -0.4
    """
    return _tpkit.wing_params(set)


def aeroelastic_wing(set: str = "a", **params) -> Model:
    """The 2-DoF wing's [A(p) B(p)] (4 x 5) with p = (U, alpha, hdot, alphadot).

    Parameters
    ----------
    set : {"a", "b"}
        The base parameter set (see :func:`wing_params`).
    **params
        Parameters replaced by name (``m_w``, ``friction_h``, ``sign_slope``, ...).

    Returns
    -------
    Model
        A built-in model for :func:`tpkit.transform`.
    """
    return _tpkit.builtin_model("wing", params, set)


def coulomb(**params) -> Model:
    """Coulomb friction, eq. (12).

    Parameters
    ----------
    **params
        ``fc`` (1.0) and ``slope`` (1000) of the smoothed sign.

    Returns
    -------
    Model
        A built-in model for :func:`tpkit.transform`.
    """
    return _tpkit.builtin_model("coulomb", params)


def viscous(**params) -> Model:
    """Viscous friction, eq. (2).

    Parameters
    ----------
    **params
        ``fv`` (0.4).

    Returns
    -------
    Model
        A built-in model for :func:`tpkit.transform`.
    """
    return _tpkit.builtin_model("viscous", params)


def coulomb_viscous(**params) -> Model:
    """Coulomb plus viscous friction, eq. (17).

    Parameters
    ----------
    **params
        ``fc``, ``fv`` and ``slope``.

    Returns
    -------
    Model
        A built-in model for :func:`tpkit.transform`.
    """
    return _tpkit.builtin_model("coulomb_viscous", params)


def stribeck(form: str = "rational", **params) -> Model:
    """Stribeck friction: rational (eq. 19) or exponential (eq. 3).

    Parameters
    ----------
    form : {"rational", "exp"}
        The form of the Stribeck curve.
    **params
        Its parameters by name (``delta`` for the exponential form).

    Returns
    -------
    Model
        A built-in model for :func:`tpkit.transform`.
    """
    name = {"rational": "stribeck_rational", "exp": "stribeck_exp"}.get(form)
    if name is None:
        raise ValueError(f"form must be 'rational' or 'exp', got {form!r}")
    return _tpkit.builtin_model(name, params)


def lugre(**params) -> Model:
    """The LuGre static map F(v, z) of eq. (21), with g(v) from the LuGre definition.

    Parameters
    ----------
    **params
        ``delta0``, ``delta1``, ``delta2``, ``fc``, ``fs``, ``vs``.

    Returns
    -------
    Model
        A built-in model for :func:`tpkit.transform`.
    """
    return _tpkit.builtin_model("lugre", params)


__all__ = ["Model", "wing_params", "aeroelastic_wing", "coulomb", "viscous", "coulomb_viscous", "stribeck", "lugre"]
