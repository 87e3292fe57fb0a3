"""Where loops are found by name: the built-ins, installed packages, any importable module.

A loop registers itself when its module is imported (:func:`wmr_exp.core.controllers.loop.
inner_loop`). :func:`find` looks a name up among

1. the built-in loops, every module of this package;
2. the loops of installed packages that declare an entry point in the group
   ``wmr_exp.controllers`` (the value: the module that defines the loop);
3. the loop defined by an explicitly named module (a config's ``module`` key), which need
   not be installed, only importable (``PYTHONPATH``).
"""

from __future__ import annotations

import contextlib
import importlib
import pkgutil
import sys
from pathlib import Path

from ...hashing import digest_files

ENTRY_POINT_GROUP = "wmr_exp.controllers"
BUILTIN_PREFIX = __name__.rpartition(".")[0] + "."
_LOOPS: dict = {"outer": {}, "inner": {}}
_LOADED = {"builtins": False, "entry_points": False}


class LoopError(ValueError):
    """A loop that cannot be found or loaded: the config ``key`` (kind, module), its
    ``value`` and what is ``allowed``."""

    def __init__(self, key: str, value, allowed: str):
        self.key, self.value, self.allowed = key, value, allowed
        super().__init__(f"{key} = {value!r}: {allowed}")


def register(loop) -> None:
    """Add ``loop``; a second loop of the same part and name from another module is an error."""
    if not loop.module.startswith(BUILTIN_PREFIX):
        _load_builtins()
    old = _LOOPS[loop.part].get(loop.name)
    if old is not None and old.module != loop.module:
        raise ValueError(f"{loop.part} loop {loop.name!r} of {loop.module} is already defined by {old.module}")
    _LOOPS[loop.part][loop.name] = loop


def is_builtin(loop) -> bool:
    return loop.module.startswith(BUILTIN_PREFIX)


def _load_builtins() -> None:
    if _LOADED["builtins"]:
        return
    _LOADED["builtins"] = True
    for info in pkgutil.iter_modules([str(Path(__file__).parent)]):
        if info.name not in ("loop", "registry"):
            importlib.import_module(BUILTIN_PREFIX + info.name)


def _load_entry_points() -> None:
    if _LOADED["entry_points"]:
        return
    _LOADED["entry_points"] = True
    from importlib.metadata import entry_points

    for ep in entry_points(group=ENTRY_POINT_GROUP):
        try:
            ep.load()
        except Exception as exc:  # noqa: BLE001 - one broken plug-in must not hide the others
            print(f"wmr_exp: warning: entry point {ep.name} = {ep.value} ({ENTRY_POINT_GROUP}) "
                  f"failed to load: {type(exc).__name__}: {exc}", file=sys.stderr)


def import_loop_module(module: str) -> None:
    """Import ``module`` (which registers its loops); LoopError naming it when that fails."""
    try:
        importlib.import_module(module)
    except Exception as exc:  # noqa: BLE001 - any failure of the user's module is reported the same way
        reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
        raise LoopError("module", module, f"cannot import it ({reason}); install the package that provides "
                                          "it or put it on PYTHONPATH") from None


def available(part: str) -> list[str]:
    """Names of every loop of ``part`` found so far (built-ins and installed packages)."""
    _load_builtins()
    _load_entry_points()
    return sorted(_LOOPS[part])


@contextlib.contextmanager
def restored():
    """Run a block, then put the registry back as it was before it: the loops the block's imports
    registered are forgotten (tests and tools that load loops of their own for a while)."""
    available("outer")   # the built-in and installed loops first, so they stay
    before = {part: dict(loops) for part, loops in _LOOPS.items()}
    try:
        yield
    finally:
        for part, loops in before.items():
            _LOOPS[part].clear()
            _LOOPS[part].update(loops)


def all_loops() -> list:
    """Every built-in and installed loop, outer first."""
    available("outer")
    return [loop for part in ("outer", "inner") for _, loop in sorted(_LOOPS[part].items())]


def find(part: str, name, module: str | None = None):
    """The loop ``name`` of ``part`` ("outer" or "inner"), importing ``module`` first if given."""
    if module is not None:
        if not isinstance(module, str) or not module:
            raise LoopError("module", module, "must be the dotted name of a Python module")
        import_loop_module(module)
        loop = _LOOPS[part].get(name)
        if loop is None or not _within(loop.module, module):
            here = sorted(n for n, lp in _LOOPS[part].items() if _within(lp.module, module))
            raise LoopError("kind", name, f"module {module} defines no {part} loop of that name"
                                          f" (it defines: {', '.join(here) or 'none'})")
        return loop
    _load_builtins()
    if name not in _LOOPS[part]:
        _load_entry_points()
    if not isinstance(name, str) or name not in _LOOPS[part]:
        raise LoopError("kind", name, f"allowed: {', '.join(available(part))} (a loop of your own: "
                                      f"set controller.{part}.module to the module that defines it)")
    return _LOOPS[part][name]


def _within(loop_module: str, module: str) -> bool:
    """Whether a loop defined in ``loop_module`` comes with importing ``module`` (it or a submodule)."""
    return loop_module == module or loop_module.startswith(module + ".")


def loop_sources(loop) -> dict[str, Path]:
    """The source files of a loop from outside wmr_exp: every ``*.py`` file of its top-level
    package (or its single module), by path relative to that package's parent folder."""
    if is_builtin(loop):
        return {}
    top = sys.modules[loop.module.partition(".")[0]]
    origin = Path(getattr(top, "__file__", None) or next(iter(top.__path__)))
    if origin.name == "__init__.py" or origin.is_dir():
        root = origin.parent if origin.name == "__init__.py" else origin
        return {p.relative_to(root.parent).as_posix(): p for p in sorted(root.rglob("*.py"))
                if "__pycache__" not in p.parts}
    return {origin.name: origin}


def loop_source_hash(loop) -> str:
    """sha256 of :func:`loop_sources` ("" for a built-in loop: the core's hash covers it)."""
    files = loop_sources(loop)
    return digest_files(sorted(files.items())) if files else ""
