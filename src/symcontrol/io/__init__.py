"""Input and output: files, SCOTS's formats, C code and figures.

:mod:`.files` (:func:`~symcontrol.io.files.load`: whatever a ``.scz`` file holds), :mod:`.scs`
(SCOTS v0.2's ``.scs`` text files, both ways), :mod:`.export` (a self-contained C99 controller)
and :mod:`.plotting` (the figures). It imports control, synthesis and everything below, never
:mod:`symcontrol.scale`.
"""

import importlib

_MODULES = ("files", "scs", "export", "plotting")


def __getattr__(name: str):
    # sc.io.scs and the others load on first use (matplotlib only when a figure is drawn)
    if name in _MODULES:
        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(list(globals()) + list(_MODULES))
