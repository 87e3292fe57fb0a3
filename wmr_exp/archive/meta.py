"""What an archive says about itself: RO-Crate metadata, CITATION.cff and the reviewer's README."""

from __future__ import annotations

import posixpath
import tomllib

import yaml
from rocrate.model.contextentity import ContextEntity
from rocrate.model.person import Person
from rocrate.model.softwareapplication import SoftwareApplication
from rocrate.rocrate import ROCrate

from ..paths import SOURCE_DIR as REPO

PAPER = {
    "title": ("Trajectory Tracking Control for Nonholonomic Wheeled Mobile Robots with External "
              "Disturbances and Parameter Uncertainties"),
    "authors": [("Hui", "Ye"), ("Shuai", "Wang")],
    "journal": "International Journal of Control, Automation and Systems",
    "volume": 18,
    "year": 2020,
}
SOFTWARE_TITLE = "wmr_exp"
SOFTWARE_DESCRIPTION = ("Simulation and experiment management for Ye & Wang (2020): a kinematic outer loop and an "
                        "adaptive sliding-mode torque loop for a nonholonomic wheeled mobile robot, its ablations "
                        "and baselines, sweeps, reports and reproducibility archives.")
LICENSE = "MIT"
PROCESS_RUN_CRATE = "https://w3id.org/ro/wfrun/process/0.5"
FORMATS = {".parquet": "application/vnd.apache.parquet", ".json": "application/json", ".yaml": "application/yaml",
           ".yml": "application/yaml", ".html": "text/html", ".pdf": "application/pdf", ".png": "image/png",
           ".svg": "image/svg+xml", ".csv": "text/csv", ".md": "text/markdown", ".txt": "text/plain",
           ".log": "text/plain", ".cff": "application/yaml", ".patch": "text/x-diff", ".py": "text/x-python",
           ".sha256": "text/plain", ".mcap": "application/octet-stream", ".toml": "application/toml",
           ".jinja": "text/plain", ".j2": "text/plain", ".css": "text/css"}


def controllers_text(runs: list[dict]) -> str:
    """The controllers of the runs as archive.json lists them (``controller``), in words:
    "`paper` (4 runs: outer loop paper, inner loop asmc), `pd_dob` (2 runs: ..., inner loop pd_dob
    from pd_dob.loop)"."""
    seen: dict[tuple, int] = {}
    for c in _controllers(runs):
        loops = ", ".join(f"{part} loop {c[part]['kind']}" + (f" from {c[part]['module']}" if c[part]["module"]
                                                               else "") for part in ("outer", "inner"))
        seen[(c["name"], loops)] = seen.get((c["name"], loops), 0) + 1
    return ", ".join(f"`{name}` ({n} run{'' if n == 1 else 's'}: {loops})"
                     for (name, loops), n in seen.items()) or "no controller"


def _controllers(runs) -> list[dict]:
    """Each run's ``controller`` of archive.json as strings (whatever the index holds)."""
    out = []
    for r in runs if isinstance(runs, list) else []:
        c = r.get("controller") if isinstance(r, dict) and isinstance(r.get("controller"), dict) else {}
        nodes = {p: c.get(p) if isinstance(c.get(p), dict) else {} for p in ("outer", "inner")}
        out.append({"name": str(c.get("name", "?")),
                    **{p: {"kind": str(n.get("kind", "?")), "module": str(n.get("module", "") or "")}
                       for p, n in nodes.items()}})
    return out


def _authors(pyproject: str | None = None) -> list[dict]:
    """Software authors from pyproject.toml (this checkout's, or the text given), else the project as a whole."""
    try:
        text = (REPO / "pyproject.toml").read_text() if pyproject is None else pyproject
        project = tomllib.loads(text)["project"]
        authors = [{"name": a["name"], **({"email": a["email"]} if a.get("email") else {})}
                   for a in project.get("authors", []) if a.get("name")]
        if authors:
            return authors
    except (OSError, KeyError, tomllib.TOMLDecodeError, TypeError):
        pass
    return [{"name": "The wmr_exp authors"}]


