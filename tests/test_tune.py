"""Tuning (issue 14): search spaces on the dataclasses, the protocol, seeds held out, the
objective, +tune=all then an evaluation sweep of the tuned presets, and the report's sections."""

from __future__ import annotations

import json
import math
import re
from dataclasses import fields

import numpy as np
import pandas as pd
import pytest
import yaml

from sweep_util import cli
from wmr_exp.core.controllers.registry import all_loops
from wmr_exp.experiment.compose import CONF_DIR, compose_plain
from wmr_exp.experiment.config import ConfigError, validate
from wmr_exp.experiment.sweep.plan import axes, plan_jobs
from wmr_exp.experiment.tune.objective import run_objective, trial_summary
from wmr_exp.experiment.tune.protocol import SWEEPER, TRAIN_SEED_MIN, Objective, tune_config
from wmr_exp.experiment.tune.space import check_inside, search_space
from wmr_exp.experiment.tune.study import tune_names, validate_study
from wmr_exp.experiment.tune.trial import train_overrides
from wmr_exp.report.factorial import main_effects
from wmr_exp.report.tuning import front

TUNE = ["+tune=classic_smc", SWEEPER]


def _loops():
    return [(loop.part, loop.name, loop.params) for loop in all_loops()]


def test_search_ranges_lie_inside_each_fields_bounds():
    n = 0
    for _, _, cls in _loops():
        for f in fields(cls):
            search = f.metadata.get("search")
            if not search:
                continue
            n += 1
            low, high, scale = search
            assert low < high and scale in ("log", "linear")
            for op, ok in (("gt", lambda b: low > b), ("ge", lambda b: low >= b),
                           ("lt", lambda b: high < b), ("le", lambda b: high <= b)):
                bound = f.metadata.get(op)
                assert bound is None or ok(bound), (cls.__name__, f.name, op, bound)
    assert n >= 10  # every loop with gains declares them


def test_every_preset_has_a_tune_file_and_its_gains_are_a_point_of_its_space():
    presets = sorted(p.stem for p in (CONF_DIR / "controller").glob("*.yaml"))
    assert tune_names() == presets
    for name in presets:
        cfg = compose_plain([f"+tune={name}", SWEEPER])
        space = search_space(cfg)
        assert space, name
        check_inside(cfg, space)  # the default gains are a candidate of the search
        assert cfg["controller"]["name"] == name


def test_fixed_keys_are_left_out_and_structure_kept():
    space = search_space(compose_plain(TUNE))
    assert "controller.inner.phi" not in space  # classic SMC keeps sign switching
    assert {"controller.inner.lam", "controller.inner.k", "controller.outer.k1"} <= set(space)
    assert space["controller.inner.k"].scale == "log"


def test_a_tuned_value_may_not_leave_its_range():
    cfg = compose_plain([*TUNE, "controller.inner.k=80"])
    with pytest.raises(ConfigError, match=r"controller.inner.k = 80.*outside its search range \[0.01, 50\]"):
        check_inside(cfg, search_space(cfg))
    with pytest.raises(ConfigError, match="controller.inner.k"):
        validate_study([*TUNE, "controller.inner.k=80"])


@pytest.mark.parametrize("extra, key", [
    (["seed=3"], "seed"),
    (["disturbance=step"], "disturbance"),
    (["scenario=fixed"], "scenario"),
    (["controller.inner.k=1,2"], "controller.inner.k"),
    (["+hydra.sweeper.params.controller.inner.k=interval(0,1000)"], "hydra.sweeper.params"),
    (["tune.train.seeds=[5]"], "tune.train.seeds"),
    (["tune.objective.terms.iae_pos_postt=1"], "tune.objective.terms.iae_pos_postt"),
    (["tune.n_trials=0"], "tune.n_trials"),
])
def test_a_bad_study_stops_before_it_starts(extra, key):
    with pytest.raises(ConfigError) as info:
        validate_study([*TUNE, *extra])
    assert info.value.key.startswith(key)


def _eval_seeds() -> set[int]:
    """Every seed an evaluation sweep (conf/sweep/*.yaml) or a plain run uses."""
    seeds = {int(compose_plain([])["seed"])}
    for path in (CONF_DIR / "sweep").glob("*.yaml"):
        jobs, _ = plan_jobs([f"+sweep={path.stem}"])
        for job in jobs:
            seeds |= {int(o.split("=", 1)[1]) for o in job if o.startswith("seed=")}
    return seeds


def test_training_and_evaluation_seeds_are_disjoint():
    train = set(tune_config(compose_plain(TUNE)).seeds)
    evaluation = _eval_seeds()
    assert train and evaluation and not (train & evaluation)
    assert min(train) >= TRAIN_SEED_MIN > max(evaluation)
    # and every training run is stochastic (a seed changes it): none is a copy of an evaluation run
    for _, overrides, seed in tune_config(compose_plain(TUNE)).train_runs:
        run, _ = validate(compose_plain(train_overrides(TUNE, overrides, seed)))
        assert run.scenario.randomize and run.sim.duration == 60.0


