"""Systems shipped with symcontrol."""

from . import vehicle

__all__ = ["vehicle"]
