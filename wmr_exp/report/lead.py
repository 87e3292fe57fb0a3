"""Page 1: the reference against every other controller, the ranking, failure as time to event, and
the paper's claims with their causes, as generated text and two small tables (plain data for the
template). Every number comes from :class:`.analysis.Analysis` and the claims."""

from __future__ import annotations

import math

from .analysis import Analysis, tally
from .content import fmt

PRIMARY = "iae_pos_post"     # the ranking and the probability of improvement shown on page 1


def ordinal(n: int) -> str:
    """1st, 2nd, 3rd, 4th, 11th, 12th, 13th, 21st."""
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def _list(names) -> str:
    names = list(names)
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " and " + names[-1] if names else ""


RUNNING_NAME = 40   # characters of the sweep's name in the page footer


def title(sweep, a: Analysis, short: bool = False) -> str:
    """'{sweep name}: {reference} against k other controllers' (short: the name cut for the page footer)."""
    others = len(a.controllers) - 1
    what = f"{a.reference} against {others} other controller{'s' if others != 1 else ''}" if others else a.reference
    name = sweep.name
    if short and len(name) > RUNNING_NAME:
        name = name[:RUNNING_NAME - 1] + "…"
    return f"{name}: {what}"


def primary(a: Analysis) -> str:
    return PRIMARY if PRIMARY in a.rankings else next(iter(a.rankings), PRIMARY)


def _logrank_text(a: Analysis, c: str) -> str:
    tests = [t for t in a.survival.tests if t.controller == c and math.isfinite(t.p)]
    if not tests:
        return "no failure either side"
    less = sum(t.significant and t.z < 0 for t in tests)
    more = sum(t.significant and t.z > 0 for t in tests)
    parts = []
    if less:
        parts.append(f"less in {less}")
    if more:
        parts.append(f"more in {more}")
    ns = len(tests) - less - more
    if ns:
        parts.append(f"n.s. {ns}")
    return ", ".join(parts) + f" of {len(tests)}"


def _tally_text(t: dict) -> str:
    if not t["n"]:
        return "–"
    return f"{t['lower']} / {t['higher']} / {t['ns']}"


def reference_rows(a: Analysis) -> list[dict]:
    """One row per controller (the reference first): failures, log-rank, the paired tests' tally in
    both forms, P(better than the reference) and the average rank on the primary metric."""
    m = primary(a)
    rk = a.rankings.get(m)
    rows = []
    for c in a.controllers:
        cv = a.survival.pooled_curves.get(c)
        full = [t for st in a.scen_stats for t in st.tests.get(c, {}).values()]
        both = [t for (s, k), by in a.both.items() if k == c for t in by.values()]
        imp = a.improvement(m, c, a.reference)
        rows.append({
            "controller": c, "reference": c == a.reference,
            "fails": cv.text(short=True) if cv is not None else "–",
            "logrank": "reference" if c == a.reference else _logrank_text(a, c),
            "full": "reference" if c == a.reference else _tally_text(tally(full)),
            "both": "reference" if c == a.reference else _tally_text(tally(both)),
            "poi": "–" if imp is None or not math.isfinite(imp.p) else
            f"{imp.p:.2f} [{imp.lo:.2f}, {imp.hi:.2f}]",
            "rank": fmt(rk.avg_ranks[c], 3) if rk and c in rk.avg_ranks else "–",
            "best_rank": bool(rk and rk.avg_ranks and c == rk.order()[0]),
        })
    return rows