def test_a_tuned_preset_refuses_its_training_seeds():
    cfg = compose_plain(["controller=classic_smc"])
    cfg["controller"]["tuned"] = {"of": "classic_smc", "train_seeds": [1000, 1001]}
    validate(cfg)  # seed 0: held out
    cfg["seed"] = 1001
    with pytest.raises(ConfigError, match="seed = 1001: tuned classic_smc was tuned on seeds"):
        validate(cfg)


def test_objective_of_a_run_and_of_a_trial():
    obj = Objective({"iae_pos_post": 1.0, "control_effort": 1e-2}, penalty=50.0)
    ok = {"status": "ok", "iae_pos_post": 0.25, "control_effort": 30.0}
    assert run_objective(ok, obj) == pytest.approx(0.25 + 0.3)
    for status in ("diverged", "lost", "failed"):
        assert run_objective({**ok, "status": status}, obj) == 50.0
    assert run_objective({**ok, "control_effort": math.nan}, obj) == 50.0  # a missing term is no free lunch
    s = trial_summary([ok, {**ok, "status": "lost"}], obj)
    assert s["objective"] == pytest.approx((0.55 + 50.0) / 2)
    assert s["iae_pos_post"] == 0.25 and s["n_ok"] == 1 and s["status"] == "lost"


def test_pareto_front_of_known_points():
    x = np.array([1.0, 2.0, 3.0, 1.5, 4.0, np.nan])
    y = np.array([5.0, 2.0, 1.0, 6.0, 1.0, 0.0])
    assert front(x, y).tolist() == [0, 1, 2]  # (1.5, 6) and (4, 1) are dominated, NaN left out


def test_main_effects_of_an_additive_design():
    rows = []
    outer = {"a": 1.0, "b": -1.0}
    inner = {"p": 2.0, "q": 0.0, "ideal": -2.0}
    for o, eo in outer.items():
        for i, ei in inner.items():
            for scen, es in (("s1", 0.0), ("s2", 4.0)):
                for seed in (0, 1):
                    rows.append({"controller/outer": o, "controller/inner": i, "scenario": scen, "seed": seed,
                                 "status": "ok", "iae_pos_post": 10 + eo + ei + es + 0.1 * seed,
                                 "control_effort": np.nan if i == "ideal" else 3.0 + eo})
    e = main_effects(pd.DataFrame(rows), "iae_pos_post")
    assert e["outer"] == pytest.approx(outer) and e["inner"] == pytest.approx(inner)
    assert e["grand"] == pytest.approx(10 + 2 + 0.05)
    t = main_effects(pd.DataFrame(rows), "control_effort")  # torque metric: ideal left out
    assert set(t["inner"]) == {"p", "q"} and t["outer"] == pytest.approx(outer)


def test_factorial_sweep_crosses_every_outer_with_every_inner_loop():
    jobs, _ = plan_jobs(["+sweep=factorial"])
    outers = {lp.name for lp in all_loops() if lp.part == "outer"}
    inners = {lp.name for lp in all_loops() if lp.part == "inner"}
    pairs = {(next(o for o in j if o.startswith("controller/outer=")).split("=")[1],
              next(o for o in j if o.startswith("controller/inner=")).split("=")[1]) for j in jobs}
    assert {"ideal", "super_twisting"} <= inners and pairs == {(o, i) for o in outers for i in inners}
    cfg = compose_plain(["+sweep=factorial", "controller/outer=kanayama", "controller/inner=ideal"])
    assert cfg["controller"]["name"] == "kanayama+ideal"


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """+tune=all with a tiny budget, then the disturbance sweep of the tuned presets, from an
    empty working directory (as a fresh clone would have)."""
    cwd = tmp_path_factory.mktemp("tune")
    small = ["tune.n_trials=2", "sim.duration=6", "tune.train.seeds=[1000]"]
    t = cli("+tune=all", *small, "hydra/launcher=basic", cwd=cwd, timeout=600, check=True)
    e = cli("+sweep=disturbance", "controllers=tuned", "sim.duration=6", "disturbance=none,random", "seed=0",
            cwd=cwd, timeout=600, check=True)
    return cwd, t, e


