"""tpkit: TP model transformation, convex hull manipulation and LMI control design for qLPV systems.

A Python front end to the Rust crates of the same name, after Takarics & Baranyi, *Friction
Compensation in TP Model Form - Aeroelastic Wing as an Example System*.

>>> import tpkit
>>> tp = tpkit.transform(tpkit.models.coulomb(), [(-1, 1)], 200)
>>> tp.ranks
[1]
"""
from . import exceptions, interop, lmi, models, sim
from ._tpkit import TPModel, __version__
from .core import Model, hull, hull_weights, transform
from .exceptions import *  # noqa: F401,F403
from .interop import to_control
from .lmi import DecayRateSearch, Synthesis, max_decay_rate, observer, output_feedback, state_feedback, vertex_systems
from .sim import ClosedLoopResponse, response_metrics, signal_metrics, simulate_wing
from .study import wing_study

__all__ = [
    "__version__", "TPModel", "Model", "transform", "hull", "hull_weights",
    "output_feedback", "state_feedback", "observer", "vertex_systems", "Synthesis", "max_decay_rate", "DecayRateSearch",
    "simulate_wing", "ClosedLoopResponse", "response_metrics", "signal_metrics", "wing_study",
    "to_control", "models", "lmi", "sim", "interop", "exceptions",
] + exceptions.__all__
