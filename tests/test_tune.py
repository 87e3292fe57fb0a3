"""Tuning (issues 14, 22): search spaces on the dataclasses, the protocol, seeds held out, the
objective, an Optuna study in a journal file that resumes, +tune=NAME for any preset, an
evaluation sweep of the tuned presets, and the report's sections."""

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
from wmr_exp.experiment.compose import CONF_DIR, Parser, compose_plain
from wmr_exp.experiment.config import ConfigError, validate
from wmr_exp.experiment.sweep.plan import axes, plan_jobs
from wmr_exp.experiment.tune.objective import run_objective, trial_summary
from wmr_exp.experiment.tune.protocol import SWEEPER, TRAIN_SEED_MIN, Objective, tune_config
from wmr_exp.experiment.tune.space import check_inside, search_space
from wmr_exp.experiment.tune.study import study_argv, tune_names, validate_study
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


def test_every_preset_can_be_tuned_and_its_gains_are_a_point_of_its_space():
    presets = sorted(p.stem for p in (CONF_DIR / "controller").glob("*.yaml"))
    assert set(presets) <= set(tune_names()) and not any(n.startswith("tuned/") for n in tune_names())
    for name in presets:  # with or without a conf/tune/NAME.yaml
        cfg = compose_plain(study_argv([f"+tune={name}"]))
        space = search_space(cfg)
        assert space, name
        check_inside(cfg, space)  # the default gains are a candidate of the search
        assert cfg["controller"]["name"] == name
        # an inner loop is tuned with the paper's outer gains kept, unless the preset says otherwise
        outer = {k for k in space if k.startswith("controller.outer.")}
        assert bool(outer) == (name == "kanayama_only"), name


def test_a_name_that_is_no_preset_is_one_line():
    with pytest.raises(ConfigError, match=r"tune = 'pd_dobb': not a controller preset; allowed: all, .*classic_smc"):
        study_argv(["+tune=pd_dobb"])
    r = cli("+tune=pd_dobb")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "not a controller preset" in r.stderr


def test_fixed_keys_are_left_out_and_structure_kept():
    space = search_space(compose_plain(TUNE))
    assert "controller.inner.phi" not in space  # classic SMC keeps sign switching
    assert {"controller.inner.lam", "controller.inner.k"} <= set(space)
    assert not any(k.startswith("controller.outer.") for k in space)  # (15) keeps the paper's k1, k2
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
    (["tune.parts=[middle]"], "tune.parts"),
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


TUNED = ("classic_smc", "kanayama_only", "classic_smc_bl")  # a tune file's choices, both loops, no tune file


@pytest.fixture(scope="module")
def tuned(tmp_path_factory):
    """Three studies with a tiny budget, then the disturbance sweep of the tuned presets, from an
    empty working directory (as a fresh clone would have)."""
    cwd = tmp_path_factory.mktemp("tune")
    small = ["tune.n_trials=2", "sim.duration=6", "tune.train.seeds=[1000]"]
    t = [cli(f"+tune={name}", *small, cwd=cwd, timeout=600, check=True) for name in TUNED]
    e = cli("+sweep=disturbance", "controllers=tuned", f"sweep.presets='{','.join(TUNED)}'", "sim.duration=6",
            "disturbance=none,random", "seed=0", cwd=cwd, timeout=600, check=True)
    return cwd, t, e


@pytest.mark.xdist_group("tuned")
def test_each_study_writes_a_preset_with_its_record_and_its_journal(tuned):
    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    cwd, _, _ = tuned
    for name in TUNED:
        text = (cwd / "outputs/tuned" / f"{name}.yaml").read_text()
        preset = yaml.safe_load(text)
        assert preset["name"] == f"{name}_tuned" and preset["tuned"]["train_seeds"] == [1000]
        rec = json.loads((cwd / "outputs/tuned" / f"{name}.json").read_text())
        assert rec["budget"] == {"n_trials": 2, "completed": 2, "batch": 2}
        assert rec["sampler"]["seed"] == 0 and rec["train"]["seeds"] == [1000]
        assert rec["code"]["git_commit"] and rec["code"]["code_hash"] and rec["code"]["optuna"].split(".")[0] >= "4"
        # the header says what was searched and names a command that works (the fixture ran it)
        assert f"python -m wmr_exp +tune={name} " in text and f"Searched ({', '.join(rec['searched']['parts'])}" in text
        assert all(k in text for k in rec["searched"]["keys"])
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
        # Optuna's own record of the study, as optuna-dashboard loads it
        study = optuna.load_study(study_name=f"tune_{name}", storage=JournalStorage(JournalFileBackend(
            str(cwd / "outputs/tune" / name / "study.log"))))
        done = [t for t in study.trials if t.state.name == "COMPLETE"]
        assert sorted(t.number for t in done) == [0, 1]
        assert sorted(t.value for t in done) == pytest.approx(sorted(hist["objective"]))


