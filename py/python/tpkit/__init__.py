"""tpkit: TP model transformation, convex hull manipulation and LMI control design."""
from ._tpkit import __version__

__all__ = ["__version__"]
