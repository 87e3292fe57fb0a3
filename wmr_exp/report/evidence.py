"""What the claims and findings are computed from: the sweep's table, which controllers
implement which of the paper's laws, which scenarios are disturbed, the horizon, and the
numbers measured on the drawn runs' series. Plain data, built once per report.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .load import Sweep, finite

FAILED = ("diverged", "lost")   # statuses of a run that stopped tracking
#: Disturbance kinds outside what the paper claims to handle: it leaves input saturation to future work
#: (section 6), so the claims are checked without these scenarios (the findings still show them).
OUT_OF_SCOPE = ("saturation",)
#: The paper's torque loop (18)-(23) is inner kind ASMC; its repairs of (22)/(23) are ASMC_PREFIX + a name.
ASMC, ASMC_PREFIX = "asmc", "asmc_"
#: The built-in repairs: inner kind -> what it changes.
REPAIRS = {"asmc_sigma": "σ-modification of (22)", "asmc_emod": "e-modification of (22)",
           "asmc_proj": "projection of ξ̂ in (22)", "asmc_qe": "d̂ on q_e in (23)", "asmc_bl": "boundary layer in (23)"}
#: ASMC variants whose d̂ is built on the tracking error q_e instead of the posture q (translation invariant).
ERROR_REGRESSOR = ("asmc_qe",)


def is_asmc(kind) -> bool:
    """The inner loop is ASMC (18)–(23): the paper's (``asmc``) or a repair of its (22)/(23) (``asmc_sigma``,
    ``asmc_emod``, ``asmc_proj``, ``asmc_qe``, ``asmc_bl``): the same surface (18), ξ̂ and d̂."""
    return str(kind) == ASMC or str(kind).startswith(ASMC_PREFIX)


def uses_posture(inner: dict) -> bool:
    """An adaptive ASMC variant whose d̂ = ξ̂₀ + ξ̂₁‖q‖ + ξ̂₂‖q̇‖² uses the world posture q (not translation
    invariant); ``inner``: the loop's resolved config."""
    return (is_asmc(inner.get("kind")) and str(inner.get("kind")) not in ERROR_REGRESSOR
            and inner.get("adaptation") != "frozen")


@dataclass
class Evidence:
    sweep: Sweep
    laws: dict[str, list[str]]          # "paper": (15)+(23)+(22); "deadzone": (15)+(23)+(31)-(33); "frozen";
    #                                     "repair": (15) + a repair of (22)/(23) (asmc_*); "ideal"
    disturbed: dict[str, bool]          # scenario -> has any disturbance, uncertainty, noise or limit
    out_of_scope: dict[str, str]        # scenario -> the OUT_OF_SCOPE kinds it has (claims skip it)
    horizon: dict[str, float]           # scenario -> sim.duration (s)
    t_transient: float = 5.0
    tol_s: float = 0.01
    tol_pos: float = 0.02
    tol_theta: float = 0.02
    lost_pos: float = 0.5
    facts: dict[tuple[str, str], dict] = field(default_factory=dict)  # (scenario, controller) -> run_facts
    describe: dict[str, str] = field(default_factory=dict)             # scenario -> short parameter text
    dt: dict[str, float] = field(default_factory=dict)                 # scenario -> sim.dt (s)
    configs: dict[str, dict] = field(default_factory=dict)             # controller -> resolved config
    xi: dict[str, dict] = field(default_factory=dict)          # run_dir -> robust_rates.xi_motion (laws' runs)
    run_facts: dict[str, dict] = field(default_factory=dict)   # run_dir -> Figs. 5-6 facts (laws' runs)
    onset_window: float = 5.0
    scenario_cfgs: dict[str, dict] = field(default_factory=dict)       # scenario -> resolved config

    @property
    def df(self) -> pd.DataFrame:
        return self.sweep.df

    def has(self, col: str) -> bool:
        """The column exists and has a value in at least one run that finished."""
        df = self.df
        return col in df and df.loc[df["status"].isin(["ok", "lost"]), col].notna().any()

    @property
    def scope(self) -> list[str]:
        """The scenarios the paper's claims speak about (no OUT_OF_SCOPE part)."""
        return [s for s in self.sweep.scenarios if s not in self.out_of_scope]

    def rows(self, controllers, scenarios=None) -> pd.DataFrame:
        """Runs of ``controllers`` (not failed) in ``scenarios``, by default every scenario in scope."""
        df = self.df
        sel = df["controller_label"].isin(controllers) & (df["status"] != "failed")
        sel &= df["scenario"].isin(self.scope if scenarios is None else scenarios)
        return df[sel]


def t_fail(df: pd.DataFrame) -> pd.Series:
    """When each run diverged or was lost (``t_diverge``; the older ``t_diverged``), inf otherwise."""
    t = pd.Series(math.inf, index=df.index, dtype="float64")
    for col in ("t_diverged", "t_diverge"):
        if col in df:
            v = pd.to_numeric(df[col], errors="coerce")
            t = t.where(~np.isfinite(v), v)
    bad = df["status"].isin(FAILED)
    return t.where(bad, math.inf)


