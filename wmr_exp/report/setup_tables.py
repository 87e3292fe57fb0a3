"""The setup tables: every scenario parameter and every controller gain of the sweep, as the
runs' resolved configs state them, with units, drawn ranges and where each gain came from.

One config is read per scenario and per controller (the first readable one), so the cost
does not grow with the number of seeds; the drawn values come from ``metrics.parquet``'s
``drawn_*`` columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .evidence import ASMC, REPAIRS, is_asmc
from .load import Sweep, run_config

#: Config nodes that say what a scenario is (the rest: the controller, and how to run and write).
SCENARIO_NODES = ("trajectory", "disturbance", "scenario", "plant", "sim", "metrics")
SKIP_NODES = ("controller", "output", "sweep", "cache", "hydra", "seed")

#: Units of config leaves by their last key (presentation only; the config files say the same in comments).
UNITS = {
    "F": "N", "T": "N·m", "A": "N, N·m", "w": "rad/s", "phase": "rad", "t0": "s", "t_start": "s",
    "dm": "kg", "dI": "kg·m²", "std_F": "N", "std_T": "N·m", "cutoff_hz": "Hz", "viscous": "N·s/m",
    "coulomb": "N", "viscous_w": "N·m·s", "coulomb_w": "N·m", "std_pos": "m", "std_theta": "rad",
    "std_v": "m/s", "std_w": "rad/s", "tau_max": "N·m", "m": "kg", "I": "kg·m²", "b": "m", "r": "m",
    "q0": "m, m, rad", "mu0": "m/s, rad/s", "v_r": "m/s", "omega_r": "rad/s", "x0": "m", "y0": "m",
    "theta0": "rad", "dt": "s", "duration": "s", "divergence_limit": "", "tol_pos": "m", "tol_theta": "rad",
    "tol_s": "", "ic_pos": "m", "ic_heading": "rad", "offset_x": "m", "offset_y": "m", "tau_authority": "N·m",
    "t_transient": "s", "onset_window": "s", "hf_cutoff_hz": "Hz", "lost_pos": "m",
    # gains
    "k1": "1/s", "k2": "rad/s", "k_x": "1/s", "k_y": "1/m²", "k_theta": "1/m", "k_p": "1/s", "lam": "1/s",
    "k": "m/s², rad/s²", "phi": "", "beta1": "", "beta2": "", "sigma1": "", "sigma2": "", "eps1": "", "eps2": "",
    "eta1": "", "eta2": "", "iota": "", "xi_init": "",
    "sigma_a": "1/s", "sigma_e": "", "xi_max": "", "phi_b": "m/s, rad/s",   # the repairs' (asmc_*)
}
SYMBOLS = {"beta1": "β1", "beta2": "β2", "sigma1": "σ1", "sigma2": "σ2", "eps1": "ε1", "eps2": "ε2",
           "eta1": "η1", "eta2": "η2", "iota": "ι", "xi_init": "ξ̂(0)", "sigma_a": "σₐ", "sigma_e": "σₑ",
           "xi_max": "ξ_max", "phi_b": "φ_b", "lam": "λ", "k": "K", "phi": "φ",
           "k_x": "K_x", "k_y": "K_y", "k_theta": "K_θ", "k_p": "K_p", "tau_max": "τ_max", "omega_r": "ω_r",
           "theta0": "θ_r(0)", "q0": "q(0)", "mu0": "μ(0)", "dm": "Δm", "dI": "ΔI", "std_v": "σ_v",
           "std_w": "σ_ω", "std_pos": "σ_pos", "std_theta": "σ_θ"}
PAPER_GAIN = "paper §5"
#: Where each gain's default value comes from, by (loop kind, key).
GAIN_SOURCES = {
    **{("paper", k): PAPER_GAIN for k in ("k1", "k2")},
    **{("asmc", k): PAPER_GAIN for k in ("beta1", "beta2", "sigma1", "sigma2", "eps1", "eps2", "eta1", "eta2")},
    ("asmc", "adaptation"): "the ablation: plain (22), dead zone (31)–(33), or frozen",
    ("asmc", "iota"): "SPEC default (the paper: “a small positive constant”)",
    ("asmc", "xi_init"): "SPEC §1 (the paper gives none)",
    **{("kanayama", k): "SPEC §4 default (the paper gives none)" for k in ("k_x", "k_y", "k_theta")},
    ("velocity", "k_p"): "SPEC §4 default (the paper gives none)",
    ("smc", "lam"): "SPEC §4 default (the paper gives none)",
    ("smc", "k"): "SPEC §4 default (the paper gives none)",
    ("smc", "phi"): "SPEC §4: 0, no boundary layer, unless a preset sets one",
}
LOOP_NAMES = {"paper": "(15)", "kanayama": "Kanayama [14]", "asmc": "ASMC (18)–(23)", "smc": "classic SMC",
              "velocity": "velocity loop", "ideal": "ideal (μ = μ_c)",
              **{k: f"ASMC (18)–(23), {v}" for k, v in REPAIRS.items()}}
REPAIR_SOURCE = "the repair's default, chosen from its ladder (its loop's docstring)"


def gain_source(src: dict, kind: str, key: str, otherwise: str) -> str:
    """Where the default of ``key`` of a loop of ``kind`` comes from (``src``; else ``otherwise``): a repair of
    ASMC takes the paper's gains of (18)–(23) and adds its own parameter."""
    if (kind, key) in src:
        return src[(kind, key)]
    if is_asmc(kind) and kind != ASMC:
        return src.get((ASMC, key), REPAIR_SOURCE)
    return otherwise


