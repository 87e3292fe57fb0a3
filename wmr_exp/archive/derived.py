"""The archive's files that the packer derives from others, derived again here and compared byte
for byte: ``README.md``, ``commands.txt``, ``CITATION.cff`` and ``ro-crate-metadata.json``
(from ``archive.json``, ``code/version.json``, ``environment/`` and the snapshot's
``pyproject.toml``), the sweeps' commands (from their ``multirun.yaml``), the input files
(each named by its content hash and read by the runs that name it); ``environment/`` is the
packing machine's record, checked against ``pip-freeze.txt``; tuning records are named as not
verified (a study is not re-run)."""

from __future__ import annotations

import hashlib
from datetime import datetime
from pathlib import Path

from ..names import MULTIRUN, TUNING_DIR
from . import envinfo, meta
from .guard import Limits, Unsafe, read_inside, shown
from .index import RunView
from .ledger import Ledger
from .pack import CITATION, CRATE, INDEX, MANIFEST, README, command_of, commands_text

ENV, FREEZE = "environment/environment.json", "environment/pip-freeze.txt"


def _compare(ledger: Ledger, root: Path, name: str, make, how: str, why_other: str = "") -> None:
    """``name`` against ``make()`` (bytes); ``why_other``: why a difference may not be a forgery."""
    try:
        want = make()
        have = read_inside(root, name, 64 * 2**20)
    except Unsafe as exc:
        ledger.fail(name, str(exc))
        return
    except Exception as exc:  # noqa: BLE001 - a hostile index can break the generator anywhere
        ledger.fail(name, f"cannot be re-derived from {how} ({type(exc).__name__}: {shown(exc, 80)})")
        return
    if have == want:
        ledger.ok(name, f"re-derived from {how}: identical")
    elif why_other:
        ledger.skip(name, f"differs from what {how} give here, {why_other}")
    else:
        ledger.fail(name, f"differs from what {how} give (edited after packing?)")


def _code(version: dict) -> dict:
    return {k: version.get(k) for k in ("package_version", "git_commit", "git_dirty", "code_hash", "packages")}


def check_derived(root: Path, doc: dict, version: dict, env: dict, src: dict[str, bytes], sizes: dict[str, int],
                  limits: Limits, ledger: Ledger) -> None:
    """README.md, commands.txt, CITATION.cff and ro-crate-metadata.json against the packer's
    own generators fed with the archive's (checked) index, version and environment."""
    code = _code(version)
    sweeps, runs = doc.get("sweeps", []), doc.get("runs", [])
    _compare(ledger, root, README, lambda: meta.readme({**doc, "code": code, "n_runs": len(runs)}).encode(),
             f"{INDEX} and code/version.json")
    _compare(ledger, root, "commands.txt", lambda: commands_text(sweeps, runs, code).encode(), INDEX)
    pyproject = src.get("pyproject.toml", b"").decode("utf-8", "replace")
    _compare(ledger, root, CITATION, lambda: meta.citation_cff(
        code["package_version"], code["git_commit"], datetime.fromisoformat(str(doc.get("created"))).date().isoformat(),
        pyproject, runs=runs, packages=code["packages"]).encode(),
        f"{INDEX}, code/version.json and the snapshot's pyproject.toml")
    crate_sizes = {n: s for n, s in sizes.items() if n not in (CRATE, MANIFEST)}
    crate_sizes[MANIFEST] = None
    then = (env.get("packages") or {}).get("rocrate") if isinstance(env.get("packages"), dict) else None
    now = envinfo.environment()["packages"].get("rocrate")
    _compare(ledger, root, CRATE, lambda: meta.crate_json(crate_sizes, runs, sweeps, code, env, str(doc.get("created")),
                                                          doc.get("options")),
             f"{INDEX}, code/version.json and {ENV}",
             "" if then == now else f"made with rocrate {shown(then, 20)}, here {now}: verify with that version")
    for s in sweeps if isinstance(sweeps, list) else []:
        if not isinstance(s, dict) or not isinstance(s.get("name"), str):
            continue
        name = f"sweeps/{s['name']}/{MULTIRUN}"
        try:
            command = command_of(limits.yaml(root, name, limits.max_text))
        except Unsafe as exc:
            ledger.fail(name, str(exc))
            continue
        if command != s.get("command"):
            ledger.fail(INDEX, f"sweeps {shown(s['name'], 40)}: command {shown(s.get('command'), 60)} is not its "
                               f"{MULTIRUN}'s {shown(command, 60)}")
        ledger.record(name, "Hydra's record of how the sweep was launched (its command is checked against "
                            f"{INDEX}, its run overrides against each run's)")
        for f in sorted(ledger.files):
            if f.startswith(f"sweeps/{s['name']}/{TUNING_DIR}/"):
                ledger.skip(f, "a tuning study's record: studies are not re-run (re-tune with python -m wmr_exp "
                               "+tune=NAME to check it)")


def check_environment(root: Path, env: dict, limits: Limits, ledger: Ledger) -> None:
    """environment.json's package versions against pip-freeze.txt; both are then records."""
    try:
        frozen = limits.text(root, FREEZE)
    except Unsafe as exc:
        ledger.fail(FREEZE, str(exc))
        frozen = ""
    pins = {}
    for line in frozen.splitlines():
        name, sep, version = line.partition("==")
        if sep:
            pins[name.strip().lower().replace("_", "-")] = version.strip()
    packages = env.get("packages") if isinstance(env.get("packages"), dict) else {}
    for name, version in packages.items():
        pinned = pins.get(str(name).lower().replace("_", "-"))
        if pinned is not None and version not in (pinned, "absent"):
            ledger.fail(ENV, f"states {shown(name, 30)} {shown(version, 20)}, {FREEZE} {shown(pinned, 20)}")
    what = "the packing machine's environment (shown above as the differences with this one)"
    ledger.record(ENV, what)
    ledger.record(FREEZE, what)


def check_inputs(runs_index: list[dict], views: dict[str, RunView], root: Path, ledger: Ledger) -> None:
    """Each file in inputs/ is named by the start of its SHA-256 and read by the runs naming it."""
    users: dict[str, int] = {}
    for r in runs_index:
        for rel in r.get("inputs", {}).values():
            users[rel] = users.get(rel, 0) + 1
    for name in sorted(f for f in ledger.files if f.startswith("inputs/")):
        parts = name.split("/")
        try:
            data = read_inside(root, name, 64 * 2**20)
        except Unsafe as exc:
            ledger.fail(name, str(exc))
            continue
        if len(parts) != 3 or hashlib.sha256(data).hexdigest()[:16] != parts[1]:
            ledger.fail(name, "not named inputs/SHA256[:16]/NAME after its content")
        elif not users.get(name):
            ledger.fail(name, "no run reads it")
        else:
            ledger.ok(name, f"its content hash is its name; read by the re-runs of {users[name]} runs")
