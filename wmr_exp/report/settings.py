"""The report's own settings: ``report.reference`` and ``report.claims``.

They are config keys (``conf/config.yaml``'s ``report:`` node, e.g. ``python -m wmr_exp -m ...
report.reference=classic_smc``) that change no run; the report reads them from what the sweep
wrote, its ``multirun.yaml`` (the config of the last command that ran the sweep), and
``python -m wmr_exp.report DIR --reference NAME --claims on`` overrides them.

* ``reference``: the controller at the centre of the report (its paired tests against every other
  controller lead). Default: ``paper`` when the sweep has it, else the sweep's first controller.
* ``claims``: the section that checks the paper's claims: ``auto`` (shown when the sweep has the
  paper's presets, ``paper`` or ``paper_deadzone``), ``on`` or ``off``.
* ``verdict_runs``: run the few extra runs the verdicts need (:mod:`.verdict_runs`) when they are
  missing; the main job's sweep file sets it.
"""

from __future__ import annotations

from dataclasses import dataclass

from .errors import ReportInputError

CLAIMS = ("auto", "on", "off")
PAPER = "paper"
PAPER_PRESETS = ("paper", "paper_deadzone")


@dataclass(frozen=True)
class Settings:
    reference: str | None = None   # as asked (None: the default)
    claims: str = "auto"
    verdict_runs: bool = False


def _node(cfg) -> dict:
    node = cfg.get("report") if isinstance(cfg, dict) else None
    return node if isinstance(node, dict) else {}


def from_multirun(cfg) -> Settings:
    """The ``report:`` node of a sweep's multirun.yaml (the command's overrides win over it)."""
    node = dict(_node(cfg))
    hydra = cfg.get("hydra", {}) if isinstance(cfg, dict) else {}
    task = ((hydra.get("overrides") or {}).get("task") or []) if isinstance(hydra, dict) else []
    for o in task if isinstance(task, list) else []:
        key, sep, value = str(o).lstrip("+~").partition("=")
        if sep and key in ("report.reference", "report.claims", "report.verdict_runs"):
            node[key.split(".")[1]] = value
    ref = node.get("reference")
    ref = None if ref in (None, "", "null", "None") else str(ref)
    claims = str(node.get("claims") if node.get("claims") is not None else "auto").lower()
    claims = {"true": "on", "false": "off"}.get(claims, claims)
    runs = str(node.get("verdict_runs", False)).lower() in ("true", "1", "yes", "on")
    return Settings(ref, claims, runs)


def merged(recorded: Settings, reference: str | None = None, claims: str | None = None) -> Settings:
    """``recorded`` with the values given on the report's command line."""
    return Settings(reference if reference is not None else recorded.reference,
                    claims if claims is not None else recorded.claims, recorded.verdict_runs)


def choose_reference(asked: str | None, controllers: list[str]) -> str:
    """The reference controller: the one asked for, else ``paper`` when present, else the first.

    Raises ReportInputError (one line: the key, the value, what is allowed) for a name that is not
    a controller of the sweep."""
    if asked is not None:
        if asked not in controllers:
            raise ReportInputError(f"report.reference = {asked}: not a controller of this sweep; allowed: "
                                   + ", ".join(controllers))
        return asked
    if PAPER in controllers:
        return PAPER
    return controllers[0] if controllers else PAPER


def check_claims(value: str) -> str:
    if value not in CLAIMS:
        raise ReportInputError(f"report.claims = {value}: allowed: {', '.join(CLAIMS)}")
    return value


def show_claims(value: str, controller_names: list[str]) -> bool:
    """Whether the claims section is shown: ``on``, or ``auto`` with a paper preset in the sweep."""
    if value == "on":
        return True
    if value == "off":
        return False
    return any(c in PAPER_PRESETS for c in controller_names)
