"""Derived compositions (wmr_exp.experiment.derive) against Hydra's own, node by node.

For every shipped sweep file, every combination of group choices that compose_steps derives
from a sibling is compared with what Hydra composes for it: the same tree, key order, node
types, metadata and flags, hydra node included. Then the cases where a swap would be wrong
and Hydra must compose.
"""

from __future__ import annotations

import pytest
from hydra.core.config_store import ConfigStore
from omegaconf import DictConfig, ListConfig, OmegaConf

from wmr_exp.experiment import compose
from wmr_exp.experiment import derive
from wmr_exp.experiment.compose import CONF_DIR, group_names, step_of
from wmr_exp.experiment.sweep.plan import Parsed, job_config_overrides, plan_jobs

SWEEPS = sorted(p.stem for p in (CONF_DIR / "sweep").glob("*.yaml"))
HYDRA = ("hydra.sweep.dir=outputs/derive-test",)
# sweep file: (combinations of group choices, how many of them Hydra composes)
EXPECTED = {"ablation": (3, 3), "disturbance": (49, 7), "factorial": (80, 1), "offset": (14, 7), "paper": (4, 2),
            "stress": (77, 7), "timestep": (4, 4), "trajectory": (35, 7), "uncertainty": (7, 7),
            "repair": (56, 8), "repair_setup": (16, 8), "deadzone": (1, 1)}  # a hydra line first, as a multirun's steps have


def nodes(cfg, path="<root>"):
    """Every node of ``cfg``: path, class, own metadata (types, flags) and raw value."""
    meta = cfg._metadata
    extra = (meta.key_type, meta.element_type) if isinstance(cfg, (DictConfig, ListConfig)) else ()
    yield path, type(cfg).__name__, meta.ref_type, meta.object_type, meta.optional, meta.key, dict(meta.flags or {}), extra
    if isinstance(cfg, DictConfig):
        if cfg._is_none() or cfg._is_missing() or cfg._is_interpolation():
            yield path, "value", cfg._value()
            return
        for k in cfg.keys():
            yield from nodes(cfg._get_node(k), f"{path}.{k}")
    elif isinstance(cfg, ListConfig):
        if cfg._is_none() or cfg._is_missing() or cfg._is_interpolation():
            yield path, "value", cfg._value()
            return
        for i in range(len(cfg)):
            yield from nodes(cfg._get_node(i), f"{path}[{i}]")
    else:
        yield path, "value", cfg._value()


def steps_of(name: str) -> list[tuple]:
    jobs, _ = plan_jobs([f"+sweep={name}"])
    parse = Parsed()
    return list(dict.fromkeys(HYDRA + step_of(parse(job_config_overrides(job))) for job in jobs))


@pytest.fixture
def fresh():
    compose.compose_step.cache_clear()
    yield
    compose.compose_step.cache_clear()


@pytest.mark.parametrize("name", SWEEPS)
def test_every_derived_combination_of_every_sweep_file_is_what_hydra_composes(name, fresh, monkeypatch):
    steps = steps_of(name)
    compose.compose_steps(steps)
    compose.collect_steps()
    derived = [s for s in steps if s in compose._DERIVED]
    # composed by Hydra: one a preset (its options have defaults lists: not leaves) in all
    # but factorial, which sweeps controller/outer x controller/inner x disturbance (leaves)
    assert (len(steps), len(steps) - len(derived)) == EXPECTED[name]

    def no_hydra(*a, **k):  # a derived combination must not fall back to Hydra's composition
        raise AssertionError("composed by Hydra")

    got = {}
    with monkeypatch.context() as m:
        m.setattr(compose, "compose_config", no_hydra)
        for s in derived:
            got[s] = compose.compose_step(s)
    for s in derived:
        want = compose.compose_config(list(s), return_hydra_config=True)
        assert list(nodes(got[s])) == list(nodes(want)), s
        assert OmegaConf.to_yaml(got[s]) == OmegaConf.to_yaml(want), s


