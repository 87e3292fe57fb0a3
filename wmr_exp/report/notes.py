"""Where the setup departs from the paper, and what the paper leaves open that this setup fixes.

Static notes state facts of the configuration (parameter ranges, r, the μ'' typo). Every
note that speaks of a result is computed from this report's runs, so it cannot contradict
the tables next to it.
"""

from __future__ import annotations

import math

import pandas as pd

from ..core.disturbances import DISTURBANCES
from .content import fmt, frac
from .evidence import Evidence, fail_text, failures, is_asmc
from .load import finite

MAX_ITEMS = 4   # scenarios listed by name in a note
GREEK = {"eps1": "ε1", "eps2": "ε2", "eta1": "η1", "eta2": "η2"}


def _inner(cfg):
    return (cfg.get("controller") or {}).get("inner") or {}


def _parts(cfg) -> dict[str, dict]:
    d = cfg.get("disturbance") or {}
    return {k: v for k, v in d.items() if isinstance(v, dict)}


def proof_ranges(configs: dict[str, dict]) -> list[str]:
    outside: dict[str, list[str]] = {}
    for c, cfg in configs.items():
        inner = _inner(cfg)
        if not is_asmc(inner.get("kind")):   # the paper's (18)-(23) and its repairs share (18)'s gains
            continue
        bad = [f"{GREEK[k]} = {frac(float(inner[k]))}" for k in GREEK
               if k in inner and finite(inner[k]) and not 0 < float(inner[k]) < 1]
        if bad:
            outside.setdefault(", ".join(bad), []).append(c)
    return [f"Parameters outside the proof's ranges: {params} ({', '.join(ctrls)}). The proof of Theorem 1 assumes "
            "0 < ε_i < 1 and 0 < η_i < 1, but the paper simulates ε1 = 4/3, η1 = 1.5 and η2 = 1.1; they are kept "
            "as the paper simulates them (SPEC §1), so the paper's argument does not guarantee finite-time reaching "
            "for these runs." for params, ctrls in outside.items()]


def adaptation_result(ev: Evidence) -> str | None:
    """The ‖q‖ note, with what happened in this sweep to each variant of the paper's law."""
    ctrls = ev.laws["paper"] + ev.laws["deadzone"] + ev.laws["frozen"]
    if not ctrls:
        return None
    parts = []
    for c in ctrls:
        f = failures(ev.rows([c]))
        parts.append(f"{c}: " + (fail_text(f) if f["bad"] else f"none of {f['n']} runs diverged or was lost"))
    hz = sorted({h for h in ev.horizon.values() if math.isfinite(h)})
    return ("‖q‖ in the adaptive bound d̂ = ξ̂0 + ξ̂1‖q‖ + ξ̂2‖q'‖² is the norm of the posture with the unwrapped "
            "heading θ, as the paper writes it (SPEC §1), so on the circle it grows with every turn, and with plain "
            "adaptation (22) and a sampled sign term ‖s‖ never reaches exactly 0, so ξ̂ keeps growing. In this "
            "sweep (horizon " + " / ".join(f"{fmt(h)} s" for h in hz) + "): " + "; ".join(parts) + ".")


def left_open(ev: Evidence, controller_cfgs: dict, scenario_cfgs: dict) -> list[str]:
    """What the paper does not state and this setup assumes: r, μ(0), ξ̂(0), the disturbance
    signal and its magnitude, the horizon, ΔM̄."""
    out = []
    cfgs = list(scenario_cfgs.values()) or list(controller_cfgs.values())
    plant = {(fmt((c.get("plant") or {}).get("r", math.nan)), str((c.get("plant") or {}).get("mu0", "?")))
             for c in cfgs}
    xi0 = {str(_inner(c).get("xi_init")) for c in controller_cfgs.values() if _inner(c).get("xi_init") is not None}
    if plant:
        out.append("Left open by the paper and fixed here: wheel radius r = " + " / ".join(sorted({p[0] for p in plant}))
                   + " m, initial velocities μ(0) = " + " / ".join(sorted({p[1] for p in plant}))
                   + (f", initial estimates ξ̂(0) = {' / '.join(sorted(xi0))}" if xi0 else "") + " (SPEC §1).")
    # the disturbance signal and its size
    kinds: dict[str, list[str]] = {}
    combined: dict[str, list[str]] = {}   # a scenario of several parts: its share is the combination's
    for s, cfg in scenario_cfgs.items():
        parts = [str(p.get("kind", n)) for n, p in _parts(cfg).items()]
        for kind in parts:
            kinds.setdefault(kind, [])
            if len(parts) == 1:
                kinds[kind].append(s)
        if len(parts) > 1:
            combined[s] = parts
    df = ev.df

    def share(scen: list[str]) -> str:
        if "dist_frac" not in df or not scen:
            return ""
        v = pd.to_numeric(df.loc[df["scenario"].isin(scen) & df["status"].isin(["ok", "lost"]), "dist_frac"],
                          errors="coerce").dropna()
        v = v[v > 0]
        if not len(v):
            return ""
        return (f", peak {100 * v.min():.3g}–{100 * v.max():.3g} % of the control authority" if v.max() > v.min()
                else f", peak {100 * v.min():.3g} % of the control authority")

    if kinds:
        items = [f"{kind}: {getattr(DISTURBANCES.get(kind), 'summary', 'as configured')}{share(scen)}"
                 for kind, scen in kinds.items()]
        for s, parts in combined.items():
            items.append(f"{s}: {' + '.join(parts)} applied together{share([s])} (the share of the combination)")
        out.append("The paper shows its disturbance (Fig. 7) but gives neither its formula nor its size. Here: "
                   + "; ".join(items) + ". " + authority_text(cfgs))
    else:
        out.append("The paper simulates with a disturbance (Figs. 6–7) whose formula and size it does not give; "
                   "this sweep has none.")
    hz = sorted({h for h in ev.horizon.values() if math.isfinite(h)})
    out.append("The paper does not state its simulated horizon; here T = " + " / ".join(f"{fmt(h)} s" for h in hz)
               + f", and the headline metrics are taken after the start-up transient, on t ≥ T_tr = "
               f"{fmt(ev.t_transient)} s (SPEC §6.1).")
    out.append(delta_m(ev, scenario_cfgs))
    return out


