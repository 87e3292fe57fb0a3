"""A combination's composition derived from a sibling's: leaf-group choices swapped.

Hydra composes a combination of group choices in ~0.1 s: the defaults list, then each config
of it loaded and merged in order. Two combinations that differ only in the choice of *leaf*
groups give configs that differ only under those groups' packages and in what the hydra node
records of the choices. A group G is a leaf in a composition when:

* the choice is a plain ``G=option`` (or ``G=[a,b]``) override, G is not under ``hydra/``,
  and every option involved is a config without a defaults list or a ``@package`` header;
* the anchor's defaults list has exactly one entry for G and no other entry that can write
  under G's package: none whose package is G's or below it, and none whose package is above
  it (``_global_``, a parent group's) whose config has a key on G's path.

:func:`derive` then builds the sibling as Hydra would: the anchor copied, G's node replaced
by its options merged as Hydra merges them (its own ``_load_single_config``), and
``hydra.runtime.choices``, ``hydra.overrides.task`` and ``hydra.job.override_dirname`` set
from the sibling's overrides; it returns None wherever a condition fails, and the caller
composes with Hydra. tests/test_derive.py compares every derived combination of every shipped
sweep file with Hydra's own composition, node by node, flags included.
"""

from __future__ import annotations

import copy
import functools
from dataclasses import dataclass

from omegaconf import DictConfig, OmegaConf, flag_override, open_dict, read_write

_ABSENT = object()


@dataclass(frozen=True)
class Anchor:
    """What :func:`analyse` learnt of a composition: per leaf group, (package, parent)."""

    leaves: dict


@functools.lru_cache(maxsize=1)
def _loader():
    """A Hydra config loader over conf/ (what compose.compose_step composes from)."""
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.utils import create_config_search_path
    from hydra.core.plugins import Plugins

    from .compose import CONF_DIR

    Plugins.instance()
    return ConfigLoaderImpl(config_search_path=create_config_search_path(str(CONF_DIR)))


@functools.lru_cache(maxsize=512)
def _leaf_option(path: str) -> bool:
    """Whether the config at ``path`` (``group/option``) exists, has no defaults list and no
    ``@package`` header."""
    try:
        res = _repository().load_config(path)
    except Exception:  # noqa: BLE001 - unreadable: not a leaf (Hydra reports it)
        return False
    return (res is not None and isinstance(res.config, DictConfig) and not res.defaults_list
            and res.header.get("package") is None and "defaults" not in res.config)


@functools.lru_cache(maxsize=1)
def _repository():
    """The repository Hydra composes conf/config.yaml from (its ``hydra.searchpath`` added, as
    Hydra adds it), caching each config it loads, as Hydra does within one composition (what it
    loads is copied into the composition, never changed)."""
    return _loader()._parse_overrides_and_create_caching_repo("config", [])[1]


@functools.lru_cache(maxsize=1)
def _parser():
    from hydra.core.override_parser.overrides_parser import OverridesParser

    return OverridesParser.create()


@functools.lru_cache(maxsize=4096)
def _parse_line(line: str):
    return _parser().parse_override(line)


def _parse(step: tuple) -> tuple:
    """Hydra's parse of ``step``'s lines (a memo a line; read-only)."""
    return tuple(_parse_line(line) for line in step)


def _options(override) -> list | None:
    """The options a plain group-choice override selects, else None."""
    from hydra.core.override_parser.types import OverrideType

    if (override.type != OverrideType.CHANGE or override.package is not None or override.is_hydra_override()
            or override.key_or_group.startswith("hydra")):
        return None
    value = override.value()
    options = value if isinstance(value, list) else [value]
    if not options or not all(isinstance(o, str) and o for o in options):
        return None
    if not all(_leaf_option(f"{override.key_or_group}/{o}") for o in options):
        return None
    return options


def candidates(step: tuple, groups: frozenset) -> dict:
    """Position -> group of the lines of ``step`` that choose options of a leaf-looking group
    (what a sibling may swap); a group chosen twice is left to Hydra, which refuses it."""
    parsed = _parse(step)
    keys = [o.key_or_group for o in parsed]
    return {i: o.key_or_group for i, o in enumerate(parsed)
            if o.key_or_group in groups and keys.count(o.key_or_group) == 1 and _options(o) is not None}


def clear() -> None:
    """Forget the configs read from conf/ (they may have changed on disk)."""
    for cached in (_loader, _repository, _leaf_option):
        cached.cache_clear()


