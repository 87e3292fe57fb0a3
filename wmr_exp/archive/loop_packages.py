"""The installable packages of the loops from outside wmr_exp that an archive's runs used.

For each such loop that an installed distribution provides, the archive holds
``code/packages/DIST/``: every file of the loop's top-level package as installed (its sources,
its ``conf/`` presets, other package data) and a ``pyproject.toml`` written from the
distribution's metadata (name, version, requirements, its ``wmr_exp.controllers`` entry
points, the package data), so that ``pip install code/packages/DIST`` installs it into a fresh
environment. ``code/version.json`` records each package (``packages``: its files' SHA-256 and
that metadata); :func:`check_packages` checks every file of ``code/packages/`` against it: the
``.py`` files are byte for byte those of ``code/loops/`` (whose hash the runs' provenance
names), ``pyproject.toml`` is what :func:`pyproject_text` writes for the record, each preset is
a YAML mapping whose ``module`` (if any) is a module of the package.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

from .guard import Limits, Unsafe, check_rel, read_inside, shown
from .ledger import Ledger

PACKAGES = "code/packages"
LOOPS = "code/loops"
PYPROJECT = "pyproject.toml"
MAX_FILES = 500          # files of one loop package
MAX_BYTES = 32 * 2**20   # bytes of one loop package
ENTRY_GROUP = "wmr_exp.controllers"
DIST_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,99}\Z")


def _distribution(top: str):
    """The installed distribution that provides the top-level package ``top`` (None if none)."""
    from importlib.metadata import PackageNotFoundError, distribution, packages_distributions

    for name in packages_distributions().get(top, []):
        try:
            return distribution(name)
        except PackageNotFoundError:
            continue
    return None


def package_of(loop) -> tuple[dict, dict[str, Path]] | None:
    """(the record ``code/version.json`` keeps, {path in the package: file}) of the distribution
    that provides ``loop`` (a loop from outside wmr_exp), or None when no distribution does (a
    module on PYTHONPATH: only its sources are archived, in ``code/loops/``). ValueError for a
    package too large to archive."""
    import sys

    top = loop.module.partition(".")[0]
    dist = _distribution(top)
    if dist is None:
        return None
    mod = sys.modules[top]
    origin = Path(getattr(mod, "__file__", None) or next(iter(mod.__path__)))
    root = origin.parent if origin.name == "__init__.py" else origin
    files = {}
    if root.is_dir():
        for p in sorted(root.rglob("*")):
            if p.is_file() and not p.is_symlink() and "__pycache__" not in p.parts and p.suffix != ".pyc":
                files[p.relative_to(root.parent).as_posix()] = p
    else:
        files[root.name] = root
    if len(files) > MAX_FILES or sum(p.stat().st_size for p in files.values()) > MAX_BYTES:
        raise ValueError(f"the loop package {dist.metadata['Name']} has more than {MAX_FILES} files or "
                         f"{MAX_BYTES // 2**20} MiB: too large to archive")
    eps = {ep.name: ep.value for ep in dist.entry_points if ep.group == ENTRY_GROUP}
    record = {"name": str(dist.metadata["Name"]), "version": str(dist.version), "top": top,
              "requires": sorted(str(r) for r in (dist.requires or []) if "extra ==" not in r),
              "entry_points": dict(sorted(eps.items())),
              "files": {rel: hashlib.sha256(p.read_bytes()).hexdigest() for rel, p in files.items()}}
    return record, files


def _toml(value) -> str:
    return json.dumps(value, ensure_ascii=False)  # a JSON string or list of strings is valid TOML


def pyproject_text(record: dict) -> str:
    """The ``pyproject.toml`` that makes ``code/packages/NAME/`` installable, from its record."""
    top = record["top"]
    data = sorted(rel.split("/", 1)[1] for rel in record["files"] if "/" in rel and not rel.endswith(".py"))
    lines = [f"# Written by wmr_exp.archive from the installed distribution's metadata ({record['name']} "
             f"{record['version']}):", "# pip install this folder to install the loop package the runs used.",
             "[build-system]", 'requires = ["setuptools>=61"]', 'build-backend = "setuptools.build_meta"', "",
             "[project]", f"name = {_toml(record['name'])}", f"version = {_toml(record['version'])}",
             f"dependencies = {_toml(record['requires'])}", "",
             f'[project.entry-points."{ENTRY_GROUP}"]']
    lines += [f"{_toml(k)} = {_toml(v)}" for k, v in record["entry_points"].items()]
    if any(rel.endswith(".py") and "/" in rel for rel in record["files"]):
        lines += ["", "[tool.setuptools.packages.find]", f"include = {_toml([top, top + '.*'])}"]
    else:
        lines += ["", "[tool.setuptools]", f"py-modules = {_toml([top])}"]
    if data:
        lines += ["", "[tool.setuptools.package-data]", f"{_toml(top)} = {_toml(data)}"]
    return "\n".join(lines) + "\n"


def package_entries(loops) -> tuple[dict[str, object], dict[str, dict]]:
    """({archive path: file or bytes}, {distribution name: record}) of the packages that provide
    ``loops`` (Loop objects from outside wmr_exp)."""
    entries, records = {}, {}
    for lp in loops:
        got = package_of(lp)
        if got is None or got[0]["name"] in records:
            continue
        record, files = got
        base = f"{PACKAGES}/{record['name']}"
        entries[f"{base}/{PYPROJECT}"] = pyproject_text(record).encode()
        for rel, p in files.items():
            entries[f"{base}/{rel}"] = p
        records[record["name"]] = record
    return entries, records


def _record_ok(name: str, rec) -> bool:
    def strings(x) -> bool:
        return isinstance(x, list) and all(isinstance(s, str) for s in x)

    return (isinstance(rec, dict) and set(rec) == {"name", "version", "top", "requires", "entry_points", "files"}
            and rec["name"] == name and bool(DIST_NAME.match(name)) and isinstance(rec["version"], str)
            and isinstance(rec["top"], str) and rec["top"].isidentifier() and strings(rec["requires"])
            and isinstance(rec["entry_points"], dict) and all(isinstance(k, str) and isinstance(v, str)
                                                              for k, v in rec["entry_points"].items())
            and isinstance(rec["files"], dict) and all(isinstance(v, str) for v in rec["files"].values()))


def check_packages(root: Path, version: dict, limits: Limits, ledger: Ledger) -> None:
    """Every file of ``code/packages/`` against ``code/version.json``'s ``packages`` record."""
    from ..untrusted import load_yaml_bounded

    stated = version.get("packages") if isinstance(version.get("packages"), dict) else {}
    mine = sorted(f for f in ledger.files if f.startswith(PACKAGES + "/"))
    known = set()
    for name, rec in stated.items():
        if not _record_ok(str(name), rec):
            ledger.fail("code/version.json", f"packages: {shown(name, 40)}: not a record of a loop package")
            continue
        base = f"{PACKAGES}/{name}"
        modules = {v.partition(":")[0] for v in rec["entry_points"].values()}
        for rel, digest in rec["files"].items():
            try:
                path = check_rel(f"{base}/{rel}")
            except Unsafe as exc:
                ledger.fail("code/version.json", f"packages: {shown(name, 40)}: {exc}")
                continue
            known.add(path)
            if path not in ledger.files:
                ledger.fail("code/version.json", f"packages: {shown(path, 80)} is not in the archive")
                continue
            try:
                data = read_inside(root, path, limits.max_text)
            except Unsafe as exc:
                ledger.fail(path, str(exc))
                continue
            if hashlib.sha256(data).hexdigest() != digest:
                ledger.fail(path, "its SHA-256 is not the one code/version.json records")
            elif rel.endswith(".py"):
                loops_path = f"{LOOPS}/{rel}"
                try:
                    same = loops_path in ledger.files and read_inside(root, loops_path, limits.max_text) == data
                except Unsafe:
                    same = False
                (ledger.ok if same else ledger.fail)(path, f"the same bytes as {loops_path}, the source the runs' "
                                                     "provenance hashes" if same else f"not the bytes of {loops_path}")
            else:
                try:
                    doc = load_yaml_bounded(data, shown(path, 80), limits.max_depth, limits.max_aliases,
                                            limits.max_yaml_values) if rel.endswith((".yaml", ".yml")) else None
                except Unsafe as exc:
                    ledger.fail(path, str(exc))
                    continue
                module = doc.get("module") if isinstance(doc, dict) else None
                if module is not None and str(module).partition(".")[0] != rec["top"]:
                    ledger.fail(path, f"a preset of a loop in {shown(module, 40)}, not in the package {rec['top']}")
                else:
                    ledger.ok(path, "package data as code/version.json records it" +
                              (" (a YAML preset; its module is the package's)" if doc is not None else ""))
        pyproject = f"{base}/{PYPROJECT}"
        known.add(pyproject)
        missing = [m for m in modules if not any(f"{base}/{m.replace('.', '/')}{suffix}" in known
                                                 for suffix in (".py", "/__init__.py"))]
        try:
            same = read_inside(root, pyproject, limits.max_text) == pyproject_text(rec).encode()
        except Unsafe as exc:
            ledger.fail(pyproject, str(exc))
            continue
        if missing:
            ledger.fail(pyproject, f"its entry points name modules the package lacks: {', '.join(sorted(missing))}")
        (ledger.ok if same else ledger.fail)(pyproject, "written again from code/version.json's record: identical"
                                             if same else "not what the packer writes for code/version.json's record")
    for path in mine:
        if path not in known:
            ledger.fail(path, "not a file of a package code/version.json records")
