"""An archive's manifest, its index (``archive.json``) and its run folders, read once and bounded.

:func:`check_files` compares every file with ``MANIFEST.sha256``; :func:`read_index` checks
``archive.json`` field by field (every path must be what the packer writes, and safe);
:func:`read_runs` reads each run's small files (metrics, provenance, overrides, config) through
the verifier's :class:`~.guard.Limits`; :func:`check_index` re-derives what ``archive.json``
says about the sweeps and runs from those files and compares.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..names import CONFIG, HYDRA_DIR, METRICS, PROVENANCE
from .guard import Limits, Unsafe, check_rel, inside, load_json, shown
from .ledger import Ledger
from .pack import FORMAT, INDEX, MANIFEST, controller_of, sha256_file
from .unpack import parse_manifest

HYDRA_CONFIG = f"{HYDRA_DIR}/config.yaml"
OVERRIDES = f"{HYDRA_DIR}/overrides.yaml"


def walk_files(root: Path) -> tuple[dict[str, Path], dict[str, str]]:
    """Regular files below ``root`` (relative POSIX path -> path), and what else is there
    (symbolic links, devices, FIFOs: not followed, not read)."""
    files, odd = {}, {}
    for folder, dirs, names in os.walk(root):
        base = Path(folder)
        for d in list(dirs):
            if (base / d).is_symlink():
                odd[(base / d).relative_to(root).as_posix()] = "a symbolic link (not followed)"
                dirs.remove(d)
        for name in names:
            p = base / name
            rel = p.relative_to(root).as_posix()
            if p.is_symlink():
                odd[rel] = "a symbolic link (not followed)"
            elif p.is_file():
                files[rel] = p
            else:
                odd[rel] = "not a regular file"
    return files, odd


def check_files(root: Path, unpacked=None, limits: Limits = Limits()) -> tuple[dict[str, str], dict[str, str]]:
    """({archive path: problem} for every file that does not match MANIFEST.sha256, the manifest's
    lines name -> digest). ``unpacked``: what :func:`.unpack.unpack` wrote (digests computed on
    the way); for a folder the files are hashed here (symbolic links are reported, not followed)."""
    if unpacked is not None:
        bad = dict(unpacked.bad)
        digests = unpacked.digests
        listed, problems = unpacked.listed, unpacked.manifest_problems
    else:
        files, bad = walk_files(root)
        if MANIFEST not in files:
            bad[MANIFEST] = "missing: nothing can be checked"
            return bad, {}
        try:
            listed, problems = parse_manifest(limits.text(root, MANIFEST))
        except Unsafe as exc:
            bad[MANIFEST] = str(exc)
            return bad, {}
        digests = {rel: sha256_file(p) for rel, p in files.items() if rel in listed}
        digests.update({rel: "" for rel in files if rel not in listed})
    bad.update(problems)
    for name, digest in sorted(listed.items()):
        if name in bad:
            continue
        if name not in digests:
            bad[name] = "missing"
        elif digests[name] != digest:
            bad[name] = "checksum mismatch (SHA-256 differs from MANIFEST.sha256)"
    for name in sorted(set(digests) - set(listed) - {MANIFEST}):
        bad.setdefault(name, "not in MANIFEST.sha256 (an added file)")
    return bad, listed


def read_index(root: Path, limits: Limits) -> tuple[dict, dict, list[str]]:
    """archive.json, checked field by field: (normalised index, the document as read, problems).
    Every path in it must be what the packer writes (``sweeps/NAME``, ``sweeps/NAME/RUN``,
    ``inputs/...``) and safe."""
    empty = {"created": "?", "options": {}, "zlib": "", "sweeps": [], "runs": []}
    doc, why = load_json(root, INDEX, limits)
    if doc is None:
        return empty, {}, [f"{INDEX}: {why}"]
    if not isinstance(doc, dict):
        return empty, {}, [f"{INDEX}: not a JSON object"]
    problems = []
    for key, kind in (("options", dict), ("zip", dict), ("sizes", dict), ("sweeps", list), ("runs", list)):
        if key in doc and not isinstance(doc[key], kind):
            problems.append(f"{INDEX}: {key} is not {'an object' if kind is dict else 'a list'}")
    index = dict(empty)
    index["created"] = shown(doc.get("created", "?"), 40)
    index["options"] = {shown(k, 30): shown(v, 30) for k, v in doc["options"].items()} \
        if isinstance(doc.get("options"), dict) else {}
    index["tolerances"] = doc.get("tolerances")
    zip_info = doc.get("zip")
    index["zlib"] = str(zip_info.get("zlib", "")) if isinstance(zip_info, dict) else ""
    sweeps = doc.get("sweeps", [])
    names = set()
    for i, s in enumerate(sweeps if isinstance(sweeps, list) else []):
        try:
            if not isinstance(s, dict) or not isinstance(s.get("name"), str):
                raise Unsafe("not an object with a name")
            path = check_rel(f"sweeps/{s['name']}")
            if s.get("path") != path or "/" in s["name"] or s["name"] in names:
                raise Unsafe(f"path must be sweeps/NAME, once per sweep (is {shown(repr(s.get('path')), 60)})")
        except Unsafe as exc:
            problems.append(f"{INDEX}: sweeps[{i}]: {exc}")
            continue
        names.add(s["name"])
        index["sweeps"].append({"name": s["name"], "path": path, "source": str(s.get("source", ""))})
    runs = doc.get("runs", [])
    for i, r in enumerate(runs if isinstance(runs, list) else []):
        try:
            if not isinstance(r, dict) or not all(isinstance(r.get(k), str) for k in ("sweep", "run_dir", "path")):
                raise Unsafe("not an object with the strings sweep, run_dir and path")
            if r["sweep"] not in names:
                raise Unsafe(f"sweep {shown(repr(r['sweep']), 40)} is not one of the archive's sweeps")
            path = check_rel(f"sweeps/{r['sweep']}/{check_rel(r['run_dir'])}")
            if r["path"] != path:
                raise Unsafe(f"path must be sweeps/SWEEP/RUN_DIR (is {shown(repr(r['path']), 60)})")
            inputs = r.get("inputs", {})
            if not isinstance(inputs, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                       for k, v in inputs.items()):
                raise Unsafe("inputs is not a mapping of strings")
            for v in inputs.values():
                if not check_rel(v).startswith("inputs/"):
                    raise Unsafe(f"an input outside inputs/: {shown(repr(v), 60)}")
        except Unsafe as exc:
            problems.append(f"{INDEX}: runs[{i}]: {exc}")
            continue
        index["runs"].append({"sweep": r["sweep"], "run_dir": r["run_dir"], "path": path, "inputs": inputs,
                              "code_hash": str(r.get("code_hash", ""))})
    if len({r["path"] for r in index["runs"]}) != len(index["runs"]):
        problems.append(f"{INDEX}: a run is listed twice")
    return index, doc, problems


@dataclass
class RunView:
    """One archived run's small files as read (None where unreadable; ``why`` says why)."""

    path: str
    sweep: str
    run_dir: str
    rec: dict | None = None
    prov: dict | None = None
    overrides: list | None = None
    cfg: dict | None = None
    cfg_rel: str = CONFIG
    why: dict[str, str] = field(default_factory=dict)


