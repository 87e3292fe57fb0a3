"""The report's headline and all-pairs tables for a paper: ``tables/*.csv`` and ``tables/*.tex``.

The numbers are the report's own (the cells :func:`.headline.headline_tables` shows and the
pooled pair tests of :mod:`.pairs`), not recomputed. CSV: full precision, one row per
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


def paper_tables(headline: list[dict], analysis, metrics) -> dict[str, str]:
    """Every headline table and every metric's all-pairs table: ``{filename: text}`` for ``tables/``."""
    from .figures import metric_units

    out: dict[str, str] = {}
    for t in headline:
        out.update(headline_files(t))
    units = metric_units()
    for m in metrics:
        if any(t.metric == m for t in analysis.pairs_full):
            out.update(pairs_files(m, units.get(m, ""), analysis.controllers, analysis.pairs_full))
    return out