def authority_text(cfgs: list[dict]) -> str:
    """The control authority the shares are taken of: ``(2 tau_a / r, 2 b tau_a / r)``, the formula of
    ``core.simulate.authority`` (not imported: that module loads the compiled engine)."""

    def authority(tau, b, r):
        return 2.0 * tau / r, 2.0 * b * tau / r

    vals = set()
    for c in cfgs:
        sc, pl = c.get("scenario") or {}, c.get("plant") or {}
        tau_a = sc.get("tau_authority")
        sat = (_parts(c).get("saturation") or {}).get("tau_max")
        if finite(tau_a) and finite(pl.get("b")) and finite(pl.get("r")):
            tau = min(float(tau_a), float(sat)) if finite(sat) else float(tau_a)
            f_a, t_a = authority(tau, float(pl["b"]), float(pl["r"]))
            vals.add((fmt(tau), fmt(f_a), fmt(t_a)))
    if not vals:
        return ""
    return ("Control authority: both wheels at τ_a per wheel give the force 2τ_a/r and the torque 2bτ_a/r: "
            + "; ".join(f"τ_a = {t} N·m → {f} N, {m} N·m" for t, f, m in sorted(vals))
            + " (τ_a = scenario.tau_authority, or tau_max where the torque is saturated).")


def delta_m(ev: Evidence, scenario_cfgs: dict) -> str:
    """ΔM̄ = J^T ΔM J of (11): what each scenario makes it."""
    df = ev.df
    items = []
    for s, cfg in scenario_cfgs.items():
        parts = _parts(cfg)
        g = df[df["scenario"] == s]
        if "param_mismatch" in parts:
            rng = []
            for k, sym in (("m_scale", "m"), ("I_scale", "I"), ("r_scale", "r")):
                col = f"drawn_param_mismatch_{k}"
                v = pd.to_numeric(g[col], errors="coerce").dropna() if col in g else pd.Series(dtype=float)
                if len(v):
                    rng.append(f"true {sym} × {fmt(v.min(), 3)}–{fmt(v.max(), 3)}")
            items.append(f"{s}: " + (", ".join(rng) if rng else "true m, I, r scaled") + " (drawn per seed)")
        if "payload" in parts:
            p = parts["payload"]
            rng = []
            for k, sym, u in (("dm", "Δm", "kg"), ("dI", "ΔI", "kg·m²"), ("t0", "at t", "s")):
                col = f"drawn_payload_{k}"
                v = pd.to_numeric(g[col], errors="coerce").dropna() if col in g else pd.Series(dtype=float)
                rng.append(f"{sym} = {fmt(v.min(), 3)}–{fmt(v.max(), 3)} {u}" if len(v) else f"{sym} = {fmt(p.get(k))} {u}")
            items.append(f"{s}: " + ", ".join(rng))
    base = ("The paper's uncertainty ΔM̄ = JᵀΔMJ in (11) is not quantified; here ΔM̄ = diag(Δm, ΔI) of the "
            "true plant against the controller's nominal m, I")
    if not items:
        return base + ", and it is 0 in every scenario of this sweep (nominal plant)."
    more = f"; and {len(items) - MAX_ITEMS} more scenarios (appendix A)" if len(items) > MAX_ITEMS else ""
    return base + ": " + "; ".join(items[:MAX_ITEMS]) + more + "; 0 in the other scenarios."


def time_stepping(configs: dict[str, dict]) -> str | None:
    sims = {(str((c.get("sim") or {}).get("mu_c_dot", "?")), fmt((c.get("sim") or {}).get("dt", math.nan)))
            for c in configs.values()}
    if not sims:
        return None
    how = sorted({"exact (chain rule through (7))" if s[0] == "exact" else "a backward difference" for s in sims})
    return ("Time stepping: the controller is sampled every " + " / ".join(sorted({f"{s[1]} s" for s in sims}))
            + ", its torque held, and the plant integrated by RK4 over each period (the paper used Simulink and does "
            "not state its solver); μ_c' is " + " / ".join(how) + " (SPEC §2–§3). The μ'' of (10)–(12) is read as "
            "μ' (a typo in the paper).")


def notes(ev: Evidence, controller_cfgs: dict, scenario_cfgs: dict) -> list[str]:
    out = proof_ranges(controller_cfgs)
    res = adaptation_result(ev)
    if res:
        out.append(res)
    out.append("The outer loop (15) uses half angles, so it is 4π-periodic in θ_e: with the wrapped θ_e, μ_c jumps "
               "when |θ_e| passes π, and the exact μ_c' does not see that jump (SPEC §2).")
    out += left_open(ev, controller_cfgs, scenario_cfgs)
    ts = time_stepping({**scenario_cfgs, **controller_cfgs})
    if ts:
        out.append(ts)
    return out