def read_runs(root: Path, index: dict, limits: Limits) -> dict[str, RunView]:
    """Every run archive.json lists, its metrics.json, provenance.json, overrides and config
    read (bounded); a file that cannot be read is named in ``RunView.why``."""
    out = {}
    for r in index["runs"]:
        v = RunView(r["path"], r["sweep"], r["run_dir"])
        for attr, rel, kind in (("rec", METRICS, dict), ("prov", PROVENANCE, dict)):
            try:
                doc = limits.json(root, f"{v.path}/{rel}")
                if not isinstance(doc, kind):
                    raise Unsafe(f"{v.path}/{rel}: not a JSON object")
                setattr(v, attr, doc)
            except Unsafe as exc:
                v.why[f"{v.path}/{rel}"] = str(exc)
        try:
            ov = limits.yaml(root, f"{v.path}/{OVERRIDES}")
            if not isinstance(ov, list) or not all(isinstance(o, str) for o in ov):
                raise Unsafe(f"{v.path}/{OVERRIDES}: not a list of override strings")
            v.overrides = ov
        except Unsafe as exc:
            v.why[f"{v.path}/{OVERRIDES}"] = str(exc)
        try:
            inside(root, f"{v.path}/{CONFIG}", "file")
        except Unsafe:
            v.cfg_rel = HYDRA_CONFIG  # runs made before config.yaml was written
        try:
            cfg = limits.yaml(root, f"{v.path}/{v.cfg_rel}")
            if not isinstance(cfg, dict):
                raise Unsafe(f"{v.path}/{v.cfg_rel}: not a mapping")
            v.cfg = cfg
        except Unsafe as exc:
            v.why[f"{v.path}/{v.cfg_rel}"] = str(exc)
        out[v.path] = v
    return out


