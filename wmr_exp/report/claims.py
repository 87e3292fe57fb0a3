"""The paper's claims, each with a verdict computed from the data: under the sweep's conditions and,
when the extra runs are there (:mod:`.verdict_runs`), on the paper's own setup; a failure comes with
its cause, named from the ablations in the data (:mod:`.causes`).

A verdict is ``reproduced``, ``not reproduced`` or ``not tested here``; every one comes with
the number that decides it and the runs it was computed on. The criteria (module constants)
are stated in the report's method section:

* Theorem 1 (s reaches zero in finite time): every run of the paper's law keeps tracking and
  has ``|s_1|, |s_2| <= tol_s`` on at least ``BAND_SHARE`` of the post-transient window
  (``s_band_frac``): on a sampled law with a sign term s can only reach a band, not 0.
* Theorem 2 / Fig. 4 (tracking errors converge to zero under (15)): decided on the loop it is
  about, (15) with the ideal inner loop, else (15)+(23) with ξ̂ frozen: every run keeps tracking
  and ``conv_time`` is finite (``e_pos <= tol_pos`` and ``|theta_e| <= tol_theta`` held to the end),
  on the scenarios without a disturbance when the sweep has any, else on all.
* Fig. 5 (velocities track): in every run of the law (its series, up to 0.5 s before a failure),
  ``|v_c - v|`` and ``|omega_c - omega|`` stay within ``VEL_TOL`` after the transient.
* Fig. 6 (the torques under the disturbance settle): the chattering envelope in the last second
  is at most ``ENV_GROWTH`` times that just after the transient (+ ``ENV_FLOOR``), every run.
* Fig. 8 (ξ̂ reach a stable state in finite time) and Remark 2 (the dead zone stops their
  drift): :mod:`.claims_xi`.
* Robustness (abstract, section 6): in every scenario with a disturbance or uncertainty,
  every run keeps tracking and converges as for Theorem 2.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from .claim import (NOT_REPRODUCED, NOT_TESTED, REPRODUCED, Claim, Verdict, fmt3, horizon_text,  # noqa: F401
                    missing, no_law, runs_text, unit_of)
from .claims_xi import fig8, remark2
from .evidence import Evidence, fail_text, failures

BAND_SHARE = 0.99
VEL_TOL = 0.02       # m/s and rad/s
ENV_GROWTH = 2.0
ENV_FLOOR = 0.05     # N m
MAX_NAMED = 2        # scenarios named in a deciding number (the findings name them all)


# --------------------------------------------------------------------------- the claims
def theorem1(ev: Evidence) -> Claim:
    c = Claim("thm1", "Theorem 1", "with (22) and (23), the sliding variable s reaches zero in finite time, "
              "despite uncertainties and disturbances",
              f"|s₁|, |s₂| ≤ {fmt3(ev.tol_s)} on ≥ {BAND_SHARE:.0%} of t ≥ {fmt3(ev.t_transient)} s "
              f"(s_band_frac) in every run, none diverged or lost", NOT_TESTED, "")
    ctrls = ev.laws["paper"]
    if not ctrls:
        c.number = no_law(ev, "paper")
        return c
    rows = ev.rows(ctrls)
    f = failures(rows)
    ok = rows[rows["status"] == "ok"]
    if not ev.has("s_band_frac") and not f["bad"]:
        c.number = missing("s_band_frac")
        return c
    c.runs = runs_text(rows, ev)
    band = pd.to_numeric(ok.get("s_band_frac", pd.Series(dtype=float)), errors="coerce").dropna()
    parts = []
    if len(band):
        parts.append(f"in the band on {band.min():.1%}–{band.max():.1%} of the window "
                     f"({int((band >= BAND_SHARE).sum())} of {len(band)} finished runs ≥ {BAND_SHARE:.0%})")
        s1 = pd.to_numeric(ok.get("s1_max_post"), errors="coerce").max() if "s1_max_post" in ok else math.nan
        s2 = pd.to_numeric(ok.get("s2_max_post"), errors="coerce").max() if "s2_max_post" in ok else math.nan
        if math.isfinite(s1) and math.isfinite(s2):
            parts.append(f"max |s₁| = {fmt3(s1)} {unit_of('s1_max_post')}, max |s₂| = {fmt3(s2)} {unit_of('s2_max_post')}")
    if f["bad"]:
        parts.append(fail_text(f))
    c.number = "; ".join(parts)
    c.verdict = REPRODUCED if not f["bad"] and len(band) and (band >= BAND_SHARE).all() else NOT_REPRODUCED
    return c


def theorem2(ev: Evidence, scenarios=None) -> Claim:
    """Theorem 2 is about (15) alone: decided with the ideal inner loop when the sweep has it, else
    with (15)+(23) and ξ̂ frozen (no_adapt), else on the paper's full law."""
    undisturbed = [s for s in ev.scope if not ev.disturbed.get(s, True)] if scenarios is None else list(scenarios)
    where = "the undisturbed scenario(s)" if undisturbed else "every scenario (none is undisturbed)"
    c = Claim("thm2", "Theorem 2, Figs. 3–4", "with (15), the tracking errors x_e, y_e, θ_e converge to zero",
              f"conv_time finite (e_pos ≤ {fmt3(ev.tol_pos)} m and |θ_e| ≤ {fmt3(ev.tol_theta)} rad held to the "
              f"end) in every run on {where}, none diverged or lost", NOT_TESTED, "")
    for law, part in (("ideal", "(15) with the ideal inner loop μ = μ_c"),
                      ("frozen", "(15) + (23) with ξ̂ frozen"), ("paper", "the full law (15) + (23) + (22)")):
        ctrls = ev.laws[law]
        if ctrls:
            break
    else:
        c.number = no_law(ev, "paper")
        return c
    c.part = f"{part} ({', '.join(ctrls)})"
    rows = ev.rows(ctrls, undisturbed or ev.scope)
    f = failures(rows)
    ok = rows[rows["status"] == "ok"]
    conv = pd.to_numeric(ok["conv_time"], errors="coerce")
    c.runs = runs_text(rows, ev)
    n_conv = int(np.isfinite(conv).sum())
    parts = [f"{part}: converged in {n_conv} of {len(rows)} runs"
             + (f" by t = {fmt3(conv[np.isfinite(conv)].max())} s" if n_conv else "")]
    if "ss_err_pos" in ok and len(ok):
        parts.append(f"s.s. error ≤ {fmt3(pd.to_numeric(ok['ss_err_pos'], errors='coerce').max())} m")
    if f["bad"]:
        parts.append(fail_text(f))
    parts.append(f"horizon {horizon_text(ev, rows)}")
    c.number = "; ".join(parts)
    c.verdict = REPRODUCED if len(rows) and n_conv == len(rows) else NOT_REPRODUCED
    return c


