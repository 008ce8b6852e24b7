"""Exceptions raised by tpkit.

Every error is a :class:`TpkitError`; input errors are also :class:`ValueError`, so code written
against numpy conventions keeps working. An exception raised inside a user's model callable
propagates as itself, unchanged.
"""


class TpkitError(Exception):
    """Base class of every tpkit error."""


class InvalidInputError(TpkitError, ValueError):
    """Input the caller must fix (settings, tolerances, ranks, options)."""


class ShapeError(InvalidInputError):
    """An array or a model result has the wrong shape."""


class DomainError(InvalidInputError):
    """An empty, inverted or non-finite interval, a bad grid, or a point outside Omega."""


class DesignMismatchError(InvalidInputError):
    """A design combined with a model whose vertex systems (or their order) are not those it was
    designed on: the gains would be applied to the wrong vertices."""


class ModelEvaluationError(TpkitError, ArithmeticError):
    """The model returned NaN or Inf (the message names the grid point)."""


class HullError(TpkitError):
    """The weights cannot be made convex as requested (or a hull method did not converge)."""


class SolverError(TpkitError):
    """Clarabel could not be set up or failed numerically (not infeasibility: that is a status)."""


class SimulationError(TpkitError):
    """A simulation error turned into an exception by ``ensure_completed``."""


class PrecisionWarning(UserWarning):
    """A model returned values of lower precision than float64 (float32, float16): they are
    converted to float64, and their round-off sets the floor below which singular values count
    as zero."""


__all__ = [
    "PrecisionWarning",
    "TpkitError",
    "InvalidInputError",
    "ShapeError",
    "DomainError",
    "DesignMismatchError",
    "ModelEvaluationError",
    "HullError",
    "SolverError",
    "SimulationError",
]
