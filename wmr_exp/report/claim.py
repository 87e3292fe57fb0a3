"""A claim of the paper and its verdicts (:mod:`.claims`, :mod:`.claims_xi`): the record and the
phrases every claim's text shares."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import pandas as pd

from .evidence import Evidence

REPRODUCED, NOT_REPRODUCED, NOT_TESTED = "reproduced", "not reproduced", "not tested here"


@dataclass
class Verdict:
    verdict: str = NOT_TESTED
    number: str = ""
    runs: str = ""

    @property
    def css(self) -> str:
        return {REPRODUCED: "yes", NOT_REPRODUCED: "no"}.get(self.verdict, "untested")


@dataclass
class Claim:
    key: str
    source: str       # "Theorem 1", "Fig. 8"
    statement: str    # the paper's claim, in short
    test: str         # what is measured here, and the criterion
    verdict: str      # under the sweep's conditions
    number: str       # the number that decides it
    runs: str = ""    # which runs
    setup: Verdict | None = None   # on the paper's own setup (its 20 s, q(0), disturbance), when run
    causes: list = field(default_factory=list)   # why it fails, from the ablations in the data
    part: str = ""                 # the part of the system it is decided on

    @property
    def css(self) -> str:
        return {REPRODUCED: "yes", NOT_REPRODUCED: "no"}.get(self.verdict, "untested")


def fmt3(x, d=3):
    from .content import fmt

    return fmt(x, d)


def runs_text(rows: pd.DataFrame, ev: Evidence | None = None) -> str:
    ctrls = list(dict.fromkeys(rows["controller_label"]))
    n_s = rows["scenario"].nunique()
    out = f"{', '.join(ctrls)}: {len(rows)} run(s), {n_s} scenario(s)"
    if ev is not None and ev.out_of_scope:
        out += f"; {len(ev.out_of_scope)} with torque saturation left out"
    return out


def no_law(ev: Evidence, law: str) -> str:
    what = {"paper": "the paper's law (15) + (23) with adaptation (22)",
            "deadzone": "(15) + (23) with the dead-zone adaptation (31)–(33)"}[law]
    return f"no controller in this sweep runs {what}"


def missing(col: str) -> str:
    return f"this sweep's metrics.parquet has no {col} (SPEC §6.1)"


def unit_of(col: str) -> str:
    from .figures import metric_units

    return metric_units().get(col, "")


def horizon_text(ev: Evidence, rows: pd.DataFrame) -> str:
    hs = sorted({ev.horizon.get(s, math.nan) for s in rows["scenario"].unique()})
    hs = [h for h in hs if math.isfinite(h)]
    return " / ".join(f"{fmt3(h)} s" for h in hs) if hs else "?"
