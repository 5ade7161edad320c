"""Input and output: files, SCOTS's formats, C code and figures.

:mod:`.files` (:func:`~symcontrol.io.files.load`: whatever a ``.scz`` file holds), :mod:`.scs`
(SCOTS v0.2's ``.scs`` text files, both ways), :mod:`.export` (a self-contained C99 controller)
and :mod:`.plotting` (the figures). It imports control, synthesis and everything below, never
:mod:`symcontrol.scale`.
"""
