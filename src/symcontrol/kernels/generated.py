"""Kernels generated for a user's system, compiled by numba and cached on disk.

A user's ``f`` is plain Python for one state and one input. To integrate it with
no Python call per (cell, input) pair, symcontrol writes a small module of
numba source around it -- the right-hand side as straight-line code when it can
be traced (:mod:`symcontrol.lang.tracing`), the integrator unrolled over scalars,
and the call into the covering rule of :mod:`symcontrol.kernels.posts` -- and
imports it. The module's name is a hash of its text and of the user functions
it calls, so a fresh process finds the compiled code in numba's on-disk cache
and compiles nothing; a changed ``f`` gets a new module.

User functions the generated code calls (an untraceable ``f``, a compiled flow,
a pointwise growth bound) are handed over through :func:`lookup`: the module
fetches them by key when it is imported.

The directory is ``$SYMCONTROL_CACHE_DIR``, else ``~/.cache/symcontrol/kernels``
(a temporary directory when neither is writable).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
import types
from pathlib import Path
from typing import Any, Callable

__all__ = ["lookup", "load_module", "fingerprint", "cache_dir"]

_REGISTRY: dict[str, Any] = {}
_MODULES: dict[str, types.ModuleType] = {}
_LOCK = threading.Lock()
_KEY = "__MODULE_KEY__"


def lookup(name: str) -> Any:
    """The object registered under ``name`` for a generated module (see :func:`load_module`)."""
    return _REGISTRY[name]


def cache_dir() -> Path:
    """Where generated modules (and numba's cache of them) live."""
    for candidate in (os.environ.get("SYMCONTROL_CACHE_DIR"), Path.home() / ".cache" / "symcontrol" / "kernels"):
        if not candidate:
            continue
        path = Path(candidate)
        try:
            path.mkdir(parents=True, exist_ok=True)
            probe = path / ".write-test"
            probe.write_text("")
            probe.unlink()
            return path
        except OSError:
            continue
    # Never reuse a shared temporary directory: another user could have put modules there.
    return Path(tempfile.mkdtemp(prefix="symcontrol-kernels-"))


def fingerprint(obj: Any, _seen: set[int] | None = None) -> str:
    """A hash of what a user function computes: its bytecode, constants and the values of the
    globals and closure cells it reads (recursively for functions it calls)."""
    seen = set() if _seen is None else _seen
    digest = hashlib.sha256()
    _feed(digest, obj, seen)
    return digest.hexdigest()[:20]


def _feed(digest, obj: Any, seen: set[int]) -> None:
    py_func = getattr(obj, "py_func", None)  # a numba dispatcher
    if py_func is not None:
        obj = py_func
    if isinstance(obj, types.FunctionType):
        if id(obj) in seen:
            digest.update(b"<recursive>")
            return
        seen.add(id(obj))
        # numba's cached code refers to the module that defined the function (its globals): two
        # modules with the same function must not share a cache entry, or loading it in a process
        # without the other module fails with "No module named ...".
        digest.update(f"defined in:{obj.__module__}".encode())
        _feed_code(digest, obj.__code__, obj, seen)
        for cell in obj.__closure__ or ():
            _feed(digest, cell.cell_contents, seen)
        _feed(digest, obj.__defaults__, seen)
        _feed(digest, sorted((obj.__kwdefaults__ or {}).items()), seen)
        return
    if isinstance(obj, types.ModuleType):
        digest.update(f"module:{obj.__name__}".encode())
        return
    if isinstance(obj, (int, float, complex, str, bytes, bool, type(None))):
        digest.update(f"{type(obj).__name__}:{obj!r}".encode())
        return
    if isinstance(obj, (tuple, list)):
        digest.update(f"seq{len(obj)}".encode())
        for item in obj:
            _feed(digest, item, seen)
        return
    tobytes = getattr(obj, "tobytes", None)
    if callable(tobytes):  # numpy arrays and scalars
        digest.update(f"array:{getattr(obj, 'dtype', '')}:{getattr(obj, 'shape', '')}".encode())
        digest.update(tobytes())
        return
    digest.update(f"object:{type(obj).__module__}.{type(obj).__qualname__}:{obj!r}".encode())


def _feed_code(digest, code: types.CodeType, function: types.FunctionType, seen: set[int]) -> None:
    digest.update(code.co_code)
    digest.update(repr(code.co_names).encode())
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            _feed_code(digest, const, function, seen)
        else:
            digest.update(repr(const).encode())
    scope = function.__globals__
    builtins = scope.get("__builtins__", {})
    modules = [scope[name] for name in code.co_names if isinstance(scope.get(name), types.ModuleType)]
    for name in code.co_names:
        if name in scope:
            _feed(digest, scope[name], seen)
        elif not (isinstance(builtins, dict) and name in builtins) and not hasattr(builtins, name):
            digest.update(f"attr:{name}".encode())
        # `params.K` or `helpers.g`: the values of the attributes f reads from modules it uses.
        for module in modules:
            if name in vars(module) and not isinstance(vars(module)[name], types.ModuleType):
                digest.update(f"{module.__name__}.{name}".encode())
                _feed(digest, vars(module)[name], seen)


def _dependencies_digest() -> bytes:
    """A hash of the symcontrol kernel sources that generated modules call (and numba inlines)."""
    here = Path(__file__).parent
    digest = hashlib.sha256()
    for name in ("posts.py", "rules.py", "templates.py", "startup.py"):
        digest.update((here / name).read_bytes())
    return digest.digest()


def load_module(source: str, objects: dict[str, Callable]) -> types.ModuleType:
    """Import the generated ``source`` (which may call ``lookup(f"{__MODULE_KEY__}:name")``).

    ``objects`` maps those names to the user functions they stand for; their
    fingerprints are part of the module's key.
    """
    digest = hashlib.sha256(source.encode())
    # numba's cache checks only the generated file's own stamp, so the kernels it inlines are part of the key.
    digest.update(_dependencies_digest())
    for name in sorted(objects):
        digest.update(f"{name}={fingerprint(objects[name])}".encode())
    key = "symcontrol_gen_" + digest.hexdigest()[:24]
    with _LOCK:
        module = _MODULES.get(key)
        if module is not None:
            return module
        for name, obj in objects.items():
            _REGISTRY[f"{key}:{name}"] = obj
        path = cache_dir() / f"{key}.py"
        text = source.replace(_KEY, key)
        if not path.exists() or path.read_text() != text:
            tmp = path.with_suffix(f".{os.getpid()}.tmp")
            tmp.write_text(text)
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(key, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[key] = module
        spec.loader.exec_module(module)
        _MODULES[key] = module
        return module
