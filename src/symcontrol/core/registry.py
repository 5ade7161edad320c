"""Registries of types by key: the region of a file record, the specification of a kind, the
controller of a result type. A type registers itself when its class statement runs."""

from __future__ import annotations

__all__ = ["register"]


def register(registry: dict, key, cls: type, what: str) -> None:
    """Enter ``cls`` under ``key``; a second class for a taken key is refused (``TypeError``).

    The same class made again (a dataclass with ``slots=True`` is remade; a module reloaded)
    replaces itself."""
    known = registry.get(key)
    if known is not None and (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
        name = getattr(key, "__name__", repr(key))
        raise TypeError(f"{what} {name} is already {known.__module__}.{known.__qualname__}'s: "
                        f"{cls.__qualname__} needs a key of its own")
    registry[key] = cls