def lead_findings(a: Analysis, claims: list) -> list[str]:
    """A few generated sentences: who fails, who ranks first, what the paired tests say in each form."""
    out = []
    ref = a.reference
    cv = a.survival.pooled_curves.get(ref)
    never = [c for c in a.controllers if c != ref and a.survival.pooled_curves.get(c) is not None
             and not a.survival.pooled_curves[c].events]
    if cv is not None:
        s = f"{ref} (the reference): {cv.text()} over every scenario"
        fail = [f"{c} {a.survival.pooled_curves[c].events} of {a.survival.pooled_curves[c].n}" for c in a.controllers
                if c != ref and c in a.survival.pooled_curves and a.survival.pooled_curves[c].events]
        if never:
            s += f"; {_list(never)} never fail{'s' if len(never) == 1 else ''}"
        if fail:
            s += f"; failures of the others: {', '.join(fail)}"
        out.append(s + ".")
    m = primary(a)
    rk = a.rankings.get(m)
    if rk and rk.avg_ranks:
        order = rk.order()
        pos = order.index(ref) + 1 if ref in order else None
        p = ("" if not math.isfinite(rk.p) else " (Friedman p < 1e-10)" if rk.p < 1e-10
             else f" (Friedman p = {fmt(rk.p, 2)})")
        s = (f"Ranked on {m} over {rk.n_blocks} scenario × seed blocks{p}: {order[0]} first "
             f"(average rank {fmt(rk.avg_ranks[order[0]], 3)})")
        if pos and pos > 1:
            s += f", {ref} {ordinal(pos)} of {len(order)} ({fmt(rk.avg_ranks[ref], 3)})"
        tied = [c for c in order[1:] if not rk.differ(order[0], c)]
        s += (f"; within Nemenyi's CD = {fmt(rk.cd, 3)} of the first: {_list(tied)}" if tied else
              f"; every other differs from it by more than Nemenyi's CD = {fmt(rk.cd, 3)}")
        out.append(s + ".")
    full = tally([t for st in a.scen_stats for by in st.tests.values() for t in by.values()])
    both = tally([t for by in a.both.values() for t in by.values()])
    det = [st.name for st in a.scen_stats if not st.stochastic]
    if det and len(det) == len(a.scen_stats):
        out.append(f"Every scenario is deterministic here (each seed gives the same run), so each controller is one "
                   f"run per scenario and nothing is tested against {ref}: with scenario=drawn each seed draws an "
                   f"instance.")
    elif det:
        out.append(f"Deterministic (one run each, not tested): {_list(det)}.")
    if full["n"]:
        s = (f"Paired tests against {ref}: over the full horizon (a failed run is its seed's worst value) "
             f"{full['lower']} of {full['n']} favour the other controller and {full['higher']} favour {ref}")
        if both["n"]:
            s += (f"; while both still run (up to 0.5 s before the earlier failure) {both['lower']} of {both['n']} "
                  f"favour the other and {both['higher']} favour {ref}")
        out.append(s + ".")
    if claims:
        setup = [c for c in claims if c.setup is not None]
        rep_setup = sum(c.setup.verdict == "reproduced" for c in setup)
        rep = sum(c.verdict == "reproduced" for c in claims)
        s = f"The paper's claims: {rep} of {len(claims)} reproduced under the sweep's conditions"
        if setup:
            s += f", {rep_setup} of {len(setup)} on the paper's own setup"
        out.append(s + " (Table 2, with the causes; in full in section 6).")
    return out


def reversals(a: Analysis) -> list[str]:
    """Where the full-horizon test favours the other controller (the reference failed) but the
    both-running test favours the reference, significantly."""
    from .both_running import FULL_OF, WINDOW_TITLES

    out = []
    for (s, c), by in a.both.items():
        st = next((x for x in a.scen_stats if x.name == s), None)
        if st is None:
            continue
        for m, t in by.items():
            f = st.tests.get(c, {}).get(FULL_OF[m])
            if f is None or not t.significant or not t.r > 0 or not f.r < 0 or not f.n_worst:
                continue
            out.append(f"{s}: {a.reference} − {c} on {WINDOW_TITLES[m]} while both run = {fmt(-t.median_diff, 3)} "
                       f"(p_Holm = {fmt(t.p_holm, 2)}, n = {t.n}), though {a.reference} fails more")
    return out


PAGE1_CAUSES = 1    # causes on page 1 (all of them in section 6)


def first(text: str) -> str:
    """The first clause of a deciding number (page 1; the whole number is in section 6)."""
    return text.split("; ")[0] if text else ""


SHORT = {"thm1": "(22)+(23): s reaches 0 in finite time despite disturbances",
         "thm2": "(15): the tracking errors converge to 0", "fig5": "the velocities track the commanded ones",
         "fig6": "the torques under the disturbance settle", "fig8": "ξ̂ reach a stable state in finite time",
         "remark2": "the dead zone stops ξ̂ rising", "robust": "robust to disturbances and uncertainties"}


def verdict_rows(claims: list) -> list[dict]:
    return [{"key": c.key, "source": c.source, "statement": SHORT.get(c.key, c.statement),
             "setup": c.setup.verdict if c.setup else "not run", "setup_css": c.setup.css if c.setup else "untested",
             "setup_number": first(c.setup.number) if c.setup else "", "verdict": c.verdict, "css": c.css,
             "number": first(c.number), "cause": "; ".join(c.causes[:PAGE1_CAUSES]),
             "more_causes": max(0, len(c.causes) - PAGE1_CAUSES), "part": c.part} for c in claims]
