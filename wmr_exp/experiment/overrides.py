"""Hydra's value overrides applied to a plain dict, exactly as Hydra applies them to a config.

Hydra composes a job in two steps: the defaults list with the job's config-group choices
(the expensive part, ~65 ms for conf/), then the value overrides (``key=v``, ``+key=v``,
``++key=v``, ``~key``) one by one in order (``ConfigLoaderImpl._apply_overrides_to_config``).
Jobs that share their group choices therefore share the first step: it is done by Hydra once
per combination, and this module does the second on plain containers in microseconds.

Where the plain step could differ from Hydra's, :func:`apply_values` and :func:`resolve`
return None and the caller asks Hydra: a dict value (Hydra merges it), a path through a list
or a non-mapping, a key holding an interpolation, an interpolation that calls a resolver other
than ``wmr_conf`` or reads the ``hydra`` node. A mistake Hydra would reject raises
:class:`~wmr_exp.experiment.config.ConfigError` with one line naming the key and what is
allowed. tests/test_launcher.py checks the result against Hydra's own composition for
every job of every shipped sweep file and for each way out.
"""

from __future__ import annotations

import re
from typing import Any, Iterable

from omegaconf import OmegaConf

from .config import ConfigError

_INTERP = "${"
# resolvers whose result depends only on their arguments (not on time, environment or Hydra)
PURE_RESOLVERS = frozenset({"wmr_conf"})
_RESOLVER_CALL = re.compile(r"\$\{\s*([A-Za-z_][\w.]*)\s*:")
_HYDRA_REF = re.compile(r"\$\{\s*\.*hydra[.:}\s]")


def is_config_step(override, groups: frozenset[str]) -> bool:
    """Whether Hydra consumes ``override`` while composing (a config-group choice, a
    ``hydra.*``/``hydra/*`` override, a ``@package`` one) rather than as a value override
    applied afterwards; the rule of Hydra's ``defaults_list.Overrides``."""
    if override.is_hydra_override() or override.package is not None:
        return True
    return override.key_or_group in groups and not isinstance(override.value(), dict)


def copy_tree(node: Any) -> Any:
    """Deep copy of plain containers (dicts, lists, scalars)."""
    if isinstance(node, dict):
        return {k: copy_tree(v) for k, v in node.items()}
    if isinstance(node, list):
        return [copy_tree(v) for v in node]
    return node


def has_interpolation(node: Any) -> bool:
    if isinstance(node, dict):
        return any(has_interpolation(v) for v in node.values())
    if isinstance(node, list):
        return any(has_interpolation(v) for v in node)
    return isinstance(node, str) and _INTERP in node


def _strings(node: Any) -> Iterable[str]:
    if isinstance(node, dict):
        for v in node.values():
            yield from _strings(v)
    elif isinstance(node, list):
        for v in node:
            yield from _strings(v)
    elif isinstance(node, str):
        yield node


def _allowed(node: dict) -> str:
    return ", ".join(map(str, node)) or "(none)"


def _parent(data: dict, parts: list[str], create: bool):
    """The mapping holding ``parts[-1]``; None when the path cannot be followed plainly."""
    node = data
    for i, p in enumerate(parts[:-1]):
        child = node.get(p, _MISSING)
        if child is _MISSING and create:
            child = node[p] = {}
        if child is _MISSING:
            where = ".".join(parts[:i]) or "the config"
            raise ConfigError(".".join(parts), None, f"no such key; allowed keys in {where}: {_allowed(node)}")
        if not isinstance(child, dict):
            return None
        node = child
    return node


_MISSING = object()


def apply_values(task: dict, overrides: Iterable) -> dict | None:
    """Apply parsed value overrides to ``task`` (modified in place and returned) as Hydra
    would; None where the plain step could differ from Hydra's (see the module docstring)."""
    for o in overrides:
        key = o.key_or_group
        value = o.value()
        if isinstance(value, dict):
            return None  # Hydra merges a dict into the node
        hint = "; select parts with disturbance=NAME or 'disturbance=[a,b]'" if key.startswith("disturbance.") else ""
        parts = key.split(".")
        leaf = parts[-1]
        node = _parent(task, parts, create=o.is_add() or o.is_force_add())
        if node is None:
            return None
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
            raise ConfigError(key, value, f"unknown key; allowed keys in {parent or 'the config'}: "
                                          f"{_allowed(node)}{hint} (add a new one with '+')")
        node[leaf] = value
    return task


def resolve(task: dict) -> dict | None:
    """The resolved task config, as ``OmegaConf.to_container(cfg, resolve=True)`` gives it
    inside a job; None where an interpolation reads the hydra node or calls a resolver
    outside :data:`PURE_RESOLVERS` (its value may depend on Hydra's state or on the time)."""
    texts = [s for s in _strings(task) if _INTERP in s]
    if not texts:
        return task
    for s in texts:
        if _HYDRA_REF.search(s) or any(name not in PURE_RESOLVERS for name in _RESOLVER_CALL.findall(s)):
            return None
    return resolved(task)


def resolved(task: dict) -> dict:
    """``OmegaConf.to_container(OmegaConf.create(task), resolve=True)``: by
    :func:`resolve_references` where that applies, else by OmegaConf (whose errors it raises)."""
    fast = resolve_references(task)
    return fast if fast is not None else OmegaConf.to_container(OmegaConf.create(task), resolve=True)


_REFERENCE = re.compile(r"\$\{([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)\}")
_SCALARS = (str, int, float, bool, type(None))


def resolve_references(task: dict) -> dict | None:
    """``task`` with each string that is exactly one absolute reference (``${a.b}``) replaced
    by the scalar it names, as OmegaConf resolves it, without building a DictConfig (~4 ms a
    job for conf/); None for any other interpolation (text around it, a resolver, a relative
    or escaped one, a reference to a container or to a missing value), which OmegaConf resolves."""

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
                raise _Unresolved
            return value
        return node

    try:
        return walk(task)
    except _Unresolved:
        return None


_FAIL = object()


class _Unresolved(Exception):
    pass