def _writes_under(content, rel: str) -> bool:
    node = OmegaConf.to_container(content, resolve=False) if OmegaConf.is_config(content) else content
    for part in rel.split("."):
        if not isinstance(node, dict):
            return node is not None
        node = node.get(part, _ABSENT)
        if node is _ABSENT:
            return False
    return True


def analyse(step: tuple, groups: frozenset) -> Anchor:
    """The leaf groups of ``step``'s composition (see the module docstring), from its
    defaults list (~60 ms: Hydra's ``compute_defaults_list``)."""
    from hydra.types import RunMode

    cands = candidates(step, groups)
    parsed = _parse(step)
    single = {g for i, g in cands.items() if not isinstance(parsed[i].value(), list)}
    if not single or any(o.key_or_group.startswith("hydra.searchpath") for o in parsed):
        return Anchor({})
    loader = _loader()
    defaults = loader.compute_defaults_list("config", list(step), RunMode.RUN).defaults
    repo = _repository()
    leaves = {}
    for group in sorted(single):
        pkg = group.replace("/", ".")
        own = [d for d in defaults if not d.is_self and (d.config_path or "").startswith(group + "/")
               and (d.config_path or "").count("/") == group.count("/") + 1]
        if len(own) != 1 or own[0].package != pkg:
            continue
        clash = False
        for d in defaults:
            if d is own[0]:
                continue
            p = d.package or ""
            if p == pkg or p.startswith(pkg + "."):
                clash = True
            elif p == "" or pkg.startswith(p + "."):
                res = repo.load_config(d.config_path)
                clash = res is None or _writes_under(res.config, pkg[len(p) + 1:] if p else pkg)
            if clash:
                break
        if not clash:
            leaves[group] = (pkg, own[0].parent)
    return Anchor(leaves)


def _same_sources(cfg: DictConfig) -> bool:
    """Whether ``cfg`` was composed from the config sources this module reads options from
    (a ``hydra.searchpath`` in the primary config would add others)."""
    mine = [(src.provider, src.path) for src in _repository().get_sources()]
    return [(src.provider, src.path) for src in cfg.hydra.runtime.config_sources] == mine


def derive(anchor_step: tuple, anchor_cfg: DictConfig, anchor: Anchor, step: tuple) -> DictConfig | None:
    """``step``'s composition from ``anchor_step``'s (``anchor_cfg``, analysed as ``anchor``),
    or None where they differ in more than the choices of the anchor's leaf groups."""
    from hydra._internal.config_loader_impl import get_overrides_dirname
    from hydra.core.default_element import ResultDefault

    if len(step) != len(anchor_step) or not anchor.leaves or not _same_sources(anchor_cfg):
        return None
    mine, theirs = _parse(step), _parse(anchor_step)
    swaps = []
    for a, b in zip(theirs, mine):
        if a.input_line == b.input_line:
            continue
        if a.key_or_group != b.key_or_group or a.key_or_group not in anchor.leaves or a.type != b.type:
            return None
        options = _options(b)
        if options is None:
            return None
        swaps.append((b, options))
    loader, repo = _loader(), _repository()
    cfg = copy.deepcopy(anchor_cfg)
    for override, options in swaps:
        group = override.key_or_group
        pkg, parent = anchor.leaves[group]
        merged = OmegaConf.create()
        with flag_override(merged, "no_deepcopy_set_nodes", True):
            for option in options:
                loaded = loader._load_single_config(
                    ResultDefault(config_path=f"{group}/{option}", parent=parent, package=pkg), repo)
                merged.merge_with(loaded.config)
        head, _, last = pkg.rpartition(".")
        target = OmegaConf.select(cfg, head) if head else cfg
        if not isinstance(target, DictConfig) or last not in target:
            return None
        with read_write(target), open_dict(target):
            target[last] = OmegaConf.select(merged, pkg)
        choices = cfg.hydra.runtime.choices
        with open_dict(choices):
            if isinstance(override.value(), list):
                choices.pop(group, None)  # Hydra records no choice for a list of options
            else:
                choices[group] = override.value()
    app = [o for o in mine if not o.is_hydra_override()]
    h = cfg.hydra
    h.overrides.task = [o.input_line for o in app]
    od = h.job.config.override_dirname
    h.job.override_dirname = get_overrides_dirname(overrides=app, kv_sep=od.kv_sep, item_sep=od.item_sep,
                                                   exclude_keys=od.exclude_keys)
    return cfg