def _drawn(ev: Evidence, ctrls, scenarios=None) -> list[tuple[str, str, dict]]:
    """(scenario, controller, facts) of every run of ``ctrls`` measured on its series (up to 0.5 s
    before a failure), or, when none was, of the one run per scenario drawn in the figures."""
    scenarios = ev.scope if scenarios is None else scenarios
    if ev.run_facts:
        rows = ev.rows(ctrls, scenarios)
        got = [(s, c, ev.run_facts[rd]) for s, c, rd in zip(rows["scenario"], rows["controller_label"], rows["run_dir"])
               if rd in ev.run_facts]
        if got:
            return got
    return [(s, c, f) for (s, c), f in ev.facts.items() if c in ctrls and s in scenarios]


def fig5(ev: Evidence) -> Claim:
    c = Claim("fig5", "Fig. 5", "the linear and angular velocities track the commanded ones",
              f"|v_c − v| ≤ {fmt3(VEL_TOL)} m/s and |ω_c − ω| ≤ {fmt3(VEL_TOL)} rad/s for t ≥ "
              f"{fmt3(ev.t_transient)} s in every run (its series), none diverged or lost",
              NOT_TESTED, "")
    ctrls = ev.laws["paper"]
    if not ctrls:
        c.number = no_law(ev, "paper")
        return c
    drawn = _drawn(ev, ctrls)
    if not drawn:
        c.number = "no series of the paper's law was read (or readable)"
        return c
    ok = [f for _, _, f in drawn if f["status"] == "ok" and math.isfinite(f.get("v_err_post", math.nan))
          and math.isfinite(f.get("omega_err_post", math.nan))]
    fv = max(ok, key=lambda f: f["v_err_post"], default={})
    fw = max(ok, key=lambda f: f["omega_err_post"], default={})
    v, w = fv.get("v_err_post", math.nan), fw.get("omega_err_post", math.nan)
    bad = [(s, f["status"]) for s, _, f in drawn if f["status"] != "ok"]
    c.runs = f"{len(drawn)} run(s) of {', '.join(ctrls)}"
    parts = []
    if ok:
        parts.append(f"max |v_c − v| = {fmt3(v)} m/s, |ω_c − ω| = {fmt3(w)} rad/s in {len(ok)} run(s) that kept "
                     f"tracking (at t = {fmt3(fv.get('v_err_t'))} s and {fmt3(fw.get('omega_err_t'))} s)")
    if bad:
        parts.append(f"{len(bad)} of {len(drawn)} runs " + " or ".join(sorted({b for _, b in bad})))
    if not ok and not bad:
        c.number = f"no run is longer than T_tr = {fmt3(ev.t_transient)} s"
        return c
    c.number = "; ".join(parts)
    good = bool(ok) and not bad and v <= VEL_TOL and w <= VEL_TOL
    c.verdict = REPRODUCED if good else NOT_REPRODUCED
    return c


