"""Two sweeps side by side (``wmr-exp compare A B``): what changed and what it did.

* The grid: controllers, scenarios and seeds only in one of them.
* The config: every key of the runs' resolved configs (flattened, a sample of
  :data:`CONFIG_RUNS` runs each) whose values differ, the swept keys left out.
* The code: the runs' ``code_hash`` and ``git_commit`` (``provenance.json``).
* The metrics (the headline set, SPEC §6.1) per controller and scenario present in both: the
  mean over seeds with its BCa CI in each sweep, and where the runs match (same controller,
  scenario and seed) the paired signed-rank test of ``B - A`` over the seeds, Holm-corrected
  over every test of the comparison. The statistics are the report's
  (:func:`wmr_exp.report.stats.scenario_stats`, :func:`~wmr_exp.report.stats.correct`): the
  same conventions for a diverged run (``+inf``), a failed one (left out) and a scenario whose
  seeds do not change the runs (one run, never tested). Two runs with the same ``run_id`` (same
  config and code) are the same run: their zero difference is dropped from the test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pandas as pd

from ..report.content import fmt
from ..report.stats import TEST_METRICS, Family, correct, scenario_stats
from .sweep import Sweep, load_sweep

CONFIG_RUNS = 50   # runs of each sweep whose configs are compared


def flatten(node, prefix: str = "") -> dict[str, str]:
    """A nested config as ``{"a.b.c": "value"}`` (values as text; lists kept whole)."""
    if isinstance(node, dict):
        out = {}
        for k, v in node.items():
            out.update(flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: str(node)}


def config_values(sweep: Sweep, limit: int = CONFIG_RUNS) -> dict[str, set[str]]:
    """Every flattened config key of (up to ``limit``) runs of ``sweep`` with the values it takes."""
    dirs = list(sweep.df["run_dir"])
    step = max(1, math.ceil(len(dirs) / limit))
    values: dict[str, set[str]] = {}
    for rd in dirs[::step]:
        for k, v in flatten(sweep.config(rd)).items():
            values.setdefault(k, set()).add(v)
    return values


def _swept(sweep: Sweep) -> set[str]:
    keys = {k for k in sweep.override_keys if k not in sweep.fixed}
    return keys | {"controller", "seed"}


def _is_swept(key: str, swept: set[str]) -> bool:
    return any(key == s or key.startswith(s + ".") for s in swept)


@dataclass
class Cell:
    """One controller in one scenario on one metric, in A and in B."""

    controller: str
    scenario: str
    metric: str
    a: object                      # wmr_exp.report.stats.Cell: mean, lo, hi, n
    b: object
    test: object | None = None     # wmr_exp.report.stats.Paired of B - A, when the runs match
    same_runs: int = 0             # seeds whose runs have the same run_id in both
    why: str = ""                  # why there is no test, when there is none


@dataclass
class Comparison:
    """What :func:`compare` found."""

    a: Sweep
    b: Sweep
    only: dict[str, tuple[list, list]] = field(default_factory=dict)   # controllers/scenarios/seeds: (A only, B only)
    config: list[tuple[str, list[str], list[str]]] = field(default_factory=list)  # key, A's values, B's values
    code: dict[str, tuple[dict, dict]] = field(default_factory=dict)   # code_hash/git_commit: (A's, B's counts)
    cells: list[Cell] = field(default_factory=list)
    family: Family | None = None

    def frame(self) -> pd.DataFrame:
        """The cells as a table: one row per controller, scenario and metric."""
        rows = []
        for c in self.cells:
            t = c.test
            rows.append({"controller": c.controller, "scenario": c.scenario, "metric": c.metric,
                         "mean_a": c.a.mean, "lo_a": c.a.lo, "hi_a": c.a.hi, "n_a": c.a.n,
                         "mean_b": c.b.mean, "lo_b": c.b.lo, "hi_b": c.b.hi, "n_b": c.b.n,
                         "pairs": t.n if t else 0, "median_diff": t.median_diff if t else math.nan,
                         "p": t.p if t else math.nan, "p_holm": t.p_holm if t else math.nan,
                         "same_runs": c.same_runs, "note": t.note if t else c.why})
        return pd.DataFrame(rows)


def compare(a, b, metrics=TEST_METRICS) -> Comparison:
    """Compare sweep ``b`` with sweep ``a`` (paths or :class:`~.sweep.Sweep` objects).

    Parameters
    ----------
    a, b : path-like or Sweep
    metrics : sequence of str
        The metrics compared; the report's tested set (SPEC §6.1) by default.

    Returns
    -------
    Comparison
    """
    a = a if isinstance(a, Sweep) else load_sweep(a)
    b = b if isinstance(b, Sweep) else load_sweep(b)
    out = Comparison(a, b)
    for what in ("controllers", "scenarios", "seeds"):
        va, vb = getattr(a, what), getattr(b, what)
        out.only[what] = ([v for v in va if v not in vb], [v for v in vb if v not in va])
    ca, cb = config_values(a), config_values(b)
    swept = _swept(a) | _swept(b)
    for key in sorted(set(ca) | set(cb)):
        if ca.get(key) != cb.get(key) and not _is_swept(key, swept) and not key.startswith(("sweep.", "hydra.")):
            out.config.append((key, sorted(ca.get(key, {"(absent)"})), sorted(cb.get(key, {"(absent)"}))))
    for key in ("code_hash", "git_commit"):
        out.code[key] = (dict(a.provenance_values(key, CONFIG_RUNS)), dict(b.provenance_values(key, CONFIG_RUNS)))
    la, lb = f"A: {a.name}", f"B: {b.name}"
    if la == lb:
        la, lb = "A", "B"
    stats = []
    for s in (s for s in a.scenarios if s in b.scenarios):
        for c in (c for c in a.controllers if c in b.controllers):
            ga = a.select(controller=c, scenario=s).assign(controller_label=la)
            gb = b.select(controller=c, scenario=s).assign(controller_label=lb)
            if not len(ga) or not len(gb):
                continue
            st = scenario_stats(pd.concat([ga, gb], ignore_index=True), s, [la, lb], reference=la)
            stats.append(st)
            ids = ga.set_index("seed")["run_id"] if "run_id" in ga else pd.Series(dtype=str)
            idb = gb.set_index("seed")["run_id"] if "run_id" in gb else pd.Series(dtype=str)
            same = int((ids.reindex(idb.index) == idb).sum()) if len(ids) and len(idb) else 0
            why = ("the seeds do not change these runs (one run each): not tested" if st.copies
                   else "" if lb in st.tests else "no seed in both: not tested")
            for m in metrics:
                out.cells.append(Cell(c, s, m, st.table[la][m], st.table[lb][m],
                                      st.tests.get(lb, {}).get(m), same, why))
    out.family = correct(stats)
    return out


def _mean(cell) -> str:
    ci = f" [{fmt(cell.lo, 3)}, {fmt(cell.hi, 3)}]" if math.isfinite(cell.lo) and math.isfinite(cell.hi) else ""
    return f"{fmt(cell.mean)}{ci} (n={cell.n})"


def text(cmp: Comparison) -> str:
    """The comparison as plain text (what ``wmr-exp compare`` prints)."""
    from ..core.metrics import METRIC_UNITS

    a, b = cmp.a, cmp.b
    lines = [f"A: {a.name} ({a.root}, {len(a)} runs)", f"B: {b.name} ({b.root}, {len(b)} runs)", ""]
    for what, (oa, ob) in cmp.only.items():
        if oa or ob:
            lines.append(f"{what}: only in A: {', '.join(map(str, oa)) or '-'}; only in B: {', '.join(map(str, ob)) or '-'}")
    lines.append("config: " + ("the same (swept keys aside)" if not cmp.config else f"{len(cmp.config)} key(s) differ"))
    lines += [f"  {k}: {', '.join(va)} -> {', '.join(vb)}" for k, va, vb in cmp.config]
    for key, (va, vb) in cmp.code.items():
        same = set(va) == set(vb)
        lines.append(f"{key}: {'the same' if same else 'differs'}: A {', '.join(v[:12] for v in va)}; "
                     f"B {', '.join(v[:12] for v in vb)}")
    fam = cmp.family
    lines += ["", f"metrics (mean over seeds [95 % BCa CI]); paired signed-rank test of B - A by seed, Holm over "
                  f"{fam.size if fam else 0} test(s), significant: p_Holm < 0.05"]
    for c in cmp.cells:
        t = c.test
        if t is not None and math.isfinite(t.p):
            test = f"median B-A {fmt(t.median_diff, 3)}, p = {fmt(t.p, 3)}, p_Holm = {fmt(t.p_holm, 3)}, n = {t.n}" \
                   + (" *" if t.significant else "")
        else:
            test = t.note if t is not None else c.why
        same = f"; {c.same_runs} identical run(s)" if c.same_runs else ""
        lines.append(f"  {c.controller} | {c.scenario} | {c.metric} [{METRIC_UNITS.get(c.metric, '')}]: "
                     f"A {_mean(c.a)}; B {_mean(c.b)}; {test}{same}")
    return "\n".join(lines)