def _same(a, b) -> bool:
    return a == b or (isinstance(a, float) and isinstance(b, float) and a != a and b != b)


def check_index(doc: dict, index: dict, runs: dict[str, RunView], listed: dict, sizes: dict[str, int],
                ledger: Ledger) -> None:
    """archive.json against what the archive holds: each run's fields against its own files,
    each sweep's counts against its runs, the sizes against the files, the options against
    what is there. ``sizes``: name -> size of every file as unpacked."""
    problems = []
    if doc.get("format") != FORMAT or not isinstance(doc.get("format_version"), int):
        problems.append(f"format {shown(repr(doc.get('format')), 40)} version "
                        f"{shown(repr(doc.get('format_version')), 10)} is not {FORMAT}")
    entries = {r.get("path"): r for r in doc.get("runs", []) if isinstance(r, dict)} \
        if isinstance(doc.get("runs"), list) else {}
    if doc.get("n_runs") != len(runs):
        problems.append(f"n_runs is {shown(repr(doc.get('n_runs')), 20)}, it lists {len(runs)} runs")
    for path, v in runs.items():
        e = entries.get(path, {})
        rec, prov = v.rec or {}, v.prov or {}
        expect = {"run_id": str(rec.get("run_id", "")), "status": str(rec.get("status", "unknown")),
                  "error": str(rec.get("error", "") or ""), "command": prov.get("command", ""),
                  "code_hash": prov.get("code_hash", ""), "git_commit": prov.get("git_commit", ""),
                  "overrides": [str(o) for o in v.overrides or []], "config": f"{path}/{v.cfg_rel}",
                  "controller": controller_of(v.cfg or {}),
                  "files": sorted(n for n in listed if n.startswith(path + "/"))}
        for key, want in expect.items():
            if not _same(e.get(key), want):
                problems.append(f"runs {shown(path, 80)}: {key} is {shown(repr(e.get(key)), 50)}, its files say "
                                f"{shown(repr(want), 50)}")
    for s in doc.get("sweeps", []) if isinstance(doc.get("sweeps"), list) else []:
        if not isinstance(s, dict):
            continue
        statuses = Counter(str((v.rec or {}).get("status", "unknown")) for v in runs.values()
                           if v.sweep == s.get("name"))
        if s.get("n_runs") != sum(statuses.values()) or s.get("statuses") != dict(sorted(statuses.items())):
            problems.append(f"sweeps {shown(s.get('name'), 40)}: n_runs/statuses {shown(repr(s.get('statuses')), 60)} "
                            f"are not its runs' {dict(sorted(statuses.items()))}")
    stated = doc.get("sizes") if isinstance(doc.get("sizes"), dict) else {}
    for name, size in sizes.items():
        if name in stated and stated[name] != size:
            problems.append(f"sizes: {shown(name, 80)} is {size} bytes, archive.json says {shown(stated[name], 20)}")
    for name in set(stated) - set(sizes):
        problems.append(f"sizes: {shown(name, 80)} is not in the archive")
    opts = doc.get("options") if isinstance(doc.get("options"), dict) else {}
    has_series = any(n.endswith("/timeseries.parquet") for n in listed)
    has_mcap = any(n.endswith("/run.mcap") for n in listed)
    if opts.get("summary_only") is True and (has_series or has_mcap):
        problems.append("options: summary_only, but the archive holds time series or MCAP files")
    if opts.get("mcap") is False and has_mcap:
        problems.append("options: mcap is false, but the archive holds run.mcap files")
    for p in problems:
        ledger.fail(INDEX, p)
    ledger.ok(INDEX, "every run's fields, the sweeps' counts, the sizes and options re-derived from the files")