def citation_cff(version: str, commit: str, date: str, pyproject: str | None = None, *, runs: list | None = None,
                 packages: dict | None = None) -> str:
    """CITATION.cff (CFF 1.2.0) for the software, referencing the paper it implements (authors
    from ``pyproject``, the text of a pyproject.toml; this checkout's by default); with ``runs``
    (archive.json's) the abstract names the archived runs' controllers, and each loop package
    of ``packages`` (code/version.json's) is a reference."""
    authors = []
    for a in _authors(pyproject):
        parts = a["name"].split()
        if len(parts) >= 2 and parts[0] != "The":  # "The ... developers": a group, CFF's entity name
            entry = {"family-names": parts[-1], "given-names": " ".join(parts[:-1])}
        else:
            entry = {"name": a["name"]}
        if a.get("email"):
            entry["email"] = a["email"]
        authors.append(entry)
    doc = {
        "cff-version": "1.2.0",
        "message": ("If you use this software or these results, please cite the software and the paper "
                    "whose controller it implements (see references)."),
        "type": "software",
        "title": f"{SOFTWARE_TITLE}: adaptive sliding-mode trajectory tracking of a wheeled mobile robot "
                 "(Ye & Wang 2020), simulated",
        "abstract": SOFTWARE_DESCRIPTION + (f" The archived runs: {controllers_text(runs)}." if runs else ""),
        "authors": authors,
        "version": version,
        "date-released": date,
        "license": LICENSE,
        "keywords": ["sliding mode control", "adaptive control", "wheeled mobile robot", "nonholonomic",
                     "trajectory tracking", "reproducibility"],
        "references": [{
            "type": "article",
            "title": PAPER["title"],
            "authors": [{"family-names": f, "given-names": g} for g, f in PAPER["authors"]],
            "journal": PAPER["journal"],
            "volume": PAPER["volume"],
            "year": PAPER["year"],
        }],
    }
    for name, rec in sorted((packages if isinstance(packages, dict) else {}).items(), key=lambda kv: str(kv[0])):
        rec = rec if isinstance(rec, dict) else {}
        doc["references"].append({"type": "software", "title": str(name), "version": str(rec.get("version", "")),
                                  "authors": [{"name": f"the authors of {name}"}],
                                  "notes": f"the loop package some runs use, archived in code/packages/{name}/"})
    if commit and commit != "unknown":
        doc["commit"] = commit
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True, width=100)


def _format(path: str) -> str | None:
    return FORMATS.get(posixpath.splitext(path)[1].lower())


