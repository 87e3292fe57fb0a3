"""How the numerical core is compiled (Numba).

The engines are the only compiled functions with a Python entry point, and the only ones
cached on disk; their cache holds the routines they call. Scalar routines (the model and
the loops) are compiled into the engines that call them, without an entry point of their
own, which keeps the cold compile short; called from Python they run as plain Python.

Numba invalidates a cached function only when its own file changes, so an edit to a
routine in another file would leave an engine stale. The engines' cache entries are
therefore stamped with a hash of every source file of the core.
"""

import hashlib
from pathlib import Path

from numba import config, njit
from numba.core import caching
from numba.core.registry import CPUDispatcher

OPTIONS = {"error_model": "numpy"}
CORE_DIR = Path(__file__).resolve().parent


def core_source_hash() -> str:
    """sha256 over the relative paths and bytes of every ``*.py`` file of the core."""
    h = hashlib.sha256()
    for path in sorted(CORE_DIR.rglob("*.py")):
        h.update(path.relative_to(CORE_DIR).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


_STAMP = core_source_hash()


class _CoreStamp:
    def get_source_stamp(self):
        return _STAMP


class _CoreCacheImpl(caching.CompileResultCacheImpl):
    _locator_classes = [type(cls.__name__, (_CoreStamp, cls), {})
                        for cls in caching.CompileResultCacheImpl._locator_classes]


class _CoreFunctionCache(caching.FunctionCache):
    _impl_class = _CoreCacheImpl


class ScalarDispatcher(CPUDispatcher):
    """A routine compiled only into engines; a call from Python runs ``py_func``."""

    def __call__(self, *args, **kwargs):
        return self.py_func(*args, **kwargs)


def scalar(fn):
    """Decorate a scalar routine of the core (see the module docstring)."""
    if config.DISABLE_JIT:
        return fn
    return ScalarDispatcher(py_func=fn, targetoptions={
        "nopython": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True, **OPTIONS})


def engine(fn):
    """Decorate an engine: compiled, cached on disk (stamped with the core's hash)."""
    disp = njit(no_cfunc_wrapper=True, **OPTIONS)(fn)
    if not config.DISABLE_JIT:
        disp._cache = _CoreFunctionCache(disp.py_func)  # what Dispatcher.enable_caching does
    return disp


def compiled(fn):
    """A compiled copy of scalar routine ``fn`` that Python can call (tests, notebook loops)."""
    return njit(**OPTIONS)(getattr(fn, "py_func", fn))