@pytest.mark.xdist_group("tuned")
def test_training_and_evaluation_runs_use_disjoint_seeds(tuned):
    cwd, _, _ = tuned
    train = pd.read_parquet(cwd / "outputs/tune/classic_smc/metrics.parquet")
    evaluation = pd.read_parquet(cwd / "outputs/sweeps/disturbance/metrics.parquet")
    assert set(train["seed"]) == {1000} and set(evaluation["seed"]) == {0}
    assert set(evaluation["controller"]) == {f"{p}{n}" for n in TUNED for p in ("", "tuned/")}


@pytest.mark.xdist_group("tuned")
def test_evaluation_report_states_the_protocol_and_shows_the_fronts(tuned):
    cwd, _, e = tuned
    sweep = cwd / "outputs/sweeps/disturbance"
    assert sorted(p.name for p in (sweep / "tuning").glob("*.json")) == sorted(f"{n}.json" for n in TUNED)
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


@pytest.mark.xdist_group("tuned")
def test_a_study_continues_where_it_stopped(tuned):
    """More trials on the same study: Optuna's journal has the first two, so the count
    continues at 2 (the first two trials' runs are not run again)."""
    cwd, _, _ = tuned
    r = cli("+tune=classic_smc", "tune.n_trials=3", "sim.duration=6", "tune.train.seeds=[1000]", cwd=cwd,
            timeout=300, check=True)
    assert "objective" in r.stderr  # progress: one line per trial with its objective
    assert sorted(p.parent.name for p in (cwd / "outputs/tune/classic_smc").glob("trial_*/trial.json")) == \
        ["trial_0", "trial_1", "trial_2"]
    rec = json.loads((cwd / "outputs/tuned/classic_smc.json").read_text())
    assert rec["budget"]["completed"] == 3


def test_tune_all_runs_one_study_per_preset(monkeypatch):
    from wmr_exp import cli as wmr_cli

    seen = []
    monkeypatch.setattr(wmr_cli, "main", lambda argv: seen.append(argv) or 0)
    assert wmr_cli.tune_all(["+tune=all", "tune.n_trials=3"]) == 0
    assert seen == [[f"+tune={n}", "tune.n_trials=3"] for n in tune_names()]


def test_training_scenarios_are_the_main_jobs_and_the_search_path_is_the_tuned_folder():
    from wmr_exp.names import TUNED_DIR

    _, hcfg = plan_jobs(["+sweep=disturbance"])
    main = set(axes({"disturbance": hcfg.hydra.sweeper.params.disturbance}, [], Parser())[0])
    runs = tune_config(compose_plain(TUNE)).train_runs
    assert {o for _, ovs, _ in runs for o in ovs if o.startswith("disturbance=")} == main
    assert all("scenario=drawn" in ovs for _, ovs, _ in runs)
    assert compose_plain(["+sweep=disturbance"])["scenario"] == compose_plain(["scenario=drawn"])["scenario"]
    from hydra.core.plugins import Plugins
    from hydra.plugins.search_path_plugin import SearchPathPlugin

    from hydra_plugins.wmr_exp_tuned.search_path import TUNED, WmrExpSearchPath

    assert TUNED == f"wmr-tuned://{TUNED_DIR}"  # on every command's search path, whatever hydra.searchpath says
    assert WmrExpSearchPath in Plugins.instance().discover(SearchPathPlugin)


@pytest.mark.slow
def test_a_killed_study_resumes_from_its_journal(tmp_path):
    """SIGKILL while a trial runs, then the same command: Optuna's journal keeps the finished
    trials, the one left running is asked again with its gains, and the count goes on to the budget."""
    import os
    import signal
    import subprocess
    import sys
    import time

    import optuna
    from optuna.storages import JournalStorage
    from optuna.storages.journal import JournalFileBackend

    args = ["+tune=no_adapt", "tune.n_trials=4", "tune.batch=1", "sim.duration=6", "tune.train.seeds=[1000]"]
    proc = subprocess.Popen([sys.executable, "-m", "wmr_exp", *args], cwd=tmp_path, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    study_dir = tmp_path / "outputs/tune/no_adapt"
    deadline = time.monotonic() + 120
    while not (study_dir / "trial_2").exists() and time.monotonic() < deadline:  # trial 1 told, 2 running
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert (study_dir / "trial_2").exists()

    def study():
        return optuna.load_study(study_name="tune_no_adapt",
                                 storage=JournalStorage(JournalFileBackend(str(study_dir / "study.log"))))

    before = study().trials
    assert 2 <= sum(t.state.name == "COMPLETE" for t in before) < 4 and before[-1].state.name == "RUNNING"
    r = cli(*args, cwd=tmp_path, timeout=300, check=True)
    assert "tuned preset ->" in r.stdout
    after = study().trials
    complete = [t for t in after if t.state.name == "COMPLETE"]
    assert len(complete) == 4  # the budget, counted across both commands
    assert [t.number for t in after] == list(range(len(after)))  # numbers continue, none reused
    left = [t for t in before if t.state.name == "RUNNING"]
    for t in left:  # a trial the kill left running: failed, and its gains asked again
        assert after[t.number].state.name == "FAIL"
        assert any(c.params == t.params for c in complete)
