"""Translation dependence found in the data (issue 21, point 7): a law whose numbers move with the frame
offset while invariant loops' do not, the offset where it breaks, and the term of the paper's law."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from wmr_exp.report.evidence import build
from wmr_exp.report.load import Sweep
from wmr_exp.report.translation import translation_finding

ASMC = {"kind": "asmc", "adaptation": "plain"}
CONFIGS = {"paper": {"controller": {"outer": {"kind": "paper"}, "inner": ASMC}},
           "no_adapt": {"controller": {"outer": {"kind": "paper"}, "inner": {**ASMC, "adaptation": "frozen"}}},
           "classic_smc": {"controller": {"outer": {"kind": "paper"}, "inner": {"kind": "smc"}}}}


def sweep(rows):
    df = pd.DataFrame(rows)
    df["controller_label"] = df["controller"]
    df["run_dir"] = [f"r{i}" for i in range(len(df))]
    df["scenario"] = [f"offset_x={o}, trajectory={t}" for o, t in zip(df["scenario.offset_x"], df["trajectory"])]
    scen = list(dict.fromkeys(df["scenario"]))
    sw = Sweep(root=Path("."), name="offset", df=df, override_keys=["controller", "trajectory", "scenario.offset_x"],
               scenario_keys=["trajectory", "scenario.offset_x"], fixed={}, controllers=list(CONFIGS), scenarios=scen,
               seeds=[0])
    cfg = {"sim": {"duration": 20.0}, "metrics": {"t_transient": 5.0}}
    return build(sw, CONFIGS, {s: cfg for s in scen}, {})


def row(c, traj, off, iae, chatter=0.2, status="ok", t=math.inf):
    return {"controller": c, "trajectory": traj, "scenario.offset_x": str(off), "seed": 0, "status": status,
            "t_diverge": t, "iae_pos_post": iae, "peak_err_post": iae / 10, "control_effort": 100.0,
            "chatter_rms": chatter}


def test_a_law_that_moves_with_the_offset_is_named_with_its_break_and_its_term():
    rows = []
    for traj in ("circle", "line"):
        for off, iae in ((0, 1.0), (1, 1.037), (3, 1.2), (10, 1.9), (30, math.nan)):
            st = "diverged" if off == 30 or (traj == "line" and off == 10) else "ok"
            rows.append(row("paper", traj, off, iae if st == "ok" else math.nan, status=st,
                            t=14.714 if st != "ok" else math.inf))
            rows.append(row("classic_smc", traj, off, 0.5 * (1 + 1e-12 * off)))
            # invariant in exact arithmetic: its tracking numbers agree to 1e-9, its chattering moves by 1 %
            rows.append(row("no_adapt", traj, off, 0.7 * (1 + 1e-9 * off), chatter=0.2 * (1 + 0.01 * (off % 2))))
    f = translation_finding(sweep(rows))
    assert f is not None and len(f.items) == 1
    text = f.items[0]
    assert text.startswith("paper is not translation invariant: its metrics move from offset_x = 1 m on "
                           "(iae_pos_post by 3.7 %")
    assert "it diverged from offset_x = 10 m on line (t = 14.71 s); diverged from offset_x = 30 m on circle" in text
    assert "while no_adapt and classic_smc give the same numbers at every offset" in text
    assert "‖q‖" in text and "d̂ = ξ̂₀ + ξ̂₁‖q‖ + ξ̂₂‖q̇‖²" in text


def test_no_offset_axis_no_finding_and_all_invariant_says_so():
    rows = [row(c, "circle", off, 1.0) for c in CONFIGS for off in (0, 10)]
    f = translation_finding(sweep(rows))
    assert f is not None and f.items == ["Every controller gives the same numbers at every offset_x (to 1e-06): "
                                         "translation invariant here."]