def crate_json(files: dict[str, int | None], runs: list[dict], sweeps: list[dict], code: dict, env: dict,
               created: str, options: dict) -> bytes:
    """ro-crate-metadata.json, built and serialised by the ``rocrate`` package.

    Every file is a File entity, every folder a Dataset (nested by ``hasPart``); wmr_exp is the
    SoftwareApplication; each run is a CreateAction (instrument: wmr_exp; object: its resolved
    config.yaml; result: the files it wrote); the paper is a ScholarlyArticle the software cites.
    """
    crate = ROCrate(version="1.1")
    names = ", ".join(s["name"] for s in sweeps)
    root = crate.root_dataset
    root["name"] = f"wmr_exp sweeps: {names}"
    root["description"] = (f"{len(runs)} simulation runs ({names}) of a wheeled mobile robot under "
                           f"{controllers_text(runs)}, made with wmr_exp (Ye & Wang 2020's controller, its "
                           f"ablations and baselines), with their resolved configs, data, report, environment "
                           f"and code version. See README.md to verify and re-run.")
    root["datePublished"] = created
    root["license"] = {"@id": f"https://spdx.org/licenses/{LICENSE}"}
    root["conformsTo"] = {"@id": PROCESS_RUN_CRATE}
    crate.add(ContextEntity(crate, f"https://spdx.org/licenses/{LICENSE}",
                            properties={"@type": "CreativeWork", "name": f"{LICENSE} License"}))
    crate.add(ContextEntity(crate, PROCESS_RUN_CRATE,
                            properties={"@type": "CreativeWork", "name": "Process Run Crate", "version": "0.5"}))

    people = [crate.add(Person(crate, f"#{f.lower()}-{g.lower()}", properties={"name": f"{g} {f}",
                                                                             "givenName": g, "familyName": f}))
              for g, f in PAPER["authors"]]
    journal = crate.add(ContextEntity(crate, "#ijcas", properties={"@type": "Periodical", "name": PAPER["journal"]}))
    volume = crate.add(ContextEntity(crate, "#ijcas-vol18", properties={
        "@type": "PublicationVolume", "volumeNumber": str(PAPER["volume"]), "isPartOf": journal}))
    paper = crate.add(ContextEntity(crate, "#ye-wang-2020", properties={
        "@type": "ScholarlyArticle", "name": PAPER["title"], "datePublished": str(PAPER["year"]),
        "isPartOf": volume}))
    paper["author"] = people

    entities: dict[str, object] = {}
    dirs = sorted({posixpath.dirname(p) for p in files} - {""})
    all_dirs = sorted({"/".join(d.split("/")[:i]) for d in dirs for i in range(1, d.count("/") + 2)})
    for d in all_dirs:
        entities[d] = crate.add_dataset(source=None, dest_path=d + "/", properties={"name": posixpath.basename(d)})
    for path in sorted(files):
        props = {"name": posixpath.basename(path)}
        if files[path] is not None:
            props["contentSize"] = str(files[path])
        fmt = _format(path)
        if fmt:
            props["encodingFormat"] = fmt
        entities[path] = crate.add_file(source=None, dest_path=path, properties=props)
    # nest: the root lists its direct children, each folder its own
    children: dict[str, list] = {}
    for key in [*all_dirs, *sorted(files)]:
        children.setdefault(posixpath.dirname(key), []).append(entities[key])
    root["hasPart"] = children.get("", [])
    for d in all_dirs:
        if children.get(d):
            entities[d]["hasPart"] = children[d]

    software = crate.add(SoftwareApplication(crate, "#wmr_exp", properties={
        "name": SOFTWARE_TITLE,
        "description": SOFTWARE_DESCRIPTION,
        "version": code["package_version"],
        "softwareVersion": f"{code['package_version']}+{code['git_commit'][:12]}{'.dirty' if code['git_dirty'] else ''}",
        "identifier": f"code-hash:{code['code_hash']}",
        "license": {"@id": f"https://spdx.org/licenses/{LICENSE}"},
        "programmingLanguage": f"Python {env['python']}",
        "softwareRequirements": ", ".join(f"{k} {v}" for k, v in sorted(env["packages"].items()) if v != "absent"),
    }))
    software["citation"] = paper
    if "code/src" in entities:
        software["hasPart"] = entities["code/src"]
    for key in ("code/version.json", "CITATION.cff"):
        if key in entities:
            software.append_to("subjectOf", entities[key])

    for i, run in enumerate(runs):
        status = run["status"]
        props = {
            "@type": "CreateAction",
            "name": f"run {run['path']}",
            "description": f"status {status}; overrides: {' '.join(run['overrides']) or '(none)'}",
            "identifier": run["run_id"],
            "actionStatus": {"@id": "http://schema.org/FailedActionStatus" if status == "failed"
                             else "http://schema.org/CompletedActionStatus"},
        }
        if run.get("error"):
            props["error"] = run["error"]
        config = entities.get(run["config"])
        results = [entities[f] for f in run["files"] if f != run["config"] and f in entities]
        crate.add_action(software, identifier=f"#run-{i + 1:04d}", object=[config] if config else None,
                         result=results or None, properties=props)
    return b"".join(chunk for _, chunk in crate.metadata.stream())