def test_only_leaf_groups_are_swapped():
    groups = group_names()
    # controller's options have defaults lists (outer, inner); +sweep is an append, not a choice
    assert derive.candidates(("controller=paper", "disturbance=step", "+sweep=disturbance"), groups) == {1: "disturbance"}
    assert derive.candidates(("disturbance=[step,random]", "trajectory=line"), groups) == {0: "disturbance", 1: "trajectory"}
    assert derive.candidates(("disturbance=nope",), groups) == {}  # no such option: Hydra says so
    anchor = derive.analyse(("controller=paper", "disturbance=none"), groups)
    assert set(anchor.leaves) == {"disturbance"}
    # a list of options cannot be an anchor (Hydra records no choice for it), only a sibling
    assert derive.analyse(("disturbance=[step,random]",), groups).leaves == {}


def test_siblings_differing_in_a_group_that_is_no_leaf_are_composed_by_hydra(fresh):
    a, b = ("controller=paper", "disturbance=none"), ("controller=no_adapt", "disturbance=none")
    cfg = compose.compose_step(a)
    assert derive.derive(a, cfg, derive.analyse(a, group_names()), b) is None
    compose.compose_steps([("disturbance=[step,random]",), ("disturbance=step",), ("disturbance=none",)])
    # a list of options is no anchor: the first single choice is, of the list too
    assert compose._DERIVED == {("disturbance=[step,random]",): ("disturbance=step",),
                                ("disturbance=none",): ("disturbance=step",)}


@pytest.fixture
def global_writer():
    """A sweep file (in the ConfigStore) that writes a key under disturbance from _global_."""
    cs = ConfigStore.instance()
    cs.store(group="sweep", name="_writes_disturbance", package="_global_",
             node={"disturbance": {"step": {"F": 123.0}}})
    yield "+sweep=_writes_disturbance"
    cs.repo["sweep"].pop("_writes_disturbance.yaml")


def test_a_group_another_config_writes_into_is_not_swapped(fresh, global_writer):
    groups = group_names()
    a, b = ("disturbance=none", global_writer), ("disturbance=step", global_writer)
    assert derive.candidates(a, groups) == {0: "disturbance"}  # looks like a leaf by its options
    assert derive.analyse(a, groups).leaves == {}  # but the defaults list says otherwise
    compose.compose_steps([a, b])
    compose.collect_steps()
    want = compose.compose_config(list(b), return_hydra_config=True)
    assert compose.compose_step(b).disturbance.step.F == want.disturbance.step.F == 123.0
    # the swap would have lost the other config's write
    naive = derive.derive(a, compose.compose_step(a), derive.Anchor({"disturbance": ("disturbance", "config")}), b)
    assert naive.disturbance.step.F == 2.0


def test_a_group_chosen_twice_is_left_to_hydra(fresh):
    assert derive.candidates(("disturbance=step", "disturbance=none"), group_names()) == {}
    compose.compose_steps([("disturbance=step", "disturbance=none"), ("disturbance=none", "disturbance=step")])
    assert not compose._DERIVED


def test_a_forked_process_forgets_its_parents_helper_tasks(fresh):
    import os
    import threading
    from concurrent.futures import Future

    never = Future()  # a task of a pool this process does not own: waiting for it would hang
    compose._HELPERS.append((os.getpid() + 1, None, never))
    compose._PENDING[("disturbance=step",)] = never
    t = threading.Thread(target=compose.collect_steps, daemon=True)
    t.start()
    t.join(10)
    assert not t.is_alive() and not compose._HELPERS and not compose._PENDING


def test_an_anchor_composed_from_other_config_sources_is_not_swapped(fresh):
    a, b = ("disturbance=none",), ("disturbance=step",)
    cfg = compose.compose_step(a)
    anchor = derive.analyse(a, group_names())
    assert derive.derive(a, cfg, anchor, b) is not None
    other = cfg.copy()
    other.hydra.runtime.config_sources[0].path = "/somewhere/else"  # e.g. a hydra.searchpath added to config.yaml
    assert derive.derive(a, other, anchor, b) is None
