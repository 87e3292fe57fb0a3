"""The report's statistics assembled (wmr_exp.report.analysis, .lead) on a synthetic sweep whose story is
known: the reference fails in every run, but while both still run it tracks better than the others."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from wmr_exp.core.metrics import METRIC_NAMES
from wmr_exp.report import analysis as A
from wmr_exp.report import both_running as BR
from wmr_exp.report import lead as LD
from wmr_exp.report.load import Sweep

SEEDS = 10


def sweep() -> Sweep:
    rng = np.random.default_rng(0)
    rows = []
    for scen in ("s1", "s2"):
        for seed in range(SEEDS):
            for c, base in (("ref", 1.0), ("b", 2.0), ("c", 3.0)):
                row = {m: base * (1 + 0.1 * rng.random()) for m in METRIC_NAMES}
                row.update(controller_label=c, scenario=scen, seed=seed, run_dir=f"{scen}-{c}-{seed}",
                           status="diverged" if c == "ref" else "ok", stochastic=True,
                           t_diverge=30.0 + seed if c == "ref" else math.inf)
                row["onset_peak"] = row["recovery_time"] = math.nan
                rows.append(row)
    df = pd.DataFrame(rows)
    df["t_fail"] = df["t_diverge"]
    return Sweep(root=Path("."), name="synthetic", df=df, override_keys=["controller", "scenario", "seed"],
                 scenario_keys=["scenario"], fixed={}, controllers=["ref", "b", "c"], scenarios=["s1", "s2"],
                 seeds=list(range(SEEDS)), reference="ref")


def test_failing_always_while_tracking_better_gives_two_statements():
    sw = sweep()
    horizon = {"s1": 60.0, "s2": 60.0}
    a = A.analyse(sw, horizon, n_boot=200)
    assert a.families["logrank"] == 4 and a.families["pairs"] == 3 * 4   # 3 pairs x 4 metrics with a value
    assert a.survival.pooled_curves["ref"].events == 2 * SEEDS and a.survival.pooled_curves["b"].events == 0
    rk = a.rankings["iae_pos_post"]
    assert rk.order() == ["b", "c", "ref"] and rk.n_blocks == 2 * SEEDS   # a diverged run is the worst of its block
    # while both run: the reference's window values are the lowest (a fake series pass)
    pairs, req = A.window_requests(sw, horizon, 5.0)
    windows = {run: {end: np.full(4, {"ref": 0.1, "b": 0.2, "c": 0.3}[run.split("-")[1]] * (1 + 1e-3 * i))
                     for i, end in enumerate(ends)} for run, (_, ends) in req.items()}
    A.add_windows(a, pairs, windows)
    assert a.families["reference_both"] == 2 * 2 * len(BR.WINDOW_METRICS)
    full = A.tally([t for st in a.scen_stats for by in st.tests.values() for t in by.values()])
    both = A.tally([t for by in a.both.values() for t in by.values()])
    assert full["lower"] == full["n"] > 0 and both["higher"] == both["n"] > 0
    flips = LD.reversals(a)
    assert len(flips) == 2 * 2 * len(BR.WINDOW_METRICS)   # scenarios x others x windowed metrics (each has a twin)
    assert flips[0].startswith("s1: ref − b on mean error while both run = -0.1") and "though ref fails more" in flips[0]
    rows = {r["controller"]: r for r in LD.reference_rows(a)}
    assert rows["ref"]["fails"].startswith("20 of 20, median 34 s")   # S first <= 1/2 after 10 of 20 events
    assert rows["b"]["logrank"] == "less in 2 of 2"
    lead = " ".join(LD.lead_findings(a, []))
    assert "Ranked on iae_pos_post over 20 scenario × seed blocks" in lead and "ref 3rd of 3" in lead
