"""The report's tables for a paper: ``tables/*.csv`` and ``tables/*.tex``.

Headline (scenario x controller), reference (each controller against the reference, per
scenario), all pairs and rankings (Friedman, average ranks, the critical difference). The
numbers are the report's own (the cells :func:`.headline.headline_tables` shows, the paired
tests of :mod:`.stats`, the pooled pair tests of :mod:`.pairs`, the rankings of
:mod:`.ranking`), not recomputed. CSV: full precision, one row per
scenario and controller (headline) or pair (all pairs), NaN empty. LaTeX: one ``tabular`` per
table with booktabs rules (``\\usepackage{booktabs}``), the unit in the header, a mean and its
95 % CI as ``mean [lo, hi]``; ``det.`` marks a run the seeds do not change (n = 1).
"""

from __future__ import annotations

import csv
import io
import math

TABLES_DIR = "tables"
_TEX_ESCAPE = {"\\": r"\textbackslash{}", "&": r"\&", "%": r"\%", "$": r"\$", "#": r"\#", "_": r"\_",
               "{": r"\{", "}": r"\}", "~": r"\textasciitilde{}", "^": r"\textasciicircum{}"}
_UNIT_TEX = {"·": r"\,", "²": r"$^2$", "³": r"$^3$", "−": "-", "∞": r"$\infty$", "×": r"$\times$"}


def tex(text) -> str:
    """``text`` escaped for LaTeX (its units' ·, ², ∞ as LaTeX)."""
    out = "".join(_TEX_ESCAPE.get(ch, ch) for ch in str(text))
    for k, v in _UNIT_TEX.items():
        out = out.replace(k, v)
    return out


