"""Page 1's repair and dead-zone sections (issue 24) on synthetic sweeps: every number against a hand
computation on the rows."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from wmr_exp.report import deadzone as D
from wmr_exp.report import repairs as R
from wmr_exp.report.evidence import build
from wmr_exp.report.load import Sweep

PAPER = {"kind": "asmc", "adaptation": "plain"}
OUTER = {"kind": "paper"}


def evidence(rows, configs, scenario_keys, override_keys, tau_a=2.0):
    df = pd.DataFrame(rows)
    for k in override_keys:   # as load_sweep makes them: strings, "?" where a run does not set the key
        df[k] = df[k].map(lambda v: "?" if v != v else f"{v:g}") if k in df else "?"
    label = df["controller"].copy()
    for k in (k for k in override_keys if k.startswith("controller.")):
        label = label + (" [" + k.split(".")[-1] + "=" + df[k] + "]").where(df[k] != "?", "")
    df["controller_label"] = label
    df["run_dir"] = [f"r{i}" for i in range(len(df))]
    df["seed"] = pd.array(df["seed"], dtype="Int64")
    df["scenario"] = [", ".join(f"{k.split('.')[-1]}={v}" for k, v in zip(scenario_keys, vals))
                      for vals in zip(*(df[k] for k in scenario_keys))]
    scen = list(dict.fromkeys(df["scenario"]))
    labels = list(dict.fromkeys(df["controller_label"]))
    sw = Sweep(root=Path("."), name="t", df=df, override_keys=["controller", *scenario_keys, *override_keys],
               scenario_keys=scenario_keys, fixed={}, controllers=labels, scenarios=scen, seeds=[0, 1, 2])
    cfg = {"sim": {"duration": 60.0}, "metrics": {"t_transient": 5.0}, "scenario": {"tau_authority": tau_a}}
    cfgs = {lb: configs[lb.split(" [")[0]] for lb in labels}
    return build(sw, cfgs, {s: cfg for s in scen}, {})


def run(c, seed, status="ok", t=math.inf, torque=1.0, chatter=0.1, effort=10.0, **keys):
    return {"controller": c, "seed": seed, "status": status, "t_diverge": t, "peak_torque_post": torque,
            "chatter_rms": chatter, "control_effort": effort, "iae_pos_post": 0.1, "peak_err_post": 0.01, **keys}


CONFIGS = {"paper": {"controller": {"outer": OUTER, "inner": PAPER}},
           "paper_deadzone": {"controller": {"outer": OUTER, "inner": {**PAPER, "adaptation": "deadzone"}}},
           "no_adapt": {"controller": {"outer": OUTER, "inner": {**PAPER, "adaptation": "frozen"}}},
           "paper_sigma": {"controller": {"outer": OUTER, "inner": {"kind": "asmc_sigma", "sigma_a": 5.0}}},
           "paper_proj": {"controller": {"outer": OUTER, "inner": {"kind": "asmc_proj", "xi_max": 0.5}}}}
SA, XM = "controller.inner.sigma_a", "controller.inner.xi_max"


def repair_sweep():
    rows = []
    for s in range(3):
        for off in (0, 10):
            at = {"scenario.offset_x": off}
            rows.append(run("paper", s, "diverged", 24.0 + s, **at))
            rows.append(run("paper_deadzone", s, torque=0.5, chatter=0.2, effort=20.0, **at))
            rows.append(run("no_adapt", s, torque=0.25, chatter=0.05, effort=5.0, **at))
            # paper_sigma: invariant numbers at 0 m, diverges at 10 m (t = 3.5, 4.5, 5.5 s)
            rows.append(run("paper_sigma", s, torque=1.0 + s, chatter=0.4, effort=40.0 + 10 * s, **at) if off == 0
                        else run("paper_sigma", s, "diverged", 3.5 + s, **at))
            rows.append(run("paper_proj", s, torque=1.5, **at))
        for v, status, torques in ((0.1, "diverged", (9, 9, 9)), (1, "ok", (3, 5, 100)), (10, "ok", (1.2, 1.0, 2.0))):
            rows.append(run("paper_sigma", s, status, 30.0 + s if status != "ok" else math.inf, torque=torques[s],
                            chatter=0.3 * (s + 1), **{"scenario.offset_x": 0, SA: v}))
        for v, status in ((0.1, "ok"), (1, "ok"), (10, "lost")):
            rows.append(run("paper_proj", s, status, 40.0 if status != "ok" else math.inf, torque=v,
                            **{"scenario.offset_x": 0, XM: v}))
    return evidence(rows, CONFIGS, ["scenario.offset_x"], [SA, XM])


def test_the_ladders_boundary_its_cost_and_the_cheapest_setting_by_hand():
    reps = {r.preset: r for r in R.analyse(repair_sweep())}
    assert list(reps) == ["paper_sigma", "paper_proj"]    # not paper, paper_deadzone nor no_adapt
    (lad,) = reps["paper_sigma"].ladders
    assert lad.side == "from" and lad.boundary.value == 1.0
    assert lad.boundary.torque == 5.0                      # median of 3, 5, 100 N·m
    assert lad.boundary.chatter == pytest.approx(0.6)      # median of 0.3, 0.6, 0.9
    assert R.cheapest(lad).value == 10.0 and R.cheapest(lad).torque == 1.2
    text = R.ladder_text(lad, 2.0, short=True)
    assert text.startswith("holds from σₐ = 1 1/s up, at a peak torque of 5 N·m (2.5× τ_a = 2 N·m), chatter_rms "
                           "0.6 N·m; the least torque at σₐ = 10 1/s: 1.2 N·m")
    assert "beyond the control authority" not in text      # 1.2 N·m <= 2 N·m
    assert "beyond the control authority" in R.ladder_text(lad, 1.0)
    assert R.ladder_text(lad, 2.0).startswith("(paper diverges at t = 24–26 s (3 of 3), paper_deadzone holds at "
                                              "0.5 N·m, no_adapt holds at 0.25 N·m): holds from σₐ = 1 1/s up")
    (proj,) = reps["paper_proj"].ladders                  # a smaller xi_max holds: the boundary is an upper one
    assert proj.side == "up to" and proj.boundary.value == 1.0
    assert R.ladder_text(proj, 2.0, short=True).startswith("holds from ξ_max = 1 down, at a peak torque of 1 N·m")


def test_the_offset_the_sweeps_runs_and_the_ratios_to_the_baselines_by_hand():
    ev = repair_sweep()
    rep = {r.preset: r for r in R.analyse(ev)}["paper_sigma"]
    assert rep.cells["offset"].startswith("diverges at 10 m (t = 3.5–5.5 s, 3 of 3), holds at 0 m")
    assert "not translation invariant: its status changes with the offset" in rep.cells["offset"]
    assert rep.cells["runs"] == "none of 3 runs diverged or was lost"          # its runs at the smallest offset
    # per (scenario, seed) block both ran to the end: paper_sigma's chatter 0.4 against 0.2 and 0.05 N·m
    assert rep.cells["versus"].startswith("chatter_rms 0.4 N·m (×2 paper_deadzone's, ×8 no_adapt's)")
    # effort 40, 50, 60 against 20 (ratios 2, 2.5, 3: median 2.5) and 5 (8, 10, 12: median 10)
    assert "control_effort 50 N²·m²·s (×2.5 paper_deadzone's, ×10 no_adapt's)" in rep.cells["versus"]
    assert "3 of its 6 runs in this sweep fail (first: offset_x=10, diverged at t = 3.5 s)" in rep.finding


def test_a_repair_that_never_holds_but_fails_later_only_delays():
    settings = [R.Setting(v, 2, 2, [t, t + 1], math.nan, math.nan) for v, t in ((0.1, 20.0), (1, 30.0), (10, 45.0))]
    lad = R.Ladder(SA, "", settings)
    lad.side, lad.boundary = R.boundary(settings)
    assert lad.side == "none" and lad.boundary is None
    assert R.ladder_text(lad, 2.0) == ("no σₐ in 0.1–10 1/s holds: it fails at t = 20–46 s, later the larger σₐ: "
                                       "it only delays the divergence")


@pytest.mark.parametrize("bad, side, value", [((1, 1, 0, 0), "from", 3), ((0, 0, 1, 1), "up to", 2),
                                              ((0, 0, 0, 0), "all", 1), ((1, 1, 1, 1), "none", None),
                                              ((1, 0, 1, 0), "mixed", None)])
def test_the_boundary_side(bad, side, value):
    settings = [R.Setting(float(v), 1, b, [], 1.0, 1.0) for v, b in zip((1, 2, 3, 4), bad)]
    got, b = R.boundary(settings)
    assert got == side and (b.value if b else None) == value


def deadzone_sweep():
    """iota x dt x scale, 4 seeds; the floor (s1, s2 maxima at the widest iota) 0.03 x scale, the runs fail while
    iota < floor except at dt = 0.0005, scale = 2, where iota = 0.05 holds below the floor 0.06."""
    rows = []
    for dt in ("0.001", "0.0005"):
        for scale in ("1", "2"):
            floor = 0.03 * float(scale)
            for iota in (0.01, 0.05, 0.2):
                for s in range(4):
                    fails = iota < floor and not (dt == "0.0005" and scale == "2" and iota == 0.05)
                    fails = fails or (iota == 0.05 and scale == "1" and s == 0)   # 1 of 4 fail: P < 1/2
                    s1, s2 = 0.6 * floor * (1 + 0.1 * s), 0.8 * floor * (1 + 0.1 * s)   # ||s|| = floor (1 + s/10)
                    rows.append({**run("paper_deadzone", s, "diverged" if fails else "ok",
                                       20.0 + s if fails else math.inf), "sim.dt": dt, "scenario.scale": scale,
                                 D.IOTA: iota, "s1_max_post": s1, "s2_max_post": s2})
    return evidence(rows, CONFIGS, ["sim.dt", "scenario.scale"], [D.IOTA])


def test_the_dead_zones_boundary_floor_and_hypothesis_by_hand():
    cs = {c.name: c for c in D.cells(deadzone_sweep())}
    c = cs["dt=0.001, scale=1"]
    assert c.iota == [0.01, 0.05, 0.2] and c.p_fail == [1.0, 0.25, 0.0]
    assert c.star == 0.05 and c.bracket == (0.01, 0.05) and c.side == ""
    assert c.floor == pytest.approx(0.03 * 1.15)           # median of 0.03 (1, 1.1, 1.2, 1.3)
    assert c.t_fail == [21.5, 20.0, math.nan] or (c.t_fail[:2] == [21.5, 20.0] and math.isnan(c.t_fail[2]))
    assert cs["dt=0.001, scale=2"].star == 0.2             # 0.05 < floor 0.069: fails
    odd = cs["dt=0.0005, scale=2"]
    assert odd.star == 0.05 and odd.floor == pytest.approx(0.069)
    h = D.hypothesis(list(cs.values()))
    assert (h["n"], h["inside"], h["holds"]) == (4, 3, False) and [x.name for x in h["outside"]] == [odd.name]
    assert h["ratio"] == pytest.approx((0.05 / 0.0345, 0.2 / 0.069))
    text = D.statement(list(cs.values()), h)
    assert text.startswith("The hypothesis holds in 3 of 4 cells (the runs fail at ι₋ below the noise-driven ‖s‖ "
                           "floor and hold at ι* above it, ι*/floor = 1.45–2.9), not in dt=0.0005, scale=2 (it holds "
                           "already at ι* = 0.05, 0.725× the floor)")
    # log iota* on log floor: floors 0.0345, 0.069 (twice each), iota* 0.05, 0.05 | 0.2, 0.05
    x = np.log([0.0345, 0.0345, 0.069, 0.069])
    y = np.log([0.05, 0.05, 0.2, 0.05])
    assert h["slope"] == pytest.approx(np.polyfit(x, y, 1)[0])
    assert "scale=1: ι* = 0.05 / 0.05 at dt = 1 / 0.5 ms, the median failure at ι = 0.01 at t = 21.5 / 21.5 s" in \
        D.dt_effect(list(cs.values()))


def test_the_sections_render_on_page_1_with_their_numbers():
    from wmr_exp.report.render import environment

    env = environment()
    sec = R.repair_section(repair_sweep(), lambda kind: "Table 3")
    html = env.get_template("repairs.html.j2").render(section=sec)
    assert "<b>Table 3.</b>" in html and 'data-repair="paper_sigma"' in html and "holds from σₐ = 1 1/s up" in html
    assert sec["note"] == ("Not in this sweep: control period (python -m wmr_exp.pipeline repair runs them into the "
                           "sweep repair_setup, whose report shows them).")
    dz = D.deadzone_section(deadzone_sweep(), lambda kind: "Table 4")
    assert dz["figs"] and dz["figs"][0].key == "deadzone-boundary"
    html = env.get_template("deadzone.html.j2").render(section={**dz, "figs": []})
    assert "<b>Table 4.</b>" in html and 'data-holds="false"' in html and "(0.01, 0.05]" in html
    assert D.deadzone_section(repair_sweep(), lambda kind: "x") is None
    assert R.repair_section(deadzone_sweep(), lambda kind: "x") is None


def test_a_ladder_controller_without_a_curve_in_a_scenario_has_a_plain_cell():
    """repair_setup's ladders run at dt = 1 ms and offset 0 only: the other scenarios have no curve for them."""
    from types import SimpleNamespace

    from wmr_exp.report.comparisons import km_table

    a = SimpleNamespace(controllers=["paper_sigma [sigma_a=1]"], survival=SimpleNamespace(curves={}, tests=[]))
    (row,) = km_table(a, ["dt=0.002"])["rows"]
    assert row["cells"] == [{"text": "–", "sub": "", "sig": False}]