def laws(configs: dict[str, dict]) -> dict[str, list[str]]:
    """Controllers by which of the paper's laws they run (from their resolved configs): "paper"
    (15)+(23)+(22), "deadzone" (15)+(23)+(31)-(33), "frozen" (15)+(23) with ξ̂ fixed, "ideal" (15)
    with the ideal inner loop mu = mu_c, "repair" (15) with a repair of (22)/(23) (an ``asmc_*`` loop, whatever
    its adaptation: it is not the paper's law)."""
    out = {"paper": [], "deadzone": [], "frozen": [], "ideal": [], "repair": []}
    for c, cfg in configs.items():
        ctrl = cfg.get("controller") or {}
        outer, inner = ctrl.get("outer") or {}, ctrl.get("inner") or {}
        if outer.get("kind") == "paper" and inner.get("kind") == "ideal":
            out["ideal"].append(c)
            continue
        if outer.get("kind") != "paper" or not is_asmc(inner.get("kind")):
            continue
        if inner.get("kind") != ASMC:
            out["repair"].append(c)
            continue
        key = {"plain": "paper", "deadzone": "deadzone", "frozen": "frozen"}.get(str(inner.get("adaptation")))
        if key:
            out[key].append(c)
    return out


def kinds(cfg: dict) -> list[str]:
    d = cfg.get("disturbance") or {}
    return [str(v.get("kind", k)) for k, v in d.items() if isinstance(v, dict)]


def is_disturbed(cfg: dict) -> bool:
    """Any disturbance part, a parameter mismatch, measurement noise or a torque limit."""
    d = cfg.get("disturbance")
    return bool(d) and any(isinstance(v, dict) for v in d.values())


def build(sweep: Sweep, controller_cfgs: dict[str, dict], scenario_cfgs: dict[str, dict],
          describe: dict[str, str]) -> Evidence:
    sweep.df["t_fail"] = t_fail(sweep.df)
    any_cfg = next(iter(scenario_cfgs.values()), {})
    sim = any_cfg.get("sim") or {}
    met = any_cfg.get("metrics") or {}

    def num(node, key, default):
        v = node.get(key, default)
        return float(v) if finite(v) else default

    return Evidence(
        sweep=sweep, laws=laws(controller_cfgs), configs=dict(controller_cfgs), scenario_cfgs=dict(scenario_cfgs),
        dt={s: num(cfg.get("sim") or {}, "dt", math.nan) for s, cfg in scenario_cfgs.items()},
        onset_window=num(met, "onset_window", 5.0),
        disturbed={s: is_disturbed(cfg) for s, cfg in scenario_cfgs.items()},
        out_of_scope={s: ", ".join(k for k in kinds(cfg) if k in OUT_OF_SCOPE) for s, cfg in scenario_cfgs.items()
                      if any(k in OUT_OF_SCOPE for k in kinds(cfg))},
        horizon={s: num(cfg.get("sim") or {}, "duration", math.nan) for s, cfg in scenario_cfgs.items()},
        t_transient=num(met, "t_transient", 5.0), tol_s=num(sim, "tol_s", 0.01),
        tol_pos=num(sim, "tol_pos", 0.02), tol_theta=num(sim, "tol_theta", 0.02),
        lost_pos=num(met, "lost_pos", 0.5), describe=describe)


# --------------------------------------------------------------------------- small summaries
def failures(rows: pd.DataFrame) -> dict:
    """Counts and times of the runs in ``rows`` that diverged or were lost."""
    st = rows["status"]
    out = {"n": len(rows), "ok": int((st == "ok").sum())}
    for s in FAILED:
        sel = rows[st == s]
        t = sel["t_fail"].to_numpy(dtype=float) if "t_fail" in sel else np.array([])
        t = t[np.isfinite(t)]
        out[s] = len(sel)
        out[f"{s}_t"] = (float(t.min()), float(np.median(t)), float(t.max())) if t.size else None
        out[f"{s}_scenarios"] = list(dict.fromkeys(sel["scenario"]))
    out["bad"] = out["diverged"] + out["lost"]
    return out


def fail_text(f: dict, of: bool = True) -> str:
    """'diverged in 27 of 30 runs at t = 24.7–36.6 s; lost in 3 of 30 runs from t = 0 s'; '' when none failed."""
    from .content import fmt

    parts = []
    for s in FAILED:
        if not f[s]:
            continue
        text = f"{s} in {f[s]} of {f['n']}" + (" runs" if of else "")
        t = f[f"{s}_t"]
        if t:
            word = "at" if s == "diverged" else "from"
            text += f" {word} t = {fmt(t[0], 3)} s" if t[0] == t[2] else f" {word} t = {fmt(t[0], 3)}–{fmt(t[2], 3)} s"
        parts.append(text)
    return "; ".join(parts)
