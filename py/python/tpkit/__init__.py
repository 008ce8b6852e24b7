"""tpkit: TP model transformation, convex hull manipulation and LMI control design for qLPV systems.

A Python front end to the Rust crates of the same name, after Takarics & Baranyi, *Friction
Compensation in TP Model Form - Aeroelastic Wing as an Example System*.

>>> import tpkit
>>> tp = tpkit.transform(tpkit.models.coulomb(), [(-1, 1)], 200)
>>> tp.ranks
[1]
"""
from . import exceptions, executor, integral, interop, lmi, models, options, parameter_dependent, performance, plot, progress, sim
from ._tpkit import __version__
from .core import (AccuracyReport, DecayBound, HullCandidate, HullChoice, HullDiagnostics, Model, StartSpread, TPModel,
                   TransformReport, hull, hull_weights, transform, transform_samples)
from .exceptions import *  # noqa: F401,F403
from .integral import integral_action, split_integral_gains, with_integrators
from .interop import to_control
from .io import load
from .lmi import (DecayRateSearch, DesignPart, PoleRegion, Synthesis, VertexSystems, max_decay_rate, observer,
                  output_feedback, state_feedback, vertex_systems)
from .options import LmiStatus, Observed, SearchOutcome, SimStatus
from .parameter_dependent import (LyapunovDependence, ParameterDependentRate, lyapunov_dependence, max_parameter_dependent_rate,
                                  parameter_dependent_state_feedback)
from .performance import (InvariantEllipsoid, PerformanceDesign, h2_state_feedback, hinf_analysis, hinf_observer_loop,
                          hinf_state_feedback, state_feedback_ellipsoid, state_feedback_for_region)
from .sim import (BatchResult, ClosedLoopResponse, Plant, SignalMetrics, StabilityRegion, response_metrics, signal_metrics, simulate,
                  simulate_batch, simulate_wing, stability_region, wing_plant)
from .study import conservatism_ladder, wing_design, wing_study

__all__ = [
    "__version__", "TPModel", "Model", "TransformReport", "AccuracyReport", "HullDiagnostics",
    "HullChoice", "HullCandidate", "DecayBound", "StartSpread",
    "transform", "transform_samples", "hull", "hull_weights", "load",
    "output_feedback", "state_feedback", "observer", "vertex_systems", "VertexSystems", "Synthesis", "DesignPart",
    "max_decay_rate", "DecayRateSearch", "PoleRegion", "LmiStatus", "SearchOutcome", "SimStatus",
    "hinf_state_feedback", "h2_state_feedback", "hinf_analysis", "hinf_observer_loop", "PerformanceDesign",
    "state_feedback_for_region", "state_feedback_ellipsoid", "InvariantEllipsoid",
    "LyapunovDependence", "lyapunov_dependence", "parameter_dependent_state_feedback", "max_parameter_dependent_rate",
    "ParameterDependentRate",
    "integral_action", "with_integrators", "split_integral_gains",
    "simulate", "simulate_batch", "BatchResult", "stability_region", "StabilityRegion", "Observed", "simulate_wing", "wing_plant", "Plant", "ClosedLoopResponse", "SignalMetrics", "response_metrics", "signal_metrics", "wing_study", "wing_design", "conservatism_ladder",
    "to_control", "models", "lmi", "parameter_dependent", "performance", "integral", "sim", "interop", "options", "plot", "exceptions",
    "executor", "progress",
] + exceptions.__all__
