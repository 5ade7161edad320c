"""Languages for functions: the tracer, interval arithmetic and the expression language.

:mod:`.tracing` runs a user's ``f`` (or ``g``) on symbolic states and records a straight-line
tape; :mod:`.interval` evaluates tapes over boxes with outward rounding (sound enclosures and
interval Jacobians); :mod:`.expressions` reads the whitelisted arithmetic of problem files and
compiles it for the interpreter of :mod:`symcontrol.kernels.interpreter`. It imports the
kernels and the core only.
"""