def _user_loops(info: dict) -> str:
    """The README's part on the loops from outside wmr_exp: how to install their packages."""
    external = sorted({c[p]["module"] for c in _controllers(info.get("runs")) for p in ("outer", "inner")
                       if c[p]["module"]})
    if not external:
        return ""
    packages = info["code"].get("packages")
    packages = packages if isinstance(packages, dict) else {}
    lines = ["", "", "### Loops from outside wmr_exp", "",
             f"Some runs use loops of packages of their own ({', '.join(f'`{m}`' for m in external)}). Their sources "
             "are in `code/loops/` (hashed in each run's `provenance.json`)"]
    if packages:
        lines[-1] += (", and each installable package whole in `code/packages/NAME/` (its sources, its `conf/` "
                      "presets, a `pyproject.toml` written from its installed metadata; every file's SHA-256 in "
                      "`code/version.json`, checked by `--verify`). Install it into the environment above (this "
                      "runs its code: only for an archive you trust), then re-run and verify as usual:")
        lines += ["", "```bash", *[f".venv/bin/pip install ./archive/code/packages/{n}   # {n} "
                                   f"{r.get('version', '') if isinstance(r, dict) else ''}"
                                   for n, r in sorted(packages.items(), key=lambda kv: str(kv[0]))],
                  ".venv/bin/python -m wmr_exp.archive --verify ARCHIVE.zip", "```", ""]
    else:
        lines[-1] += "; no installed distribution provided them, so put that folder on `PYTHONPATH` to re-run them."
    lines += ["Without the package installed, `--verify` does not run an archive's code: it names those runs, "
              "and re-runs them from `code/loops/` only with `--run-archived-code`."]
    return "\n".join(lines) + "\n\n"