def test_tune_all_writes_a_preset_per_controller_with_its_record(tuned):
    cwd, t, _ = tuned
    names = tune_names()
    assert f"tuned {len(names)} of {len(names)} controllers" in t.stderr
    for name in names:
        preset = yaml.safe_load((cwd / "outputs/tuned" / f"{name}.yaml").read_text())
        assert preset["name"] == f"{name}_tuned" and preset["tuned"]["train_seeds"] == [1000]
        rec = json.loads((cwd / "outputs/tuned" / f"{name}.json").read_text())
        assert rec["budget"] == {"n_trials": 2, "completed": 2, "batch": 2}
        assert rec["sampler"]["seed"] == 0 and rec["train"]["seeds"] == [1000]
        assert rec["code"]["git_commit"] and rec["code"]["code_hash"]
        hist = pd.read_parquet(cwd / "outputs/tuned" / f"{name}.trials.parquet")
        assert hist["trial"].tolist() == [0, 1]
        best = hist.loc[hist["objective"].idxmin()]
        if rec["default"]["objective"] < best["objective"]:  # no trial beat the defaults: they are kept
            assert preset["tuned"]["trial"] == "default"
            want, gains = rec["default"]["objective"], rec["default"]["params"]
        else:
            assert preset["tuned"]["trial"] == int(best["trial"])
            want, gains = best["objective"], {k: best[k] for k in rec["space"]}
        assert preset["tuned"]["objective"] == pytest.approx(want)
        assert preset["tuned"]["objective"] <= rec["default"]["objective"]  # never worse than the defaults
        for key, g in rec["space"].items():  # the tuned gains are the best ones, inside the range
            value = preset[key.split(".")[1]][key.split(".")[2]]
            assert value == pytest.approx(gains[key]) and g["low"] <= value <= g["high"]
        # each trial is a folder of ordinary run folders, one per training scenario x seed
        runs = sorted((cwd / "outputs/tune" / name / "trial_0").glob("*,seed=1000/metrics.json"))
        assert len(runs) == 7 and all((r.parent / "timeseries.parquet").is_file() for r in runs)


def main_job_presets() -> list[str]:
    """The presets the main job compares (sweep.presets), sorted; a subset of tune_names()."""
    presets = sorted(str(compose_plain([])["sweep"]["presets"]).split(","))
    assert set(presets) <= set(tune_names())
    return presets


def test_training_and_evaluation_runs_use_disjoint_seeds(tuned):
    cwd, _, _ = tuned
    train = pd.read_parquet(cwd / "outputs/tune/classic_smc/metrics.parquet")
    evaluation = pd.read_parquet(cwd / "outputs/sweeps/disturbance/metrics.parquet")
    assert set(train["seed"]) == {1000} and set(evaluation["seed"]) == {0}
    # the disturbance sweep evaluates sweep.presets (every preset has a tune file; not every one is in the main job)
    assert set(evaluation["controller"]) == {f"{p}{n}" for n in main_job_presets() for p in ("", "tuned/")}


def test_evaluation_report_states_the_protocol_and_shows_the_fronts(tuned):
    cwd, _, e = tuned
    sweep = cwd / "outputs/sweeps/disturbance"
    assert sorted(p.name for p in (sweep / "tuning").glob("*.json")) == [f"{n}.json" for n in main_job_presets()]
    html = (sweep / "report.html").read_text()
    for text in ("Tuning: protocol", "2 trials per controller", "seed 0", "disjoint from", "1000",
                 "Pareto fronts: tracking against control effort", "Pareto fronts: tracking against chattering",
                 "iae_pos_post", "inner.lam"):
        assert text in html, text
    assert (sweep / "report_figures" / "pareto-effort.svg").is_file()
    # numbered like the rest of the report, and the controller table says where tuned gains come from
    assert re.search(r"<caption><b>Table \d+\.</b> Each tuned preset against its default gains", html)
    assert re.search(r"<b>Figure \d+\. Pareto fronts: tracking against control effort", html)
    assert "tuned: best of 2 trials in [" in html


def test_a_study_resumes_from_its_run_folders(tuned):
    cwd, _, _ = tuned
    r = cli("+tune=classic_smc", "tune.n_trials=2", "sim.duration=6", "tune.train.seeds=[1000]", cwd=cwd,
            timeout=300, check=True)
    assert "; 2 reused ->" in r.stdout  # both trials' runs found on disk with the same identity
    assert "objective" in r.stderr  # progress: one line per trial with its objective


def test_training_scenarios_are_the_main_jobs_and_the_search_path_is_the_tuned_folder():
    from wmr_exp.names import TUNED_DIR

    _, hcfg = plan_jobs(["+sweep=disturbance"])
    main = set(axes({"disturbance": hcfg.hydra.sweeper.params.disturbance}, [])[0])
    runs = tune_config(compose_plain(TUNE)).train_runs
    assert {o for _, ovs, _ in runs for o in ovs if o.startswith("disturbance=")} == main
    assert all("scenario=drawn" in ovs for _, ovs, _ in runs)
    assert compose_plain(["+sweep=disturbance"])["scenario"] == compose_plain(["scenario=drawn"])["scenario"]
    assert f"wmr-tuned://{TUNED_DIR}" in list(hcfg.hydra.searchpath)