def flatten(node, prefix: str = "") -> list[tuple[str, object]]:
    """``[(dotted.key, leaf), ...]`` of a nested mapping; lists stay leaves."""
    out = []
    if isinstance(node, dict):
        for k, v in node.items():
            out += flatten(v, f"{prefix}{k}.")
        return out
    return [(prefix[:-1], node)]


def value_text(v) -> str:
    from .content import fmt, frac

    if isinstance(v, bool) or v is None:
        return str(v).lower() if isinstance(v, bool) else "null"
    if isinstance(v, (int, float)):
        return frac(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, (list, tuple)):
        if len(v) == 2 and all(isinstance(x, (int, float)) for x in v):
            return f"[{fmt(v[0])}, {fmt(v[1])}]"
        return "(" + ", ".join(value_text(x) for x in v) + ")"
    return str(v)


def param_text(key: str, v, unit: str | None = None) -> str:
    """``F = 2 N``; a range ``F ∈ [4, 16] N``; with the paper's symbol where it has one; ``unit``
    (e.g. as a loop's dataclass declares it) instead of the one known by the key."""
    leaf = key.split(".")[-1]
    sym = SYMBOLS.get(leaf)
    unit = UNITS.get(leaf, "") if unit is None else unit
    name = f"{leaf} ({sym})" if sym else leaf
    return f"{name} = {value_text(v)}" + (f" {unit}" if unit else "")


# --------------------------------------------------------------------------- scenarios
@dataclass
class ScenarioRow:
    name: str
    groups: list[dict]                 # [{"node": "disturbance.step", "params": ["F ∈ [4, 16] N, drawn …", ...]}]
    drawn: list[str] = field(default_factory=list)       # "step_F: 4.3 – 15.2"
    authority: str = ""                # the applied disturbance's peak as a share of the control authority
    short: str = ""                    # a few words for the findings: "tau_max 1.5–4 N·m (drawn)"


def scenario_configs(sweep: Sweep) -> dict[str, dict]:
    """One resolved config per scenario (its first run with a readable one)."""
    out = {}
    df = sweep.df
    for name, g in df.groupby("scenario", sort=False):
        for rd in list(g["run_dir"])[:3]:
            cfg = run_config(sweep.root, rd)
            if cfg:
                out[name] = cfg
                break
    return out


def _scenario_leaves(cfg: dict) -> dict[str, object]:
    leaves = {}
    for node in SCENARIO_NODES:
        if node in cfg:
            for k, v in flatten(cfg[node], f"{node}."):
                leaves[k] = v
    return leaves


def _range(values: np.ndarray) -> str:
    from .content import fmt

    v = values[np.isfinite(values)]
    if not v.size:
        return "n/a"
    lo, hi = float(v.min()), float(v.max())
    return fmt(lo, 3) if lo == hi else f"{fmt(lo, 3)} – {fmt(hi, 3)}"


