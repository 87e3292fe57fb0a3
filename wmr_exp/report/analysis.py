"""Every statistic of the report over the sweep's table, in one place (SPEC §6.2, §6.3).

* the reference's paired tests per scenario (:mod:`.stats`), full horizon and while both run;
* all pairs of controllers pooled over the scenario × seed blocks (:mod:`.pairs`), both forms;
* per metric, Friedman's ranking with the Nemenyi CD (:mod:`.ranking`), the probability of
  improvement with stratified-bootstrap CIs and the performance profiles (:mod:`.improvement`);
* Kaplan–Meier curves and log-rank tests (:mod:`.survival`).

Each family of tests is corrected by Holm on its own and its size kept (``families``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from . import both_running as BR
from . import improvement as IM
from . import pairs as PR
from . import ranking as RK
from .bootstrap import seed_stability
from .stats import TEST_METRICS, Family, all_scenarios, holm
from .survival import Survival, survival

RANK_METRICS = TEST_METRICS
PROFILE_TAUS = np.geomspace(1.0, 1e3, 61)


@dataclass
class Analysis:
    reference: str
    controllers: list[str]
    scen_stats: list
    family: Family                                    # the reference's full-horizon tests
    deterministic: set[str]
    survival: Survival
    rankings: dict[str, RK.Ranking] = field(default_factory=dict)
    improvements: dict[str, list[IM.Improvement]] = field(default_factory=dict)   # metric -> every ordered pair
    profiles: dict[str, np.ndarray] = field(default_factory=dict)                 # metric -> rho (k x taus)
    pairs_full: list[PR.PairTest] = field(default_factory=list)
    pairs_both: list[PR.PairTest] = field(default_factory=list)
    both: dict[tuple[str, str], dict] = field(default_factory=dict)   # (scenario, controller) -> metric -> Paired
    families: dict[str, int] = field(default_factory=dict)            # family name -> tests in it
    both_pairs: pd.DataFrame | None = None                            # every pair of runs and its window end
    ci_stability: tuple = (math.nan, math.nan, 0)   # the mean CIs' bounds under another seed (bootstrap.seed_stability)

    def improvement(self, metric: str, x: str, y: str) -> IM.Improvement | None:
        return next((i for i in self.improvements.get(metric, []) if i.x == x and i.y == y), None)


def run_values(df: pd.DataFrame, metric: str, deterministic: set[str]) -> dict[tuple[str, str], np.ndarray]:
    """(scenario, controller) -> the metric of each run (diverged = +inf; failed and NaN left out; a
    deterministic scenario's one run)."""
    d = df[df["status"] != "failed"]
    v = pd.to_numeric(d[metric], errors="coerce").astype(float).where(d["status"] != "diverged", np.inf)
    out = {}
    for (s, c), idx in d.groupby(["scenario", "controller_label"], sort=False).groups.items():
        x = v.loc[idx].to_numpy()
        x = x[~np.isnan(x)]
        out[(s, c)] = x[:1] if s in deterministic else x
    return out


def analyse(sweep, horizon: dict[str, float], n_boot: int = IM.N_BOOT) -> Analysis:
    """Everything that needs only metrics.parquet (the both-running form is added by :func:`add_windows`)."""
    ref = sweep.reference
    ctrls = list(sweep.controllers)
    scen_stats, family = all_scenarios(sweep, ref)
    det = {st.name for st in scen_stats if not st.stochastic}
    out = Analysis(ref, ctrls, scen_stats, family, det,
                   survival(sweep.df, sweep.scenarios, ctrls, ref, horizon))
    cells = [cell for st in scen_stats for by in st.table.values() for cell in by.values()
             if getattr(cell, "sample", None) is not None]
    out.ci_stability = seed_stability([cell.sample for cell in cells])
    for cell in cells:
        cell.sample = None
    out.families["reference"] = family.size
    out.families["logrank"] = out.survival.family
    blocks = {m: RK.blocks(sweep.df, m, ctrls, det) for m in RANK_METRICS}
    for m, b in blocks.items():
        if np.isfinite(b).any() or np.isinf(b).any():
            out.rankings[m] = RK.rank(b, ctrls, m)
            out.profiles[m] = IM.profile(IM.block_ratios(b), PROFILE_TAUS)
    out.pairs_full = PR.all_pairs(blocks, ctrls, "full")
    out.families["pairs"] = PR.correct(out.pairs_full)
    tasks = [s for s in sweep.scenarios]
    boot = IM.StratifiedBootstrap(n_boot=n_boot)
    for m in RANK_METRICS:
        vals = run_values(sweep.df, m, det)
        if not vals:
            continue
        half = [IM.improvement(vals, tasks, x, y, boot) for i, x in enumerate(ctrls) for y in ctrls[i + 1:]]
        out.improvements[m] = half + [IM.mirrored(i) for i in half]
    return out


def window_requests(sweep, horizon: dict[str, float], t_transient: float) -> tuple[pd.DataFrame, dict]:
    """Every pair of runs compared while both run, and per run the window ends it is needed at."""
    pairs = BR.pair_ends(sweep.df, horizon, t_transient)
    return pairs, BR.requests(pairs)


def add_windows(a: Analysis, pairs: pd.DataFrame, windows: dict) -> None:
    """The both-running form of the reference's tests and of the all-pairs tests."""
    a.both_pairs = pairs
    tests = []
    for m in BR.WINDOW_METRICS:
        look = BR.lookup(windows, pairs, m)
        for key, t in PR.reference_window_tests(look, m, a.reference, a.controllers).items():
            if key[0] in a.deterministic:
                continue
            a.both.setdefault(key, {})[m] = t
            tests.append(t)
        a.pairs_both += PR.window_pair_tests(look, m, a.controllers, a.deterministic)
    for t, q in zip(tests, holm([t.p for t in tests])):
        t.p_holm = float(q)
    a.families["reference_both"] = int(sum(math.isfinite(t.p) for t in tests))
    a.families["pairs_both"] = PR.correct(a.pairs_both)


def tally(tests) -> dict:
    """How many of ``tests`` (Paired or PairTest: significant, sign of the effect) favour each side."""
    lower = higher = ns = 0
    for t in tests:
        if not math.isfinite(getattr(t, "p", math.nan)):
            continue
        effect = t.r   # the rank-biserial correlation: < 0 when the first of the pair is lower
        if t.significant and effect < 0:
            lower += 1
        elif t.significant and effect > 0:
            higher += 1
        else:
            ns += 1
    return {"lower": lower, "higher": higher, "ns": ns, "n": lower + higher + ns}
