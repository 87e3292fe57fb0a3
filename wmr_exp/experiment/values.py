"""Hydra's value overrides applied to plain containers, and their interpolations resolved.

Hydra applies the value overrides of a job (``key=v``, ``+key=v``, ``++key=v``, ``~key``) one
by one to its composed config with ``OmegaConf.update`` (``ConfigLoaderImpl``'s rules). On a
DictConfig that costs ~7 ms a job (copy, update, resolve), a third of a 20 s simulation; on the
plain containers of the composition it costs microseconds. :func:`apply_values` does the cases
whose outcome is plain assignment and returns None for the rest (a dict value, which Hydra
merges; a path through a list; a key that holds an interpolation or a mapping), where the
caller asks Hydra. A mistake Hydra would reject is a :class:`ConfigError` line.
tests/test_launcher.py checks the result against Hydra's for every job of every sweep file.
"""

from __future__ import annotations

import re
from typing import Any, Iterable

from omegaconf import OmegaConf
from omegaconf.errors import OmegaConfBaseException

from .config import ConfigError, shorten

_INTERP = "${"
_MISSING = object()


class InterpolationError(ConfigError):
    """A ``${...}`` that cannot be resolved here (in a sweep it may resolve in the job's own
    environment; if not, that run is recorded as failed)."""


def copy_tree(node: Any) -> Any:
    """Deep copy of plain containers (dicts, lists, scalars)."""
    if isinstance(node, dict):
        return {k: copy_tree(v) for k, v in node.items()}
    if isinstance(node, list):
        return [copy_tree(v) for v in node]
    return node


def _strings(node: Any, path: str = ""):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _strings(v, f"{path}.{k}" if path else str(k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _strings(v, f"{path}[{i}]")
    elif isinstance(node, str):
        yield path, node


def _allowed(node: dict) -> str:
    return ", ".join(map(str, node)) or "(none)"


def apply_values(task: dict, overrides: Iterable) -> dict | None:
    """Apply parsed value overrides to ``task`` (in place; returned) as Hydra would; None where
    applying them to plain containers could differ from Hydra (see the module docstring)."""
    for o in overrides:
        key, value = o.key_or_group, o.value()
        if isinstance(value, dict):
            return None  # Hydra merges a dict into the node
        parts = key.split(".")
        node = task
        for i, p in enumerate(parts[:-1]):
            child = node.get(p, _MISSING)
            if child is _MISSING and (o.is_add() or o.is_force_add()):
                child = node[p] = {}
            if child is _MISSING:
                raise ConfigError(key, None, f"no such key; allowed keys in {'.'.join(parts[:i]) or 'the config'}: "
                                             f"{_allowed(node)}")
            if not isinstance(child, dict):
                return None
            node = child
        leaf = parts[-1]
        current = node.get(leaf, _MISSING)
        if isinstance(current, str) and _INTERP in current:
            return None  # Hydra resolves it before deciding
        if o.is_delete():
            if current is _MISSING or current is None or current == "???":
                raise ConfigError(key, None, f"cannot delete: no such key; allowed keys: {_allowed(node)}")
            if value is not None and value != current:
                raise ConfigError(key, value, f"cannot delete: the value is {current!r}, not {value!r}")
            del node[leaf]
            continue
        if isinstance(current, dict):
            return None  # replacing or merging into a mapping: Hydra's rules are subtler
        if o.is_add():
            if current not in (_MISSING, None, "???") and not isinstance(value, list):
                raise ConfigError(key, value, "already set; override it without '+' (or force with '++')")
        elif not o.is_force_add() and current is _MISSING:
            parent = ".".join(parts[:-1])
            hint = "; select parts with disturbance=NAME or 'disturbance=[a,b]'" if key.startswith("disturbance.") else ""
            raise ConfigError(key, value, f"unknown key; allowed keys in {parent or 'the config'}: "
                                          f"{_allowed(node)}{hint} (add a new one with '+')")
        node[leaf] = value
    return task


_REFERENCE = re.compile(r"\$\{([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)\}")
_SCALARS = (str, int, float, bool, type(None))
_FAIL = object()


def resolve_references(task: dict) -> dict | None:
    """``task`` with each string that is exactly one absolute reference (``${a.b}``) replaced by
    the scalar it names, as OmegaConf resolves it, without building a DictConfig; None for any
    other interpolation (text around it, a resolver, a relative one, a container), left to OmegaConf."""

    def lookup(path: str, depth: int):
        node: Any = task
        for part in path.split("."):
            if not isinstance(node, dict) or part not in node:
                return _FAIL
            node = node[part]
        if isinstance(node, str) and _INTERP in node:
            m = _REFERENCE.fullmatch(node)
            return lookup(m.group(1), depth + 1) if m and depth < 8 else _FAIL
        return node if isinstance(node, _SCALARS) and node != "???" else _FAIL

    def walk(node: Any):
        if isinstance(node, dict):
            return {k: walk(v) for k, v in node.items()}
        if isinstance(node, list):
            return [walk(v) for v in node]
        if isinstance(node, str) and _INTERP in node:
            m = _REFERENCE.fullmatch(node)
            value = lookup(m.group(1), 0) if m else _FAIL
            if value is _FAIL:
                raise LookupError
            return value
        return node

    try:
        return walk(task)
    except LookupError:
        return None


def interpolation_reason(exc: Exception) -> str:
    """OmegaConf's reason a ``${...}`` cannot be resolved, on one short line."""
    return shorten(re.sub(r"^\w+ raised while resolving interpolation: ", "", str(exc).split("\n")[0]))


def resolve_values(data: dict) -> dict:
    """``data`` with its interpolations resolved as the job will resolve them (one that only
    Hydra can resolve, ``${hydra:...}``, is left to the job); :class:`InterpolationError` names
    the key of one that cannot be resolved."""
    found = [(k, v) for k, v in _strings(data) if _INTERP in v]
    if not found or any("hydra:" in v for _, v in found):
        return data
    fast = resolve_references(data)
    if fast is not None:
        return fast
    try:
        return OmegaConf.to_container(OmegaConf.create(data), resolve=True)
    except OmegaConfBaseException as exc:
        key = str(getattr(exc, "full_key", "") or found[0][0])
        value = dict(found).get(key, found[0][1])
        raise InterpolationError(key, value, f"cannot resolve this interpolation: {interpolation_reason(exc)}") from None


# resolvers whose result depends only on their arguments (not on time, environment or Hydra)
PURE_RESOLVERS = frozenset({"wmr_conf"})
_RESOLVER_CALL = re.compile(r"\$\{\s*([A-Za-z_][\w.]*)\s*:")
_HYDRA_REF = re.compile(r"\$\{\s*\.*hydra[.:}\s]")


def depends_on_job(task: dict) -> bool:
    """Whether an interpolation of ``task`` reads the hydra node or calls a resolver outside
    :data:`PURE_RESOLVERS` (its value may depend on Hydra's state, the time or the environment
    of the job, so only the job's own Hydra may resolve it)."""
    return any(_HYDRA_REF.search(s) or any(n not in PURE_RESOLVERS for n in _RESOLVER_CALL.findall(s))
               for _, s in _strings(task) if _INTERP in s)


def check_missing(node: Any, path: str = "") -> None:
    """ConfigError for the first mandatory value (``???``) left unset."""
    if isinstance(node, dict):
        for k, v in node.items():
            check_missing(v, f"{path}.{k}" if path else str(k))
    elif node == "???":
        hint = " (a CSV of waypoints with columns t,x,y)" if path == "trajectory.path" else ""
        raise ConfigError(path, "???", f"a value is required here{hint}: set {path}=...")
