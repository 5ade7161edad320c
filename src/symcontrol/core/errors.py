"""Exceptions raised by symcontrol.

Every error derives from :class:`SymcontrolError` and from the matching
built-in exception, so ``except ValueError`` keeps working for callers that do
not know about symcontrol. Messages name the offending value and the rule it
breaks (the paper's condition, where there is one).
"""

from __future__ import annotations

__all__ = [
    "SymcontrolError",
    "InvalidSetError",
    "QuantizationError",
    "BoundError",
    "SpecificationError",
    "ModelSizeError",
    "ControllerDomainError",
    "ArgumentTypeError",
    "DynamicsError",
    "FileFormatError",
    "NotVerifiedError",
]


class SymcontrolError(Exception):
    """Base class of every error raised by symcontrol.

    ``fix``, where the raiser knows one, is the advice in two languages: ``(python, file)``, the
    Python call to change and the problem-file key to set. ``str(error)`` ends with the Python
    advice; :meth:`in_file_terms` gives the message a problem file's reader needs.

    Examples
    --------
    >>> error = BoundError("no bound", fix=("pass local=True", "set [growth_bound] local = true"))
    >>> str(error), error.in_file_terms()
    ('no bound: pass local=True', 'no bound: set [growth_bound] local = true')
    """

    def __init__(self, *args, fix: tuple[str, str] | None = None) -> None:
        super().__init__(*args)
        self.fix = fix

    def __str__(self) -> str:
        text = super().__str__()
        return text if self.fix is None else f"{text}: {self.fix[0]}"

    def in_file_terms(self) -> str:
        """The message with the advice in problem-file keys (the Python advice where there is no other)."""
        text = super().__str__()
        return text if self.fix is None else f"{text}: {self.fix[1]}"

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        # Shown, caught and pickled as the package exports them: symcontrol.SpecificationError.
        if cls.__module__ == __name__:
            cls.__module__ = "symcontrol"


class InvalidSetError(SymcontrolError, ValueError):
    """A box or union of boxes is malformed (empty, wrong dimension, NaN bounds)."""


class QuantizationError(SymcontrolError, ValueError):
    """Quantization parameters break a condition of Theorem 4.1 or of S_qD."""


class BoundError(SymcontrolError, ValueError):
    """A delta-FC bound or growth bound is malformed or cannot serve the request."""


class SpecificationError(SymcontrolError, ValueError):
    """A specification is malformed or cannot be honoured by the chosen model."""


class ModelSizeError(SymcontrolError, MemoryError):
    """A symbolic model would not fit the memory limit it was given."""

    def __new__(cls, *args, **kwargs):
        # MemoryError's own __new__ refuses a subclass laid out as Exception's; picklers that rebuild
        # an error by cls.__new__(cls) (tblib, which Dask and pytest-xdist install) need this one
        return Exception.__new__(cls, *args)


class ControllerDomainError(SymcontrolError, LookupError):
    """A concrete state is not related to any winning abstract state."""


class ArgumentTypeError(SymcontrolError, TypeError):
    """An argument is not of the kind the call needs (a function where a bound object is expected, ...)."""


class DynamicsError(SymcontrolError, ValueError):
    """A system's dynamics cannot be used as given: ``f`` or its flow is not finite where successors
    are computed, a closed-form flow does not solve ``x' = f(x, u)``, or a system is not the one a
    model was built from."""


SymcontrolError.__module__ = "symcontrol"


class NotVerifiedError(SymcontrolError, ValueError):
    """A verified model was required and an ingredient of it is an estimate, not a proof
    (``estimated`` lists them)."""

    def __init__(self, message: str, estimated: list[str] | None = None) -> None:
        super().__init__(message)
        self.estimated = list(estimated or [])


class FileFormatError(SymcontrolError, ValueError):
    """A file is not one symcontrol can read as it says: damaged, truncated, of another format
    version, or holding something other than what was asked for."""