def readme(info: dict) -> str:
    """The reviewer's README: what is here, how to check it, how to re-run it."""
    code, tol, opts = info["code"], info["tolerances"], info["options"]
    sweeps = "\n".join(f"| `sweeps/{s['name']}/` | {s['n_runs']} runs | `{s['command']}` |" for s in info["sweeps"])
    left_out = []
    if opts["summary_only"]:
        left_out.append("time series (`timeseries.parquet`) and MCAP files: this is a summary-only archive, so "
                        "`--verify` compares metrics only")
    elif not opts["mcap"]:
        left_out.append("MCAP files (`run.mcap`, `foxglove_layout.json`), for size; re-run a run to get them back")
    left = ("\n\nLeft out when packing: " + "; ".join(left_out) + ".") if left_out else ""
    dirty = (" with uncommitted changes (`code/diff.patch`, untracked files in `code/untracked.txt`)"
             if code["git_dirty"] else "")
    return f"""# wmr_exp archive: {', '.join(s['name'] for s in info['sweeps'])}

{info['n_runs']} simulation runs of {controllers_text(info['runs'])}, made with
wmr_exp {code['package_version']} (the adaptive sliding-mode controller of Ye & Wang (2020),
"{PAPER['title']}", {PAPER['journal']} {PAPER['volume']} ({PAPER['year']}), its ablations and
baselines) at commit `{code['git_commit']}`{dirty}; code hash `{code['code_hash']}`. Packed
{info['created']}.{left}

## What is here

| path | what |
| --- | --- |
| `README.md` | this page |
| `MANIFEST.sha256` | SHA-256 of every other file (`sha256sum -c` format) |
| `ro-crate-metadata.json` | RO-Crate 1.1 (Process Run Crate): wmr_exp as a SoftwareApplication, one CreateAction per run (object: its resolved `config.yaml`; result: its files) |
| `CITATION.cff` | how to cite the software and the paper it implements |
| `archive.json` | machine-readable index: sweeps, runs (with their input files), options, tolerances, the size of every data file |
| `inputs/` | the files the runs read (waypoint CSVs), by content hash; a re-run reads these |
| `commands.txt` | the exact commands that made each sweep, and how to re-run one run |
| `environment/` | `environment.json` (Python, platform, CPU, package versions) and `pip-freeze.txt` |
| `code/` | `version.json` (commit, dirty flag, code hash, the code hashes of the runs), `diff.patch` when dirty, and `src/`: a copy of the package, `conf/` and `pyproject.toml` |
| `sweeps/NAME/` | a sweep folder: `metrics.parquet` (one row a run), `multirun.yaml`, the report if rendered (`report.html`, `report.pdf`, figures), and one folder a run |
| `sweeps/NAME/RUN/` | `config.yaml` (the resolved config: what a re-run starts from), `.hydra/`, `metrics.json`, `provenance.json`, `timeseries.parquet`, `run.mcap` |

| sweep | runs | command |
| --- | --- | --- |
{sweeps}

## Check the files (no wmr_exp needed)

```bash
unzip ARCHIVE.zip -d archive && cd archive && sha256sum -c --strict MANIFEST.sha256
```

## Verify: checksums, then re-run and compare

With wmr_exp installed (see below):

```bash
python -m wmr_exp.archive --verify ARCHIVE.zip                # every run
python -m wmr_exp.archive --verify ARCHIVE.zip --sample 10    # 10 runs picked with --seed (default 0)
python -m wmr_exp.archive --verify archive/                   # an unpacked copy works too
```

It checks that the ZIP container is exactly as written (any changed byte is caught), every
file's SHA-256 against `MANIFEST.sha256` (no file missing, none added), that each sweep's
`metrics.parquet` agrees with its runs' `metrics.json`; then it re-runs the runs from their
`config.yaml` in a temporary folder and compares the status, the metrics and every time-series
column with what is archived. It prints the code and environment differences between the
archive and now, a table with one row per run, and exits with status 1 on any mismatch.

Comparison: **identical** (`np.array_equal`, NaN equal to NaN; metrics exactly equal) when
the run's code hash and the environment that shapes the numbers
({', '.join(k.removeprefix('packages.') for k in info['numeric_keys'])}) are the same as now;
otherwise **within tolerance**: the table's `mode` column says which runs and what differs, the
header lists every environment difference:

| what | rtol | atol |
| --- | --- | --- |
| time series, float32-stored columns (the re-run is rounded to float32 first) | {tol['series_float32']['rtol']:g} | {tol['series_float32']['atol']:g} |
| time series, float64-stored columns (`t`, or all with `output.series_dtype=float64`) | {tol['series_float64']['rtol']:g} | {tol['series_float64']['atol']:g} |
| metrics | {tol['metrics']['rtol']:g} | {tol['metrics']['atol']:g} |

Sliding-mode control switches on the sign of `s`, so last-bit differences (another CPU,
libm or Numba) can move a switching instant and grow past these tolerances in the torque
and chattering columns; such a run is reported, not hidden. These are the verifier's default
tolerances when this archive was packed: `--verify` always uses its own (`--rtol/--atol` change
them), never an archive's; `--exact` demands identity whatever the environment.

## Re-run from scratch

```bash
git clone <the wmr_exp repository> wmr_exp && cd wmr_exp && git checkout {code['git_commit']}
{('git apply ../archive/code/diff.patch   # the uncommitted changes the runs were made with' + chr(10)) if code['git_dirty'] else ''}# or use the copy of the source in code/src/ of this archive
python -m venv .venv && .venv/bin/pip install -e '.[dev]'
```

then the commands in `commands.txt` (for example `python -m wmr_exp +sweep=paper`).{_user_loops(info)} One run from
its resolved config, in Python:

```python
import yaml
from wmr_exp.experiment.runner import execute
cfg = yaml.safe_load(open("sweeps/NAME/RUN/config.yaml"))
run_cfg, sim = execute(cfg)       # sim.series, sim.metrics, sim.status
```

## Cite

See `CITATION.cff`: the software, and the paper it implements (Ye & Wang 2020).
"""
