"""The project's own CITATION.cff: valid CFF 1.2.0, and the same software, authors, version and
paper as an archive's (generated from pyproject.toml by wmr_exp.archive.meta)."""

import json
import tomllib
from pathlib import Path

import pytest
import yaml

from wmr_exp.archive.meta import citation_cff

ROOT = Path(__file__).resolve().parent.parent


def test_root_citation_is_valid_cff_and_matches_the_archives():
    jsonschema = pytest.importorskip("jsonschema")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    schema = json.loads((ROOT / "tests" / "data" / "cff-1.2.0.schema.json").read_text())
    jsonschema.Draft7Validator(schema, format_checker=jsonschema.FormatChecker()).validate(cff)
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    archive = yaml.safe_load(citation_cff(project["version"], "0" * 40, "2026-01-01"))
    assert cff["version"] == project["version"]
    assert cff["authors"] == archive["authors"] == [{"name": a["name"]} for a in project["authors"]]
    for key in ("title", "abstract", "license", "keywords", "references", "type", "message"):
        assert cff[key] == archive[key], key
    assert cff["license"] == project["license"]


def test_a_person_and_a_group_as_authors():
    text = '[project]\nauthors = [{name = "Ada B. Lovelace", email = "a@b.org"}, {name = "The X team"}]\n'
    authors = yaml.safe_load(citation_cff("1", "c", "2026-01-01", text))["authors"]
    assert authors == [{"family-names": "Lovelace", "given-names": "Ada B.", "email": "a@b.org"},
                       {"name": "The X team"}]


def test_the_package_states_one_version():
    """pyproject.toml's version is wmr_exp.__version__ (an archive of a wheel, which has no
    pyproject.toml, reads the latter from its source snapshot)."""
    import wmr_exp
    from wmr_exp.archive.snapshot import snapshot_version

    pyproject = (ROOT / "pyproject.toml").read_bytes()
    init = (ROOT / "wmr_exp" / "__init__.py").read_bytes()
    assert wmr_exp.__version__ == tomllib.loads(pyproject.decode())["project"]["version"]
    assert snapshot_version({"pyproject.toml": pyproject}) == snapshot_version({"wmr_exp/__init__.py": init}) \
        == wmr_exp.__version__