def _part_params(node: str, part: dict, randomize: bool, drawn: dict[str, str]) -> tuple[list[str], list[str]]:
    """The texts of one disturbance part's parameters, and a short form for the findings."""
    ranges = part.get("ranges") if isinstance(part.get("ranges"), dict) else {}
    texts, short = [], []
    name = node.split(".")[-1]
    for k, v in part.items():
        if k in ("kind", "ranges"):
            continue
        unit = UNITS.get(k, "")
        u = f" {unit}" if unit else ""
        if k in ranges and randomize:
            texts.append(param_text(k, ranges[k]).replace(" = ", " ∈ ", 1) + f", drawn (preset {k} = "
                                                                             f"{value_text(v)}{u} not used)")
            seen = drawn.get(f"{name}_{k}")
            short.insert(sum(1 for x in short if " = " not in x), f"{k} {seen}{u}" if seen else
                         f"{k} ∈ {value_text(ranges[k])}{u}")   # drawn ones first
        else:
            texts.append(param_text(k, v))
            if k in ranges:
                texts.append(param_text(k, ranges[k]).replace(" = ", " ∈ ", 1) + " (its range when drawn; "
                                                                               "scenario.randomize is off)")
            short.append(f"{k} = {value_text(v)}{u}")
    return texts, short


def scenario_table(sweep: Sweep, configs: dict[str, dict]) -> dict:
    """Parameters common to every scenario (once) and, per scenario, those that differ; the
    disturbance parts in full, with the drawn ranges and the observed draws."""
    leaves = {s: _scenario_leaves(configs[s]) for s in sweep.scenarios if s in configs}
    keys = list(dict.fromkeys(k for lv in leaves.values() for k in lv if not k.startswith("disturbance.")))
    common = [k for k in keys if all(k in lv for lv in leaves.values())
              and len({repr(lv[k]) for lv in leaves.values()}) == 1]
    df = sweep.df
    drawn_cols = [c for c in df.columns if c.startswith("drawn_")]
    by = {s: g for s, g in df.groupby("scenario", sort=False)}
    rows = []
    for s in sweep.scenarios:
        cfg = configs.get(s, {})
        lv = leaves.get(s, {})
        g = by.get(s)
        drawn = {}
        if g is not None:
            for c in drawn_cols:
                vals = pd.to_numeric(g[c], errors="coerce").to_numpy(dtype=float)
                if np.isfinite(vals).any():
                    drawn[c[len("drawn_"):]] = _range(vals)
        randomize = bool((cfg.get("scenario") or {}).get("randomize", False))
        groups, short = [], []
        for name, part in (cfg.get("disturbance") or {}).items():
            if isinstance(part, dict):
                texts, sh = _part_params(f"disturbance.{name}", part, randomize, drawn)
                groups.append({"node": f"disturbance.{name}", "params": texts})
                short += sh
        other: dict[str, list[str]] = {}
        for k, v in lv.items():
            if k in common or k.startswith("disturbance."):
                continue
            node, _, leaf = k.rpartition(".")
            other.setdefault(node, []).append(param_text(leaf, v))
        groups += [{"node": n, "params": p} for n, p in other.items()]
        text = ", ".join(short[:3]) + (", …" if len(short) > 3 else "")
        scale = (cfg.get("scenario") or {}).get("scale", 1.0)
        if isinstance(scale, (int, float)) and scale != 1 and short:   # the stress ladder's rung
            text += f"; magnitudes × {value_text(float(scale))}" + (", tau_max ÷ it" if any(
                g["node"].endswith(".saturation") for g in groups) else "")
        row = ScenarioRow(s, groups, drawn=[f"{k}: {v}" for k, v in drawn.items()], short=text)
        if g is not None and "dist_frac" in g:
            v = pd.to_numeric(g.loc[g["status"].isin(["ok", "lost"]), "dist_frac"], errors="coerce").dropna()
            v = v[v > 0]
            if len(v):
                row.authority = (f"{100 * v.min():.3g} %" if v.min() == v.max()
                                 else f"{100 * v.min():.3g}–{100 * v.max():.3g} %")
        rows.append(row)
    common_rows = []
    for k in common:
        v = next(iter(leaves.values()))[k]
        node, _, leaf = k.rpartition(".")
        common_rows.append({"node": node, "text": param_text(leaf, v)})
    return {"common": _group_common(common_rows), "rows": rows,
            "missing": [s for s in sweep.scenarios if s not in configs]}


def _group_common(rows: list[dict]) -> list[dict]:
    out: dict[str, list[str]] = {}
    for r in rows:
        out.setdefault(r["node"], []).append(r["text"])
    return [{"node": k, "params": v} for k, v in out.items()]


