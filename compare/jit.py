"""Numba's ``njit`` with an on-disk cache that cannot serve stale code.

Numba's own cache (``@njit(cache=True)``) keys a compiled kernel on the
kernel's bytecode and on its own source file's time stamp only. It therefore
keeps serving the old machine code when

- a kernel **in another file** that this kernel calls (and, with
  ``inline="always"``, compiles into itself) is edited, or
- a **module-level constant** that the kernel reads (Numba freezes globals as
  compile-time constants) is changed in its own or another file.

:func:`njit` is a drop-in replacement used by every kernel of the project. With
``cache=True`` it adds to Numba's key a fingerprint of everything the kernel
depends on: the source of every file that defines a kernel it calls, directly
or through other kernels, and the value of every global it reads. Edit any of
them and the next run compiles afresh (and caches the new code beside the
old); leave them alone and the warm cache is used as before. Kernels should
still take tolerances as arguments (the project's rule, see
``compare.config``); the fingerprint is the safety net.

The hook is Numba's cache class: the dispatcher's ``_cache`` is replaced by a
subclass of ``numba.core.caching.FunctionCache`` whose ``_index_key`` appends
the fingerprint (tested in ``tests/test_jit_cache.py``).
"""

from __future__ import annotations

import hashlib
import types
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
from numba.core.caching import FunctionCache
from numba.core.registry import CPUDispatcher

__all__ = ["dependency_fingerprint", "njit"]


def _code_names(code: types.CodeType) -> set[str]:
    """Global and attribute names used by ``code`` and the code objects nested in it."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def _file_digest(path: str, memo: dict[str, str]) -> str:
    if path not in memo:
        try:
            memo[path] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError:  # a frozen or generated module: nothing to read
            memo[path] = "unreadable"
    return memo[path]


def _value_token(value) -> str | None:
    """A stable text for a global Numba would freeze as a constant, else None."""
    if isinstance(value, (bool, int, float, complex, str, bytes, type(None))):
        return repr(value)
    if isinstance(value, np.ndarray):
        return f"ndarray{value.dtype}{value.shape}:" + hashlib.sha256(
            np.ascontiguousarray(value).tobytes()).hexdigest()
    if isinstance(value, np.generic):
        return repr(value.item())
    if isinstance(value, tuple):
        parts = [_value_token(v) for v in value]
        return None if any(p is None for p in parts) else "(" + ",".join(parts) + ")"
    return None


def dependency_fingerprint(py_func: Callable) -> str:
    """SHA-256 of what the compiled ``py_func`` depends on beyond its own bytecode.

    Parameters
    ----------
    py_func : function
        The Python function of a kernel.

    Returns
    -------
    str
        Hex digest over (a) the source of every file defining a kernel that
        ``py_func`` calls, transitively, its own file included, and of every
        module it reaches through an attribute (``mod.kernel``), and (b) the
        value of every constant global it reads.
    """
    files: dict[str, str] = {}
    values: list[str] = []
    seen: set[int] = set()
    stack = [py_func]
    while stack:
        func = stack.pop()
        if id(func) in seen:
            continue
        seen.add(id(func))
        code = func.__code__
        _file_digest(code.co_filename, files)
        glb = func.__globals__
        for name in sorted(_code_names(code)):
            if name not in glb:
                continue
            value = glb[name]
            if isinstance(value, CPUDispatcher):
                stack.append(value.py_func)
            elif isinstance(value, types.ModuleType):
                src = getattr(value, "__file__", None)
                if src:
                    _file_digest(src, files)
                for attr in _code_names(code):
                    member = getattr(value, attr, None)
                    if isinstance(member, CPUDispatcher):
                        stack.append(member.py_func)
            else:
                token = _value_token(value)
                if token is not None:
                    values.append(f"{func.__module__}.{name}={token}")
    h = hashlib.sha256()
    for path in sorted(files):
        h.update(f"{path}:{files[path]}\n".encode())
    for v in sorted(values):
        h.update(v.encode() + b"\n")
    return h.hexdigest()


class _DependencyKeyedCache(FunctionCache):
    """Numba's function cache, keyed also on :func:`dependency_fingerprint`."""

    def _index_key(self, sig, codegen):
        return (*super()._index_key(sig, codegen), dependency_fingerprint(self._py_func))


def njit(*args, **options):
    """``numba.njit`` whose ``cache=True`` also keys on the kernel's dependencies.

    Takes exactly the arguments of :func:`numba.njit` (decorator with or
    without options). Without ``cache=True`` it is :func:`numba.njit`.
    """
    cache = bool(options.pop("cache", False))

    def decorate(func):
        dispatcher = numba.njit(**options)(func)
        if cache:
            dispatcher._cache = _DependencyKeyedCache(dispatcher.py_func)
        return dispatcher

    if args and callable(args[0]) and len(args) == 1:
        return decorate(args[0])
    if args:
        raise TypeError("compare.jit.njit takes the decorated function or keyword options only.")
    return decorate
