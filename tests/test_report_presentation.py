"""The presentation faults of issue 21, point 8, each on a case whose answer is known."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from wmr_exp.core.metrics import METRIC_NAMES
from wmr_exp.report import content as CT
from wmr_exp.report import headline as H
from wmr_exp.report import levels as L
from wmr_exp.report import notes as N
from wmr_exp.report import stats as S
from wmr_exp.report.evidence import build
from wmr_exp.report.load import Sweep
from wmr_exp.report.setup_tables import surfaces


def _frame(values: dict) -> pd.DataFrame:
    rows = []
    for c, vals in values.items():
        for seed, v in enumerate(vals):
            row = {m: 1.0 + seed for m in METRIC_NAMES}
            row.update(iae_pos_post=v, status="ok" if np.isfinite(v) else "diverged", seed=seed, controller_label=c,
                       scenario="s", stochastic=True)
            rows.append(row)
    return pd.DataFrame(rows)


def test_no_star_from_runs_that_mostly_failed_and_a_star_names_its_n():
    # paper_deadzone has the lowest mean, but over 3 surviving runs of 14: no star; the star goes to the
    # lowest mean that covers a majority of the seeds, and says over how many
    dz = [0.01, 0.02, 0.03] + [np.inf] * 11
    st = S.scenario_stats(_frame({"paper_deadzone": dz, "classic_smc": list(np.linspace(0.5, 0.6, 14)),
                                  "paper": list(np.linspace(0.7, 0.9, 14))}), "s",
                          ["paper", "paper_deadzone", "classic_smc"])
    assert st.star_min == 8
    assert st.table["paper_deadzone"]["iae_pos_post"].mean < st.table["classic_smc"]["iae_pos_post"].mean
    assert not st.table["paper_deadzone"]["iae_pos_post"].best and st.table["classic_smc"]["iae_pos_post"].best
    cell = CT._cell(st.table["classic_smc"]["iae_pos_post"])
    assert cell["best"] and "n = 14" in cell["ci"]


def test_the_headline_caption_names_every_winner():
    table = {"rows": [{"cells": [{"controller": c, "best": c == w} for c in ("a", "b", "c", "d")]}
                      for w in ("a", "a", "b", "c", "d")]}
    assert H.what_to_see(table) == ("Lowest mean among the controllers that never failed there (bold): a in 2, b in 1, "
                                    "c in 1, d in 1 of 5 scenarios.")


def test_super_twisting_has_classic_smcs_sliding_surface():
    cfg = {"classic_smc": {"controller": {"inner": {"kind": "smc", "lam": 5.0}}},
           "super_twisting": {"controller": {"inner": {"kind": "super_twisting", "lam": 5.0}}},
           "kanayama_only": {"controller": {"inner": {"kind": "velocity"}}}}
    s = surfaces(cfg)
    assert s["super_twisting"] == s["classic_smc"] is not None and s["kanayama_only"] is None


def test_a_stress_level_in_physical_units():
    # param_mismatch at 16x: the runs recorded a true wheel radius of 0.40 r (1 - 0.0375 * 16)
    cfg = {"scenario": {"scale": 16.0}, "disturbance": {"param_mismatch": {"kind": "param_mismatch"}}}
    rows = pd.DataFrame({"drawn_param_mismatch_r_scale": [0.401123], "drawn_param_mismatch_m_scale": [0.713],
                         "drawn_param_mismatch_I_scale": [1.83]})
    assert L.level_text(cfg, rows) == "true m × 0.713, I × 1.83, r × 0.401"
    sat = {"scenario": {"scale": 4.0}, "disturbance": {"saturation": {"kind": "saturation", "tau_max": 2.0}}}
    assert L.level_text(sat, pd.DataFrame()) == "tau_max = 0.5 N·m"   # a limit is divided by the scale
    sin = {"scenario": {"scale": 8.0}, "disturbance": {"sinusoidal": {"kind": "sinusoidal", "A": 1.0, "w": 1.0}}}
    assert L.level_text(sin, pd.DataFrame()) == "A = 8 N, N·m"        # the frequency is not a magnitude


def test_a_combined_scenarios_authority_share_is_the_combinations():
    scen = {"step": {"disturbance": {"step": {"kind": "step"}}, "sim": {"duration": 20.0}},
            "combo": {"disturbance": {"step": {"kind": "step"}, "random": {"kind": "random"}}, "sim": {"duration": 20.0}}}
    df = pd.DataFrame({"controller_label": ["p", "p"], "scenario": ["step", "combo"], "status": ["ok", "ok"],
                       "seed": [0, 0], "run_dir": ["a", "b"], "dist_frac": [0.10, 0.50], "t_diverge": [math.inf] * 2})
    sw = Sweep(root=Path("."), name="t", df=df, override_keys=["scenario"], scenario_keys=["scenario"], fixed={},
               controllers=["p"], scenarios=["step", "combo"], seeds=[0])
    ev = build(sw, {"p": {}}, scen, {})
    text = next(t for t in N.left_open(ev, {"p": {}}, scen) if t.startswith("The paper shows its disturbance"))
    assert "step: a step of force F and torque T at t0, peak 10 % of the control authority" in text
    assert "combo: step + random applied together, peak 50 % of the control authority (the share of the combination)" \
        in text
    assert "random: band-limited Gaussian force and torque (std_F, std_T, Butterworth low-pass at cutoff_hz), seeded;" \
        in text   # no share of its own: it only comes in the combination