# --------------------------------------------------------------------------- controllers
def _surface(inner: dict) -> str | None:
    from .content import frac

    kind = inner.get("kind")
    if is_asmc(kind):
        return ("surface (18): β1={}, β2={}, ε1={}, ε2={}".format(
            *(frac(float(inner.get(k, math.nan))) for k in ("beta1", "beta2", "eps1", "eps2"))))
    if kind in ("smc", "super_twisting"):   # the super-twisting law runs on classic SMC's linear surface
        return f"linear surface s = μ_e + λ∫μ_e, λ={frac(float(inner.get('lam', math.nan)))}"
    return None


def surfaces(configs: dict[str, dict]) -> dict[str, str | None]:
    """controller -> a label of its sliding surface (the same label = the same surface), None without one."""
    return {c: _surface((cfg.get("controller") or {}).get("inner") or {}) for c, cfg in configs.items()}


def loop_records(sweep: Sweep) -> dict[str, dict]:
    """controller -> what its loops declare (the ``wmr_exp.loops`` record of its first run's series
    that has one, :func:`wmr_exp.experiment.io.run_files.read_loop_outputs`; ``{}`` when none)."""
    from ..experiment.io.run_files import LOOPS_KEY, parse_loop_outputs
    from ..names import TIMESERIES
    from ..untrusted import Unsafe, read_parquet_kv

    out = {}
    for c, g in sweep.df.groupby("controller_label", sort=False):
        for rd in list(g["run_dir"])[:3]:
            name = f"{rd}/{TIMESERIES}"
            try:
                out[str(c)] = parse_loop_outputs(read_parquet_kv(name, LOOPS_KEY, root=sweep.root), name)
                break
            except (Unsafe, ValueError, OSError):
                continue
    return out


def _source(kind: str, key: str, value, decl: dict | None, src: dict, module: str) -> str:
    """Where a gain's value comes from when no sweep, study or command line set it: the loop's
    default (its dataclass; the paper or SPEC for a built-in loop's, ``src``) or its preset file."""
    if decl is None:
        return gain_source(src, kind, key, "the preset's config; no source recorded")
    if value == decl["default"]:
        return gain_source(src, kind, key, f"the default in {module or kind}")
    return "its preset file"


def controller_table(sweep: Sweep, configs: dict[str, dict], sources: dict | None = None,
                     per_controller: dict | None = None, records: dict | None = None) -> list[dict]:
    """Per controller and loop: every gain with its value, unit, allowed values and source.

    The unit and allowed values are those the loop's parameter dataclass declares (``records``:
    :func:`loop_records`); the source is, first that applies, the sweep (a swept key), a tuning
    study (``per_controller``, by controller label and (loop, key)), the command line (an override
    of one value in the whole sweep), then the loop's default (``sources`` add or replace the
    built-in loops' by (loop kind, key)) or its preset file. ``kind`` and ``module`` name the loop
    and are not gains.
    """
    src = {**GAIN_SOURCES, **(sources or {})}
    swept = {k.split(".")[-1]: k for k in sweep.override_keys if k.startswith("controller.")
             and k not in sweep.fixed}
    rows = []
    for c in sweep.controllers:
        cfg = (configs.get(c) or {}).get("controller") or {}
        rec = (records or {}).get(c) or {}
        loops = []
        for loop in ("outer", "inner"):
            node = cfg.get(loop) or {}
            kind = str(node.get("kind", "?"))
            module = str(node.get("module") or (rec.get(loop) or {}).get("module") or "")
            decl = {d["name"]: d for d in (rec.get(loop) or {}).get("params", [])}
            params = []
            for k, v in node.items():
                if k in ("kind", "module"):
                    continue
                d = decl.get(k) if decl else None
                where = _source(kind, k, v, d, src, module)
                where = (per_controller or {}).get(c, {}).get((loop, k), where)
                key = f"controller.{loop}.{k}"
                if key in sweep.fixed:
                    where = f"command line ({key}={sweep.fixed[key]})"
                if k in swept:
                    where = f"swept ({swept[k]})"
                params.append({"text": param_text(k, v, (d or {}).get("unit") or None), "source": where,
                               "allowed": (d or {}).get("allowed", "")})
            name = LOOP_NAMES.get(kind, kind) + (f" ({module})" if kind not in LOOP_NAMES and module else "")
            loops.append({"loop": loop, "kind": kind, "name": name, "params": params})
        rows.append({"controller": c, "loops": loops, "missing": c not in configs})
    return rows
