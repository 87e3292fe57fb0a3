"""The verdicts' causes on synthetic sweeps whose answer is known (issue 21, point 5): a law that fails
only through its adaptation, one that fails only at a coarse control period, a failure beyond the
paper's horizon, and Theorem 2 decided on the loop it is about."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from wmr_exp.report import causes as K
from wmr_exp.report import claims as C
from wmr_exp.report.evidence import build
from wmr_exp.report.load import Sweep

ASMC = {"kind": "asmc", "beta1": 5.0, "beta2": 1.0, "sigma1": 2.0, "sigma2": 1.0, "eps1": 4 / 3, "eps2": 0.5,
        "eta1": 1.5, "eta2": 1.1, "adaptation": "plain"}
PAPER_OUTER = {"kind": "paper", "k1": 1.0, "k2": 1.0}
CONFIGS = {
    "paper": {"controller": {"outer": PAPER_OUTER, "inner": ASMC}},
    "no_adapt": {"controller": {"outer": PAPER_OUTER, "inner": {**ASMC, "adaptation": "frozen"}}},
    "no_adapt_hot": {"controller": {"outer": PAPER_OUTER, "inner": {**ASMC, "adaptation": "frozen", "sigma1": 9.0}}},
    "paper_deadzone": {"controller": {"outer": PAPER_OUTER, "inner": {**ASMC, "adaptation": "deadzone"}}},
    "paper [inner=asmc]": {"controller": {"outer": PAPER_OUTER, "inner": ASMC}},
    "paper [inner=ideal]": {"controller": {"outer": PAPER_OUTER, "inner": {"kind": "ideal"}}},
}


def scen(parts: dict, horizon=60.0, dt=0.001) -> dict:
    return {"disturbance": parts, "sim": {"duration": horizon, "dt": dt, "tol_s": 0.01, "tol_pos": 0.02,
                                          "tol_theta": 0.02}, "metrics": {"t_transient": 5.0, "lost_pos": 0.5}}


BASE = {"status": "ok", "s_band_frac": 1.0, "s1_max_post": 0.001, "s2_max_post": 0.001, "conv_time": 3.0,
        "ss_err_pos": 1e-5, "xi_0_rate": 0.0, "xi_1_rate": 0.0, "xi_2_rate": 0.0, "xi_0_final": 1.0,
        "xi_1_final": 1.0, "xi_2_final": 1.0, "t_diverge": math.inf, "dist_frac": 0.3}


def evidence(rows, scenarios: dict, controllers) -> object:
    df = pd.DataFrame([{**BASE, **r} for r in rows])
    df["controller_label"] = df["controller"]
    df["run_dir"] = [f"run{i}" for i in range(len(df))]
    sweep = Sweep(root=Path("."), name="t", df=df, override_keys=["controller", "scenario", "seed"],
                  scenario_keys=["scenario"], fixed={}, controllers=list(controllers), scenarios=list(scenarios),
                  seeds=sorted(set(df["seed"])))
    return build(sweep, {c: CONFIGS[c] for c in controllers}, scenarios, {})


def runs(controller, scenario, n=10, **kw):
    return [{"controller": controller, "scenario": scenario, "seed": i, **kw} for i in range(n)]


DIVERGED = {"status": "diverged", "t_diverge": 33.0, "conv_time": math.nan, "s_band_frac": math.nan}
SWEEP = {"none": scen({}), "step": scen({"step": {"kind": "step", "F": 2.0}})}


def test_a_failure_through_the_adaptation_alone_is_named():
    rows = runs("paper", "none", **DIVERGED) + runs("paper", "step", **DIVERGED) + runs("no_adapt", "none") \
        + runs("no_adapt", "step")
    ev = evidence(rows, SWEEP, ("paper", "no_adapt"))
    causes = K.explain(C.theorem1(ev), ev, None, None)
    assert causes[0] == "(22)'s ξ̂ drifts: no_adapt (same gains, ξ̂ frozen) tracks 20 of the 20 runs where paper fails"
    # the frozen variant failing too names no adaptation cause
    rows = runs("paper", "none", **DIVERGED) + runs("no_adapt", "none", **DIVERGED)
    ev = evidence(rows, {"none": SWEEP["none"]}, ("paper", "no_adapt"))
    assert not any("drifts" in c for c in K.explain(C.theorem1(ev), ev, None, None))
    # other gains are said to be other gains
    rows = runs("paper", "none", **DIVERGED) + runs("no_adapt_hot", "none")
    ev = evidence(rows, {"none": SWEEP["none"]}, ("paper", "no_adapt_hot"))
    assert "its own gains" in K.explain(C.theorem1(ev), ev, None, None)[0]


def ladder(times: dict, ideal_ok=True):
    """The paper preset and (15) with the ideal inner loop over dt (the .verdicts/loops_dt sweep)."""
    scenarios = {f"dt={dt:g}": scen({}, 60.0, dt) for dt in times}
    rows = []
    for dt, t in times.items():
        s = f"dt={dt:g}"
        rows.append({"controller": "paper [inner=asmc]", "scenario": s, "seed": 0,
                     **(DIVERGED | {"t_diverge": t} if math.isfinite(t) else {})})
        rows.append({"controller": "paper [inner=ideal]", "scenario": s, "seed": 0, "conv_time": 2.64,
                     **({} if ideal_ok else DIVERGED)})
    return evidence(rows, scenarios, ("paper [inner=asmc]", "paper [inner=ideal]"))


def test_a_failure_only_at_a_coarse_control_period_is_sampled_data():
    lad = ladder({0.002: 24.0, 0.001: 33.0, 0.0005: 44.4, 0.0002: math.inf})
    got = K.sampled_data(lad)
    assert got == ["sampled-data: on the paper's setup it diverges at t = 24 / 33 / 44.4 s for dt = 2 / 1 / 0.5 ms, "
                   "none at dt = 0.2 ms (60 s)"]
    assert "later the finer" in K.sampled_data(ladder({0.002: 24.0, 0.001: 33.0, 0.0005: 44.4, 0.0002: 50.0}))[0]
    same = K.sampled_data(ladder({0.002: 30.0, 0.001: 30.0, 0.0005: 30.0}))[0]
    assert "not a matter of the control period" in same and "sampled-data" not in same
    assert K.sampled_data(ladder({0.002: math.inf, 0.001: math.inf})) == []   # nothing fails: nothing to name
    # a sweep over dt of its own (+sweep=timestep) names it without "on the paper's setup"
    own = K.sampled_data(ladder({0.002: 24.0, 0.001: 33.0, 0.0002: math.inf}), paper_setup=False)[0]
    assert own.startswith("sampled-data: it diverges at t = 24 / 33 s for dt = 2 / 1 ms, none at dt = 0.2 ms")


def test_theorem_2_is_decided_on_the_ideal_inner_loop_on_the_paper_setup():
    rows = runs("paper", "none", **DIVERGED) + runs("no_adapt", "none")
    ev = evidence(rows, {"none": SWEEP["none"]}, ("paper", "no_adapt"))
    claims = {c.key: c for c in C.evaluate(ev, None, ladder({0.002: 24.0, 0.001: 33.0}))}
    t2 = claims["thm2"]
    assert t2.verdict == C.REPRODUCED and t2.number.startswith("(15) + (23) with ξ̂ frozen: converged in 10 of 10")
    assert t2.setup.verdict == C.REPRODUCED and t2.setup.number.startswith("(15) with the ideal inner loop")
    assert "converged in 1 of 1 runs by t = 2.64 s" in t2.setup.number   # the dt = 1 ms run only
    assert t2.causes == ["the full law (15)+(23)+(22) fails in 10 of 10 runs: not (15)'s doing (Theorem 1)"]
    t1 = claims["thm1"]
    assert any(c.startswith("sampled-data") for c in t1.causes)
    assert any("(15) with the ideal inner loop converges by 2.64 s in 2 of 2: not the outer loop" == c
               for c in t1.causes)
    # the ideal loop failing is not "not the outer loop"
    bad = C.evaluate(ev, None, ladder({0.002: 24.0}, ideal_ok=False))
    assert not any("not the outer loop" in c for c in bad[0].causes)


def test_a_failure_after_the_papers_horizon_is_named():
    sweep_rows = runs("paper", "none", **(DIVERGED | {"t_diverge": 28.0}))
    ev = evidence(sweep_rows, {"none": SWEEP["none"]}, ("paper",))
    setup = evidence(runs("paper", "none", 1), {"none": scen({}, 20.0)}, ("paper",))
    c = {c.key: c for c in C.evaluate(ev, setup, None)}["thm1"]
    assert c.setup.verdict == C.REPRODUCED and c.verdict == C.NOT_REPRODUCED
    assert "beyond the paper's 20 s horizon: first failure at 28 s, median 28 s" in c.causes
    early = evidence(runs("paper", "none", **(DIVERGED | {"t_diverge": 12.0})), {"none": SWEEP["none"]}, ("paper",))
    assert not any("beyond" in x for x in {c.key: c for c in C.evaluate(early, setup, None)}["thm1"].causes)
