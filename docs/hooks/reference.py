"""MkDocs hook: the reference pages' tables, generated from the code when the site is built.

A page asks for a table with a comment on a line of its own, ``<!-- generated: NAME -->``:

- ``config-groups``: every config group and its options (YAML files of ``conf/``, with their
  first comment, and the options generated from dataclasses);
- ``config-fields``: the fields of every option generated from a dataclass (loops,
  disturbances, sim, plant, metrics, scenario): default, allowed values, unit, search range;
- ``metrics``: every metric of the registry (``wmr_exp.core.metrics.METRICS``) with its unit
  and definition;
- ``loop-contract``: ``wmr_exp/core/controllers/loop.py``'s docstring and the fields of
  ``OuterIn`` and ``InnerIn`` with their comments, and the loop columns.

It also adds ``guide/pipelines.md``, generated from ``pipelines/README.md`` (shipped with the
package). ``python docs/hooks/reference.py NAME`` prints one table.
"""

from __future__ import annotations

import dataclasses
import inspect
import io
import re
import sys
import tokenize
from pathlib import Path

MARK = re.compile(r"^<!-- generated: ([\w-]+) -->$", re.M)


def _cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(head: tuple[str, ...], rows: list[tuple]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def _doc(obj) -> str:
    """The first paragraph of ``obj``'s docstring, on one line."""
    text = inspect.getdoc(obj) or ""
    return " ".join(text.split("\n\n")[0].split())


def _first_comment(path: Path) -> str:
    """The first comment of a YAML file (its leading ``#`` lines, ``@package`` left out)."""
    out = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        if "@package" not in line:
            out.append(line.lstrip("#").strip())
    return " ".join(out)


# --------------------------------------------------------------------------- config
def _generated_groups() -> dict[str, list[tuple[str, type]]]:
    from wmr_exp.core.controllers.registry import all_loops
    from wmr_exp.core.disturbances import DISTURBANCES
    from wmr_exp.core.initial import ScenarioConfig
    from wmr_exp.core.metrics import MetricsConfig
    from wmr_exp.core.model import PlantConfig
    from wmr_exp.core.simulate import SimConfig

    groups: dict[str, list[tuple[str, type]]] = {
        "sim": [("default", SimConfig)], "plant": [("paper", PlantConfig)],
        "metrics": [("default", MetricsConfig)], "scenario": [("fixed", ScenarioConfig)],
        "controller/outer": [], "controller/inner": [], "disturbance": [("none", None)]}
    for loop in sorted(all_loops(), key=lambda lp: (lp.part, lp.name)):
        groups[f"controller/{loop.part}"].append((loop.name, loop.params))
    groups["disturbance"] += sorted(DISTURBANCES.items())
    return groups


def config_groups() -> str:
    from wmr_exp.paths import CONF_DIR

    rows = []
    generated = _generated_groups()
    folders = sorted({p.parent.relative_to(CONF_DIR).as_posix() for p in CONF_DIR.rglob("*.yaml")}
                     | set(generated))
    for group in folders:
        if group.startswith("hydra") or group == ".":
            continue
        options = {p.stem: _first_comment(p) for p in sorted((CONF_DIR / group).glob("*.yaml"))}
        for name, cls in generated.get(group, []):
            options.setdefault(name, (_doc(cls) if cls is not None else "no disturbance") + " *(generated)*")
        for name, text in options.items():
            rows.append((f"`{group}`", f"`{name}`", text))
    return _table(("group", "option", "what it is"), rows)


def _allowed(meta: dict) -> str:
    if "choices" in meta:
        return " / ".join(f"`{c}`" for c in meta["choices"])
    parts = [f"{op} {meta[key]:g}" for key, op in (("gt", ">"), ("ge", "≥"), ("le", "≤"), ("lt", "<"))
             if meta.get(key) is not None]
    if meta.get("length"):
        parts.insert(0, f"{meta['length']} values")
    if meta.get("integer"):
        parts.append("integer")
    if meta.get("optional"):
        parts.append("or null")
    return ", ".join(parts)


def _default(f: dataclasses.Field):
    if f.default is not dataclasses.MISSING:
        value = f.default
    elif f.default_factory is not dataclasses.MISSING:
        value = f.default_factory()
    else:
        return ""
    return f"`{value}`" if not isinstance(value, float) else f"`{value:g}`"


def config_fields() -> str:
    out = []
    for group, options in _generated_groups().items():
        for name, cls in options:
            if cls is None or not dataclasses.fields(cls):
                continue
            key = group.split("/")[0] if group.startswith("controller/") else group
            key = f"controller.{group.split('/')[1]}" if group.startswith("controller/") else key
            rows = []
            for f in dataclasses.fields(cls):
                meta = dict(f.metadata)
                search = meta.get("search")
                rows.append((f"`{key}.{f.name}`", _default(f), _allowed(meta), meta.get("unit", ""),
                             f"{search[0]:g} … {search[1]:g} ({search[2]})" if search else ""))
            out.append(f"### `{group}={name}`\n\n{_doc(cls)}\n\n"
                       + _table(("key", "default", "allowed", "unit", "search range"), rows))
    return "\n".join(out)


# --------------------------------------------------------------------------- metrics
def metrics() -> str:
    from wmr_exp.core.metrics import METRICS

    rows = [(f"`{m.name}`", "yes" if m.headline else "", m.unit, m.title, m.help) for m in METRICS.values()]
    return _table(("metric", "headline", "unit", "title", "definition"), rows)


# --------------------------------------------------------------------------- the loop contract
def _tuple_comments(source: str, name: str) -> list[tuple[list[str], str]]:
    """(fields, comment) of the namedtuple ``name = namedtuple("name", (...))`` in ``source``: each
    line's string literals share that line's comment."""
    start = source.index(f'{name} = namedtuple(')
    end = source.index("\n", source.index("))", start))
    fields_, comment, out = [], "", []
    for tok in tokenize.generate_tokens(io.StringIO(source[start:end] + "\n").readline):
        if tok.type == tokenize.STRING and tok.string.strip("\"'") != name:
            fields_.append(tok.string.strip("\"'"))
        elif tok.type == tokenize.COMMENT:
            comment = tok.string.lstrip("#").strip()
        elif tok.type in (tokenize.NL, tokenize.NEWLINE) and fields_:
            out.append((fields_, comment))
            fields_, comment = [], ""
    return out + ([(fields_, "")] if fields_ else [])


def loop_contract() -> str:
    from wmr_exp.core import columns
    from wmr_exp.core.controllers import loop

    source = Path(loop.__file__).read_text()
    doc = inspect.getdoc(loop) or ""
    doc = re.sub(r":(?:func|class|mod|data):`~?([\w.]+)`", r"`\1`", doc)
    # numpydoc's definition lists (a term, then its indented text) as a markdown list
    doc = re.sub(r"^(\S[^\n]*)\n((?:    [^\n]*\n?)+)",
                 lambda m: f"- **{m.group(1)}**: " + " ".join(m.group(2).split()) + "\n", doc, flags=re.M)
    parts = [doc.replace("``", "`") + "\n"]
    for name in ("OuterIn", "InnerIn"):
        rows = []
        for names, comment in _tuple_comments(source, name):
            rows.append((", ".join(f"`u.{f}`" for f in names), comment))
        parts.append(f"### `{name}`: what `u` holds\n\n" + _table(("field", "meaning (from loop.py)"), rows))
    parts.append("### Loop columns\n\nA loop may declare any of these `columns` (the others are NaN, ξ̂ 0): "
                 + ", ".join(f"`{c}`" for c in columns.LOOP_COLUMNS) + ".\n")
    return "\n".join(parts)


GENERATORS = {"config-groups": config_groups, "config-fields": config_fields, "metrics": metrics,
              "loop-contract": loop_contract}


# --------------------------------------------------------------------------- MkDocs events
def on_page_markdown(markdown: str, page, config, files) -> str:
    def replace(m: re.Match) -> str:
        if m.group(1) not in GENERATORS:
            raise ValueError(f"{page.file.src_path}: no generator {m.group(1)!r}; known: {', '.join(GENERATORS)}")
        return GENERATORS[m.group(1)]()
    return MARK.sub(replace, markdown)


def on_files(files, config):
    from mkdocs.structure.files import File

    from wmr_exp.paths import PIPELINES_DIR

    text = (PIPELINES_DIR / "README.md").read_text()
    files.append(File.generated(config, "guide/pipelines.md", content=text))
    return files


if __name__ == "__main__":
    sys.stdout.write(GENERATORS[sys.argv[1]]())
