"""Scenario distributions (SPEC §5): drawn disturbance instances, drawn initial conditions,
magnitudes scaled and sized against the control authority, and the frame offset."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wmr_exp import run
from wmr_exp.experiment.config import ConfigError
from wmr_exp.core.disturbances import DISTURBANCES, drawable
from wmr_exp.experiment.compose import compose_plain
from wmr_exp.core.fields import MAX_BOUND, MIN_FACTOR

CONF = Path(__file__).resolve().parents[1] / "conf"
SHORT = "sim.duration=2"


def col(r, k):
    return r.timeseries[k].to_numpy()


def part_files():
    """Each shipped disturbance option as composed (generated from its dataclass)."""
    for kind in sorted(DISTURBANCES):
        for name, part in compose_plain([f"disturbance={kind}"])["disturbance"].items():
            yield kind, name, part


# ------------------------------------------------------------------ declared ranges
def test_every_shipped_part_declares_ranges_of_its_parameters():
    kinds = set()
    for stem, name, part in part_files():
        kinds.add(part["kind"])
        rng = part.get("ranges") or {}
        assert rng, f"{stem}.yaml: no ranges"
        cls = DISTURBANCES[part["kind"]]
        assert set(rng) <= set(drawable(cls)), stem
        magnitudes = {k for k in drawable(cls) if cls.__dataclass_fields__[k].metadata.get("magnitude")}
        assert set(rng) & magnitudes, f"{stem}.yaml: no range on a magnitude"
        for key, (lo, hi) in rng.items():
            assert lo <= hi, (stem, key)
    assert kinds == set(DISTURBANCES), "every kind has a shipped config"


def test_randomize_draws_within_the_ranges_per_seed_and_reproducibly():
    dist = "disturbance=[step,sinusoidal,friction]"
    fixed = run([dist, SHORT, "seed=3"])
    assert fixed.sim.drawn == {} and not fixed.sim.info["stochastic"]
    a = run([dist, SHORT, "seed=3", "scenario.randomize=true"])
    b = run([dist, SHORT, "seed=3", "scenario.randomize=true"])
    c = run([dist, SHORT, "seed=4", "scenario.randomize=true"])
    assert a.sim.drawn == b.sim.drawn and np.array_equal(col(a, "x"), col(b, "x"))
    assert a.sim.info["stochastic"]
    ranges = {name: part["ranges"] for _, name, part in part_files()}
    assert set(a.sim.drawn) == {f"{p}_{k}" for p in ("step", "sinusoidal", "friction") for k in ranges[p]}
    for key, v in a.sim.drawn.items():
        part, _, param = next((p, "_", key[len(p) + 1:]) for p in ranges if key.startswith(p + "_"))
        lo, hi = ranges[part][param]
        assert lo <= v <= hi, key
        assert v != c.sim.drawn[key]  # another seed, another instance
    # the drawn onset is the run's onset (test_drawn_values_reach_the_plant: and its size)
    assert a.sim.info["t_onset"] == a.sim.drawn["step_t0"]


def test_a_part_draws_from_its_own_stream():
    alone = run(["disturbance=step", SHORT, "seed=5", "scenario.randomize=true"])
    with_more = run(["disturbance=[step,random,payload]", SHORT, "seed=5", "scenario.randomize=true"])
    assert {k: v for k, v in with_more.sim.drawn.items() if k.startswith("step_")} == alone.sim.drawn


def test_drawn_values_reach_the_plant():
    r = run(["disturbance=step", "sim.duration=30", "seed=2", "scenario.randomize=true"])
    t0, F, T = (r.sim.drawn[f"step_{k}"] for k in ("t0", "F", "T"))
    t, d1, d2 = col(r, "t"), col(r, "d_1"), col(r, "d_2")
    assert np.all(d1[t < t0 - 1e-9] == 0.0) and np.allclose(d1[t >= t0 + 1e-9], F, rtol=1e-6)
    assert np.allclose(d2[t >= t0 + 1e-9], T, rtol=1e-6)


def test_bad_ranges_are_one_line_config_errors():
    cases = [
        ("+disturbance.step.ranges.F=[3,1]", "disturbance.step.ranges.F", "low <= high"),
        ("+disturbance.step.ranges.kind=[0,1]", "disturbance.step.ranges.kind", "allowed: t0, F, T"),
        ("+disturbance.step.ranges.t0=[-1,3]", "disturbance.step.ranges.t0[0]", ">= 0"),
        ("+disturbance.step.ranges.F=4", "disturbance.step.ranges.F", "[low, high]"),
    ]
    for override, key, words in cases:
        with pytest.raises(ConfigError) as exc:
            run(["disturbance=step", SHORT, override.replace("+disturbance.step.ranges", "++disturbance.step.ranges")])
        assert exc.value.key == key and words in str(exc.value), str(exc.value)
        assert "\n" not in str(exc.value)


# ------------------------------------------------------------------ stochastic flag
@pytest.mark.parametrize("overrides, stochastic", [
    (["disturbance=none"], False),
    (["disturbance=step"], False),
    (["disturbance=saturation"], False),
    (["disturbance=random"], True),
    (["disturbance=measurement_noise"], True),
    (["disturbance=param_mismatch"], True),
    (["disturbance=param_mismatch", "disturbance.param_mismatch.m_scale=1.2",
      "disturbance.param_mismatch.I_scale=1", "disturbance.param_mismatch.r_scale=1"], False),
    (["disturbance=none", "scenario.ic_pos=0.1"], True),
    (["disturbance=sinusoidal", "scenario.randomize=true"], True),
])
def test_a_run_says_whether_a_seed_changes_it(overrides, stochastic):
    a = run([*overrides, "sim.duration=0.5", "seed=1"])
    b = run([*overrides, "sim.duration=0.5", "seed=2"])
    assert a.sim.info["stochastic"] is stochastic
    assert (not np.array_equal(col(a, "x"), col(b, "x"))) is stochastic


# ------------------------------------------------------------------ initial condition
def test_initial_condition_drawn_around_q0():
    q0 = np.array([1.0, 1.0, math.pi / 6])
    seen = []
    for seed in range(6):
        r = run(["sim.duration=0.01", f"seed={seed}", "scenario=drawn"])
        d = r.sim.drawn
        assert abs(d["ic_dx"]) <= 0.5 and abs(d["ic_dy"]) <= 0.5 and abs(d["ic_dtheta"]) <= 0.5
        x0 = np.array([col(r, "x")[0], col(r, "y")[0], col(r, "theta")[0]])
        assert x0 == pytest.approx(q0 + [d["ic_dx"], d["ic_dy"], d["ic_dtheta"]], abs=1e-15)
        seen.append(d["ic_dx"])
    assert len(set(seen)) == 6
    plain = run(["sim.duration=0.01"])
    assert [col(plain, k)[0] for k in ("x", "y", "theta")] == pytest.approx(list(q0))


def test_wide_initial_conditions_include_large_heading_errors():
    big = []
    for seed in range(10):
        r = run(["sim.duration=0.01", f"seed={seed}", "scenario=drawn_wide", "controller=kanayama_only"])
        big.append(abs(col(r, "theta_e")[0]))
    assert max(big) > math.pi / 2
    assert max(big) <= math.pi


# ------------------------------------------------------------------ magnitudes
def test_scale_multiplies_magnitudes_and_divides_limits():
    base = run(["disturbance=[step,saturation]", "sim.duration=8", "disturbance.step.t0=1"])
    four = run(["disturbance=[step,saturation]", "sim.duration=8", "disturbance.step.t0=1", "scenario.scale=4"])
    t = col(base, "t")
    on = t > 1.0 + 1e-9
    assert col(four, "d_1")[on] == pytest.approx(4 * col(base, "d_1")[on]) and col(four, "d_1")[on][0] == 8.0
    assert np.abs(col(four, "tau_1")).max() <= 2.0 / 4 + 1e-12  # tau_max / scale
    assert np.abs(col(four, "tau_1")).max() == pytest.approx(0.5)
    # the onset is not a magnitude
    assert four.sim.info["t_onset"] == base.sim.info["t_onset"] == 1.0


def test_scale_of_parameter_factors_and_bounds():
    from wmr_exp.core.disturbances import instance
    from wmr_exp.core.disturbances.param_mismatch import ParamMismatch

    part = ParamMismatch(m_scale=1.25, I_scale=0.9, r_scale=None, bound_r=0.5)
    scaled, _ = instance(part, "param_mismatch", 0, s=4.0)
    assert scaled.m_scale == pytest.approx(2.0)            # 1 + 0.25 * 4
    assert scaled.I_scale == pytest.approx(0.6)            # 1 - 0.1 * 4
    assert scaled.bound_r == MAX_BOUND                     # 0.5 * 4, capped
    assert instance(part, "param_mismatch", 0, s=16.0)[0].I_scale == MIN_FACTOR


def test_dist_frac_is_the_peak_share_of_the_authority():
    # authority with tau_a = 2 N m per wheel, r = 0.05, b = 0.25: 80 N and 20 N m
    r = run(["disturbance=constant", "disturbance.constant.F=8", "disturbance.constant.T=1", "sim.duration=0.5"])
    assert r.sim.info["dist_frac"] == pytest.approx(max(8 / 80, 1 / 20))
    r = run(["disturbance=constant", "disturbance.constant.F=8", "disturbance.constant.T=1", "sim.duration=0.5",
             "scenario.tau_authority=1"])
    assert r.sim.info["dist_frac"] == pytest.approx(0.2)
    r = run(["disturbance=[constant,saturation]", "disturbance.constant.F=8", "disturbance.constant.T=1",
             "disturbance.saturation.tau_max=0.5", "sim.duration=0.5"])
    assert r.sim.info["dist_frac"] == pytest.approx(8 / 20)  # the torque limit is the authority


# ------------------------------------------------------------------ frame offset
def offset_pair(controller, dx, dy, trajectory="circle", duration=10):
    common = [f"controller={controller}", f"trajectory={trajectory}", f"sim.duration={duration}"]
    return run(common), run([*common, f"scenario.offset_x={dx}", f"scenario.offset_y={dy}"])


@pytest.mark.parametrize("controller", ["kanayama_only", "classic_smc"])
def test_translation_invariant_controllers_do_not_see_a_frame_offset(controller):
    base, moved = offset_pair(controller, 10.0, -7.0)
    assert col(moved, "x")[0] == pytest.approx(col(base, "x")[0] + 10.0)
    assert col(moved, "x_ref") == pytest.approx(col(base, "x_ref") + 10.0, abs=1e-9)
    assert col(moved, "y_ref") == pytest.approx(col(base, "y_ref") - 7.0, abs=1e-9)
    for k in ("x_e", "y_e", "theta_e", "tau_1", "tau_2", "v", "omega"):
        assert np.abs(col(moved, k) - col(base, k)).max() < 1e-6, k
    for k in ("iae_pos_post", "chatter_rms", "control_effort"):
        assert moved.metrics[k] == pytest.approx(base.metrics[k], rel=1e-6), k


def test_the_papers_controller_depends_on_the_frame_offset():
    base, moved = offset_pair("paper", 10.0, 0.0, duration=20)
    assert col(moved, "x_ref") == pytest.approx(col(base, "x_ref") + 10.0, abs=1e-9)
    # d_hat uses ||q||, the distance from the world origin: the torques and the estimates differ
    assert np.abs(col(moved, "tau_1") - col(base, "tau_1")).max() > 0.1
    assert moved.metrics["xi_1_final"] > 3 * base.metrics["xi_1_final"]
    assert moved.metrics["chatter_rms"] > 3 * base.metrics["chatter_rms"]
    assert moved.metrics["ss_err_pos"] > 10 * base.metrics["ss_err_pos"]
    # and far from the origin it diverges
    far = run(["controller=paper", "sim.duration=5", "scenario.offset_x=100"])
    assert far.status == "diverged" and far.metrics["t_diverge"] < 5


# ------------------------------------------------------------------ the statuses and the headline metrics
def test_saturation_loses_the_robot_and_says_so():
    r = run(["disturbance=saturation", "sim.duration=30"])
    assert r.status == "lost"
    e = np.hypot(col(r, "x_e"), col(r, "y_e"))
    assert e[col(r, "t") >= 27.0 - 1e-9].min() > 0.5  # beyond metrics.lost_pos over the last 10 %
    assert 0.0 <= r.metrics["t_diverge"] < 27.0 and math.isfinite(r.metrics["iae_pos_post"])
    assert run(["controller=classic_smc", "disturbance=saturation", "sim.duration=30"]).status == "ok"


def test_chatter_rms_separates_plain_from_dead_zone_adaptation_on_the_papers_setup():
    plain, dead = run([]), run(["controller=paper_deadzone"])
    assert plain.status == dead.status == "ok"
    assert plain.metrics["chatter_rms"] > 10 * dead.metrics["chatter_rms"]
    # the share of the power above 50 Hz cannot tell them apart
    assert plain.metrics["chattering_hf"] > 0.9 and dead.metrics["chattering_hf"] > 0.9


def test_the_default_sweep_is_evidence():
    """The main job (SPEC §6.2, issue 10): every scenario stochastic, >= 10 seeds, >= 60 s, and
    enough seeds for a Holm-corrected p < 0.05 over a family of its size."""
    from wmr_exp.experiment.compose import compose_plain
    from wmr_exp.experiment.config import validate
    from wmr_exp.report.stats import TEST_METRICS, min_p
    from wmr_exp.experiment.sweep.plan import job_config_overrides, plan_jobs

    jobs, _ = plan_jobs(["+sweep=disturbance"])
    seeds, scenarios, controllers = set(), set(), set()
    for job in jobs:
        values = dict(o.split("=", 1) for o in job if "=" in o and not o.startswith("+"))
        seeds.add(values["seed"])
        scenarios.add(values["disturbance"])
        controllers.add(values["controller"])
    assert len(seeds) >= 10
    for job in (j for j in jobs if j[0] == "controller=paper" and "seed=0" in j):
        cfg, _ = validate(compose_plain(job_config_overrides(job)))
        assert cfg.sim.duration >= 60
        assert cfg.scenario.randomize and cfg.scenario.ic_pos > 0 and cfg.scenario.ic_heading > 0
        assert all(part.ranges for part in cfg.disturbance.values())
        assert not cfg.output.mcap
    family = (len(controllers) - 1) * len(scenarios) * len(TEST_METRICS)  # an upper bound
    assert min_p(len(seeds)) * family < 0.05
