"""The claims' verdicts and the generated findings on small tables whose answers are known
(no simulation: a metrics table and configs written here)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from wmr_exp.report import claims as C
from wmr_exp.report import findings as FD
from wmr_exp.report.evidence import Evidence, build, fail_text, failures, t_fail
from wmr_exp.report.load import Sweep

ASMC = {"kind": "asmc", "beta1": 5.0, "beta2": 1.0, "eps1": 4 / 3, "eps2": 0.5, "adaptation": "plain"}
CONFIGS = {
    "paper": {"controller": {"outer": {"kind": "paper"}, "inner": ASMC}},
    "paper_deadzone": {"controller": {"outer": {"kind": "paper"}, "inner": {**ASMC, "adaptation": "deadzone"}}},
    "classic_smc": {"controller": {"outer": {"kind": "paper"}, "inner": {"kind": "smc", "lam": 5.0}}},
}
HORIZON = 60.0


def scen_cfg(parts: dict) -> dict:
    return {"disturbance": parts, "sim": {"duration": HORIZON, "tol_s": 0.01, "tol_pos": 0.02, "tol_theta": 0.02},
            "metrics": {"t_transient": 5.0, "lost_pos": 0.5}}


SCENARIOS = {"none": scen_cfg({}), "step": scen_cfg({"step": {"kind": "step", "F": 2.0}}),
             "saturation": scen_cfg({"saturation": {"kind": "saturation", "tau_max": 2.0}})}


def table(rows: list[dict]) -> pd.DataFrame:
    base = {"status": "ok", "s_band_frac": 1.0, "s1_max_post": 0.001, "s2_max_post": 0.001, "conv_time": 3.0,
            "ss_err_pos": 1e-5, "peak_err_post": 1e-3, "xi_0_rate": 0.0, "xi_1_rate": 0.0, "xi_2_rate": 0.0,
            "xi_0_final": 1.0, "xi_1_final": 1.0, "xi_2_final": 1.0, "t_diverge": math.inf}
    df = pd.DataFrame([{**base, **r} for r in rows])
    df["controller_label"] = df["controller"]
    df["run_dir"] = [f"run{i}" for i in range(len(df))]
    return df


def evidence(df: pd.DataFrame, controllers=("paper", "paper_deadzone", "classic_smc"), scenarios=None) -> Evidence:
    scenarios = list(scenarios or dict.fromkeys(df["scenario"]))
    sweep = Sweep(root=Path("."), name="t", df=df, override_keys=["controller", "scenario", "seed"],
                  scenario_keys=["scenario"], fixed={}, controllers=list(controllers), scenarios=scenarios,
                  seeds=sorted(set(df["seed"])))
    return build(sweep, {c: CONFIGS[c] for c in controllers}, {s: SCENARIOS[s] for s in scenarios}, {})


def runs(controller, scenario, n=10, **kw):
    return [{"controller": controller, "scenario": scenario, "seed": i, **kw} for i in range(n)]


def test_everything_fine_is_reproduced():
    df = table(runs("paper", "none") + runs("paper", "step") + runs("paper_deadzone", "none"))
    got = {c.key: c for c in C.evaluate(evidence(df, ("paper", "paper_deadzone")))}
    assert got["thm1"].verdict == C.REPRODUCED
    assert got["thm2"].verdict == C.REPRODUCED and "converged in 10 of 10 runs" in got["thm2"].number
    assert got["fig8"].verdict == C.REPRODUCED and "changed by ≤ 1%" in got["fig8"].number
    assert got["robust"].verdict == C.REPRODUCED and "kept tracking in 1 of 1" in got["robust"].number
    # no series were drawn: the velocity and torque claims say so instead of guessing
    assert got["fig5"].verdict == C.NOT_TESTED and got["fig6"].verdict == C.NOT_TESTED


def test_one_divergence_refutes_theorem_1_and_says_when():
    rows = runs("paper", "none", 9) + [{"controller": "paper", "scenario": "none", "seed": 9, "status": "diverged",
                                        "t_diverge": 33.14, "s_band_frac": np.nan}]
    ev = evidence(table(rows), ("paper",))
    c = C.theorem1(ev)
    assert c.verdict == C.NOT_REPRODUCED
    assert "diverged in 1 of 10 runs at t = 33.1 s" in c.number


def test_band_share_decides_theorem_1():
    df = table(runs("paper", "none", 10, s_band_frac=0.985))
    c = C.theorem1(evidence(df, ("paper",)))
    assert c.verdict == C.NOT_REPRODUCED and "98.5%–98.5%" in c.number and "0 of 10" in c.number


def test_fig8_not_reproduced_while_an_estimate_still_rises():
    # xi_1 rises 0.047 per s: over the second half (30 s) by 1.41, 141 % of its final 1.0 -> not stable
    df = table(runs("paper", "none", 10, xi_1_rate=0.047))
    c = C.fig8(evidence(df, ("paper",)))
    assert c.verdict == C.NOT_REPRODUCED
    assert c.number.startswith("ξ̂₁ still rising at 0.047 ") and "at 60 s" in c.number and "10 of 10" in c.number
    # a rate that moves the estimate by less than 1 % over the second half counts as settled
    df = table(runs("paper", "none", 10, xi_1_rate=0.0003))   # 0.009 over 30 s of a final 1.0
    assert C.fig8(evidence(df, ("paper",))).verdict == C.REPRODUCED


def test_remark2_is_about_the_dead_zone_variant_only():
    df = table(runs("paper", "none", 10, xi_0_rate=0.5) + runs("paper_deadzone", "none", 10))
    ev = evidence(df, ("paper", "paper_deadzone"))
    assert C.fig8(ev).verdict == C.NOT_REPRODUCED
    assert C.remark2(ev).verdict == C.REPRODUCED
    assert C.remark2(evidence(table(runs("paper", "none")), ("paper",))).verdict == C.NOT_TESTED


def test_saturation_is_outside_the_claims_but_in_the_findings():
    df = table(runs("paper", "none", 4) + runs("paper", "saturation", 4, status="lost", t_diverge=0.0,
                                                  ss_err_pos=2.6, conv_time=math.inf)
               + runs("classic_smc", "saturation", 4) + runs("classic_smc", "none", 4))
    ev = evidence(df, ("paper", "classic_smc"))
    assert C.theorem1(ev).verdict == C.REPRODUCED       # the paper leaves input saturation to future work
    assert "1 with torque saturation left out" in C.theorem1(ev).runs
    part = FD.parting_finding(ev)
    assert part is not None and len(part.items) == 1
    text = part.items[0]
    assert text.startswith("Under saturation") and "paper (lost in 4 of 4 from t = 0 s, s.s. error 2.6 m)" in text
    assert "classic_smc keeps tracking" in text


def test_no_paper_law_means_not_tested():
    ev = evidence(table(runs("classic_smc", "none")), ("classic_smc",))
    for c in C.evaluate(ev):
        assert c.verdict == C.NOT_TESTED and "no controller in this sweep runs" in c.number


def test_missing_metric_column_means_not_tested_with_the_reason():
    df = table(runs("paper", "none")).drop(columns=["s_band_frac", "xi_0_rate", "xi_1_rate", "xi_2_rate"])
    ev = evidence(df, ("paper",))
    assert C.theorem1(ev).verdict == C.NOT_TESTED and "no s_band_frac" in C.theorem1(ev).number
    assert C.fig8(ev).verdict == C.NOT_TESTED and "xi_0_rate" in C.fig8(ev).number


def test_failure_counts_and_text():
    df = table(runs("paper", "none", 3) + [{"controller": "paper", "scenario": "none", "seed": 3, "status": "diverged",
                                            "t_diverge": 24.7}, {"controller": "paper", "scenario": "none",
                                                                 "seed": 4, "status": "diverged", "t_diverge": 36.6}])
    df["t_fail"] = t_fail(df)
    assert list(df["t_fail"])[:3] == [math.inf] * 3
    f = failures(df)
    assert f["diverged"] == 2 and f["diverged_t"] == pytest.approx((24.7, 30.65, 36.6))
    assert fail_text(f) == "diverged in 2 of 5 runs at t = 24.7–36.6 s"


def test_break_points_along_a_numeric_axis():
    rows = []
    for scale, status in ((0.5, "ok"), (1.0, "ok"), (2.0, "ok"), (4.0, "lost"), (8.0, "diverged")):
        rows += [{"controller": "paper", "scenario": f"scale={scale}", "scenario.scale": str(scale), "seed": 0,
                  "status": status, "t_diverge": 12.0 if status != "ok" else math.inf}]
        rows += [{"controller": "classic_smc", "scenario": f"scale={scale}", "scenario.scale": str(scale),
                  "seed": 0}]
    df = table(rows)
    scen = list(dict.fromkeys(df["scenario"]))
    sweep = Sweep(root=Path("."), name="t", df=df, override_keys=["controller", "scenario.scale", "seed"],
                  scenario_keys=["scenario.scale"], fixed={}, controllers=["paper", "classic_smc"], scenarios=scen,
                  seeds=[0])
    cfgs = {s: {**SCENARIOS["step"], "scenario": {"scale": float(s.split("=")[1])}} for s in scen}
    ev = build(sweep, {c: CONFIGS[c] for c in ("paper", "classic_smc")}, cfgs, {})
    assert FD.numeric_axes(ev) == ["scenario.scale"]
    ax = FD.axis_breaks(ev, "scenario.scale")
    # each level in physical units: the step's F = 2 N (config) and T = 1 N·m (default) times the scale
    assert FD.cell_text(ax.cells[("paper", "")]) == ("lost at 4 (F = 8 N, T = 4 N·m), t ≈ 12 s; holds to 2 "
                                                     "(F = 4 N, T = 2 N·m)")
    assert ax.instances == 1 and "single instance" in FD.axis_finding(ev, ax).text
    assert FD.cell_text(ax.cells[("classic_smc", "")]) == "holds to 8"
    items = FD.axis_finding(ev, ax).items
    assert items[0].startswith("paper: breaks at 4 (") and items[1] == "classic_smc: holds at every level up to 8."


def test_significance_finding_lists_what_survives_holm():
    tests = [{"scenario": "step", "controller": "no_adapt", "reference": "paper", "metric": "iae_pos_post", "n": 13,
              "diff": 0.131, "lo": 0.12, "hi": 0.14, "p": 0.0002, "p_holm": 0.03},
             {"scenario": "none", "controller": "classic_smc", "reference": "paper", "metric": "chatter_rms", "n": 13,
              "diff": -1.0, "lo": -1.2, "hi": -0.8, "p": 0.01, "p_holm": 0.6}]
    f = FD.significance_finding(tests, 2, 0.05)
    assert f.text.startswith("1 of the 2 paired tests")
    assert len(f.items) == 1 and "no_adapt − paper on iae_pos_post = 0.131 [0.12, 0.14] m·s" in f.items[0]
    f = FD.significance_finding(tests[1:], 1, 0.05)
    assert "None of the 1 paired tests is significant" in f.text and "0.6" in f.text
