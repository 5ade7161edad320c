"""The version of symcontrol (written into files and provenance records)."""

__version__ = "0.2.0"
