"""Systems shipped with symcontrol."""

from symcontrol.systems import vehicle

__all__ = ["vehicle"]
