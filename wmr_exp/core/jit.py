"""How the numerical core is compiled (Numba).

The engines are the only compiled functions with a Python entry point, and the only ones
cached on disk; their cache holds the routines they call. Scalar routines (the model and
the loops' step functions) are compiled into the engines that call them, without an entry
point of their own, which keeps the cold compile short; called from Python they run as
plain Python.

Numba invalidates a cached function only when its own file changes. The engines are
therefore generated files (:mod:`wmr_exp.core.engine_build`) whose name and text carry a hash
of every source they compile: the core's (:func:`core_source_hash`) and the selected loops'.
"""

from pathlib import Path

from numba import config, njit
from numba.core.registry import CPUDispatcher

from ..hashing import digest_files

OPTIONS = {"error_model": "numpy"}
CORE_DIR = Path(__file__).resolve().parent


def core_source_hash() -> str:
    """sha256 over the relative paths and bytes of every ``*.py`` file of the core."""
    return digest_files((p.relative_to(CORE_DIR).as_posix(), p) for p in sorted(CORE_DIR.rglob("*.py")))


class ScalarDispatcher(CPUDispatcher):
    """A routine compiled only into engines; a call from Python runs ``py_func``."""

    def __call__(self, *args, **kwargs):
        return self.py_func(*args, **kwargs)


def scalar(fn):
    """Decorate a scalar routine of the core or of a loop (see the module docstring)."""
    if config.DISABLE_JIT or isinstance(fn, CPUDispatcher):
        return fn
    return ScalarDispatcher(py_func=fn, targetoptions={
        "nopython": True, "no_cpython_wrapper": True, "no_cfunc_wrapper": True, **OPTIONS})


def engine(fn):
    """Decorate an engine: compiled, cached on disk (keyed by its generated file's content)."""
    return njit(cache=True, no_cfunc_wrapper=True, **OPTIONS)(fn)


def compiled(fn):
    """A compiled copy of scalar routine ``fn`` that Python can call (tests, notebook loops)."""
    return njit(**OPTIONS)(getattr(fn, "py_func", fn))
