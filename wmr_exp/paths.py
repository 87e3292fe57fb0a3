"""Where the package's data folders are: ``conf/``, ``report_templates/`` and ``pipelines/`` stay
at the repository's top level and ship inside the package as ``wmr_exp.conf``,
``wmr_exp.report_templates`` and ``wmr_exp.pipelines`` (in a checkout, symbolic links to them;
see pyproject.toml), so an editable install and a wheel find the same files."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def data_dir(name: str) -> Path:
    """The folder of ``wmr_exp.<name>`` (conf, report_templates, pipelines)."""
    spec = importlib.util.find_spec(f"wmr_exp.{name}")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError(f"wmr_exp.{name}: the package's {name}/ folder is missing (a broken install?)")
    return Path(next(iter(spec.submodule_search_locations))).resolve()


CONF_DIR = data_dir("conf")
TEMPLATES_DIR = data_dir("report_templates")
PIPELINES_DIR = data_dir("pipelines")
#: the checkout the package runs from (an editable install), else None (a wheel)
REPO_DIR = CONF_DIR.parent if (CONF_DIR.parent / "pyproject.toml").is_file() else None
#: where the archived source tree is read from: the checkout, or for a wheel the folder holding
#: the installed ``wmr_exp/`` and ``hydra_plugins/`` (its conf/ and templates inside the package)
SOURCE_DIR = REPO_DIR if REPO_DIR is not None else Path(__file__).resolve().parent.parent