def _num(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _csv(header: list[str], rows: list[list]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows([["" if isinstance(v, float) and math.isnan(v) else v for v in r] for r in rows])
    return buf.getvalue()


def _tabular(header: list[str], rows: list[list[str]], caption: str) -> str:
    lines = [f"% {caption}", r"\begin{tabular}{l" + "r" * (len(header) - 1) + "}", r"\toprule",
             " & ".join(header) + r" \\", r"\midrule"]
    lines += [" & ".join(r) + r" \\" for r in rows]
    lines += [r"\bottomrule", r"\end{tabular}", ""]
    return "\n".join(lines)


def headline_files(table: dict) -> dict[str, str]:
    """One headline table (a :func:`.headline.headline_tables` item) as ``{filename: text}``."""
    m, unit = table["metric"], table["unit"]
    rows = []
    for r in table["rows"]:
        for c in r["cells"]:
            rows.append([r["scenario"], c["controller"], _num(c["mean"]), _num(c["lo"]), _num(c["hi"]), c["n"],
                         bool(c["single"]), c["fail"], c["main"]])
    name = f"headline_{m}"
    u = f" ({unit})" if unit else ""
    text = _csv(["scenario", "controller", f"mean{u}", f"ci_lo{u}", f"ci_hi{u}", "n", "single", "failures", "shown"],
                rows)
    controllers = [c["controller"] for c in table["rows"][0]["cells"]]
    body = []
    for r in table["rows"]:
        cells = []
        for c in r["cells"]:
            ci = "(det.)" if c["ci"] == "det." else c["ci"]
            cell = tex(c["main"]) + (f" {tex(ci)}" if ci else "")
            cells.append(r"\textbf{" + cell + "}" if c["best"] else cell)
        body.append([tex(r["scenario"]), *cells])
    header = [f"scenario ({tex(m)} in {tex(unit)})" if unit else f"scenario ({tex(m)})", *map(tex, controllers)]
    return {f"{name}.csv": text,
            f"{name}.tex": _tabular(header, body, f"{m} ({unit}): mean over seeds [95 % BCa CI]; bold: lowest")}


def pairs_files(metric: str, unit: str, controllers: list[str], tests: list) -> dict[str, str]:
    """The all-pairs tests of one metric (:class:`.pairs.PairTest`, full horizon) as CSV and a
    controllers x controllers LaTeX matrix of median ratios (bold: p_Holm < 0.05)."""
    mine = [t for t in tests if t.metric == metric]
    rows = [[t.a, t.b, t.n, t.ratio, t.p, t.p_holm, t.r, t.n_a_worse, t.n_b_worse] for t in mine]
    text = _csv(["a", "b", "blocks", "median_ratio_a_over_b", "p", "p_holm", "rank_biserial", "a_worse_only",
                 "b_worse_only"], rows)
    by = {(t.a, t.b): t for t in mine}
    body = []
    for x in controllers:
        cells = []
        for y in controllers:
            t, flip = by.get((x, y)), False
            if t is None:
                t, flip = by.get((y, x)), True
            if x == y or t is None or not t.n:
                cells.append("--")
                continue
            ratio = (1.0 / t.ratio if t.ratio else math.inf) if flip else t.ratio
            cell = r"$\infty$" if math.isinf(ratio) else f"{ratio:.3g}"
            cells.append(r"\textbf{" + cell + "}" if t.significant else cell)
        body.append([tex(x), *cells])
    header = [f"{tex(metric)} ({tex(unit)}): row / column", *map(tex, controllers)]
    return {f"pairs_{metric}.csv": text,
            f"pairs_{metric}.tex": _tabular(header, body, f"{metric}: median ratio row/column over the scenario x "
                                                          "seed blocks; bold: p_Holm < 0.05")}


def _g(v: float) -> str:
    """3 significant digits; an infinite difference (a run that failed) as ∞ (LaTeX: $\\infty$ by :func:`tex`)."""
    return ("∞" if v > 0 else "−∞") if math.isinf(v) else f"{v:.3g}"


def _ci(lo: float, hi: float) -> str:
    return f" [{_g(lo)}, {_g(hi)}]" if lo == lo and hi == hi else ""


def reference_files(metric: str, unit: str, reference: str, controllers: list[str], scen_stats) -> dict[str, str]:
    """Each controller against ``reference``, per scenario (the paired tests of page 1, full horizon):
    CSV, and a scenarios x controllers LaTeX table of the median difference [95 % BCa CI]
    (bold: p_Holm < 0.05); None when no scenario has a test of ``metric``."""
    rows, body = [], []
    others = [c for c in controllers if c != reference]   # page 1's columns
    for st in scen_stats:
        cells, tested = [], False
        for c in others:
            t = st.tests.get(c, {}).get(metric)
            if t is None:
                cells.append("--")
                continue
            tested = True
            rows.append([st.name, c, reference, t.n, t.median_diff, t.lo, t.hi, t.p, t.p_holm])
            cell = f"{_g(t.median_diff)}{_ci(t.lo, t.hi)}" if t.median_diff == t.median_diff else "--"
            cells.append(r"\textbf{" + tex(cell) + "}" if t.significant else tex(cell))
        if tested:
            body.append([tex(st.name), *cells])
    if not rows:
        return {}
    u = f" ({unit})" if unit else ""
    text = _csv(["scenario", "controller", "reference", "n", f"median_diff{u}", f"ci_lo{u}", f"ci_hi{u}", "p",
                 "p_holm"], rows)
    header = [f"scenario ({tex(metric)} in {tex(unit)}, $-$ {tex(reference)})" if unit else
              f"scenario ({tex(metric)}, $-$ {tex(reference)})", *map(tex, others)]
    return {f"reference_{metric}.csv": text,
            f"reference_{metric}.tex": _tabular(header, body, f"{metric} ({unit}): median paired difference "
                                                              f"controller - {reference} over the seeds "
                                                              "[95 % BCa CI]; -inf / inf: only the reference / only the "
                                                              "controller failed; bold: p_Holm < 0.05")}


def ranking_files(rankings: dict, controllers: list[str]) -> dict[str, str]:
    """The rankings over the scenario x seed blocks: per metric Friedman's chi2 and p, N blocks,
    Nemenyi's critical difference and each controller's average rank (1 = best), as CSV and a
    metrics x controllers LaTeX table (bold: the best rank)."""
    if not rankings:
        return {}
    rows, body = [], []
    for m, rk in rankings.items():
        order = rk.order()
        for c in controllers:
            rows.append([m, c, rk.avg_ranks.get(c, math.nan), rk.n_blocks, rk.chi2, rk.p, rk.cd])
        cells = []
        for c in controllers:
            r = rk.avg_ranks.get(c, math.nan)
            cell = f"{r:.2f}" if math.isfinite(r) else "--"
            cells.append(r"\textbf{" + cell + "}" if order and c == order[0] else cell)
        p = "$<$1e-10" if rk.p < 1e-10 else f"{rk.p:.2g}" if math.isfinite(rk.p) else "--"
        cd = f"{rk.cd:.2f}" if math.isfinite(rk.cd) else "--"
        body.append([tex(m), *cells, str(rk.n_blocks), p, cd])
    text = _csv(["metric", "controller", "avg_rank", "blocks", "friedman_chi2", "friedman_p", "nemenyi_cd"], rows)
    header = ["metric", *map(tex, controllers), "N", "Friedman p", "CD"]
    return {"ranking.csv": text,
            "ranking.tex": _tabular(header, body, "average rank over the scenario x seed blocks (1 = best; bold: "
                                                  "best), Friedman's test, Nemenyi's critical difference")}


def paper_tables(headline: list[dict], analysis, metrics) -> dict[str, str]:
    """Every headline, reference, all-pairs and ranking table: ``{filename: text}`` for ``tables/``."""
    from .figures import metric_units

    out: dict[str, str] = {}
    for t in headline:
        out.update(headline_files(t))
    units = metric_units()
    for m in metrics:
        out.update(reference_files(m, units.get(m, ""), analysis.reference, analysis.controllers, analysis.scen_stats))
        if any(t.metric == m for t in analysis.pairs_full):
            out.update(pairs_files(m, units.get(m, ""), analysis.controllers, analysis.pairs_full))
    out.update(ranking_files(analysis.rankings, analysis.controllers))
    return out