def fig6(ev: Evidence) -> Claim:
    disturbed = [s for s in ev.scope if ev.disturbed.get(s, False)]
    c = Claim("fig6", "Fig. 6", "the torques of (23) under the disturbance settle (no growing chattering)",
              f"chattering envelope in the last second ≤ {fmt3(ENV_GROWTH)}× that in the first second after "
              f"{fmt3(ev.t_transient)} s (+{fmt3(ENV_FLOOR)} N·m) in every run with a disturbance",
              NOT_TESTED, "")
    ctrls = ev.laws["paper"]
    if not ctrls:
        c.number = no_law(ev, "paper")
        return c
    if not disturbed:
        c.number = "no scenario of this sweep has a disturbance"
        return c
    drawn = [d for d in _drawn(ev, ctrls, disturbed) if "tau_env_first" in d[2]]
    if not drawn:
        c.number = "no series of the paper's law under a disturbance was read (or readable)"
        return c
    c.runs = f"{len(drawn)} run(s) of {', '.join(ctrls)}"
    grow = [(s, f) for s, _, f in drawn if f["status"] != "ok"
            or f["tau_env_last"] > ENV_GROWTH * f["tau_env_first"] + ENV_FLOOR]
    worst = max(drawn, key=lambda d: d[2]["tau_env_last"] - d[2]["tau_env_first"])
    s, _, f = worst
    worst_text = (f"envelope ±{fmt3(f['tau_env_first'], 2)} N·m after the transient → ±{fmt3(f['tau_env_last'], 2)} "
                  f"N·m at t = {fmt3(f['t_end'])} s ({s}" + (f", {f['status']}" if f["status"] != "ok" else "") + ")")
    c.number = (f"grows in {len(grow)} of {len(drawn)} runs; the most: {worst_text}" if grow else
                f"settles in all {len(drawn)} runs; the most growth: {worst_text}")
    c.verdict = NOT_REPRODUCED if grow else REPRODUCED
    return c


def robustness(ev: Evidence) -> Claim:
    disturbed = [s for s in ev.scope if ev.disturbed.get(s, False)]
    c = Claim("robust", "Abstract, section 6", "the controller is robust to external disturbances and parameter "
              "uncertainties", "in every scenario with a disturbance or uncertainty, every run keeps tracking "
              "and converges (as for Theorem 2)", NOT_TESTED, "")
    ctrls = ev.laws["paper"]
    if not ctrls:
        c.number = no_law(ev, "paper")
        return c
    if not disturbed:
        c.number = "no scenario of this sweep has a disturbance or uncertainty"
        return c
    rows = ev.rows(ctrls, disturbed)
    c.runs = runs_text(rows, ev)
    bad = []
    for s, g in rows.groupby("scenario", sort=False):
        f = failures(g)
        conv = pd.to_numeric(g["conv_time"], errors="coerce")
        unconverged = int(((g["status"] == "ok") & ~np.isfinite(conv)).sum())
        if f["bad"] or unconverged:
            text = fail_text(f, of=False)
            if unconverged:
                text += ("; " if text else "") + f"not converged in {unconverged} of {f['n']}"
            bad.append(f"{s} ({text})")
    kept = len(disturbed) - len(bad)
    c.number = f"kept tracking in {kept} of {len(disturbed)} disturbed scenario(s)"
    if bad:
        shown = bad[:MAX_NAMED]
        c.number += "; failed under " + "; ".join(shown) + (f"; and {len(bad) - MAX_NAMED} more"
                                                             if len(bad) > MAX_NAMED else "")
    c.verdict = NOT_REPRODUCED if bad else REPRODUCED
    return c


CLAIMS = (theorem1, theorem2, fig5, fig6, fig8, remark2, robustness)


def evaluate(ev: Evidence, setup: Evidence | None = None, ladder: Evidence | None = None) -> list[Claim]:
    """Every claim under the sweep's conditions; with ``setup`` (the paper's own setup) also there;
    with ``ladder`` (the paper preset at several dt, and (15) with the ideal inner loop) the part
    Theorem 2 is about on the paper's setup; each failure with its cause (:mod:`.causes`)."""
    from .causes import explain

    claims = [f(ev) for f in CLAIMS]
    for c, f in zip(claims, CLAIMS):
        if c.key == "thm2" and ladder is not None and ladder.laws["ideal"]:
            base = [s for s, dt in ladder.dt.items() if abs(dt - 0.001) < 1e-12] or ladder.scope[:1]
            s = theorem2(ladder, base)
        elif setup is not None:
            s = f(setup)
        else:
            continue
        c.setup = Verdict(s.verdict, s.number, s.runs)
    for c in claims:
        c.causes = explain(c, ev, setup, ladder)
    return claims
