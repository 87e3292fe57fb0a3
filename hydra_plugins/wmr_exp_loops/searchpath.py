"""Hydra's config search path, extended by the presets of packages that provide wmr_exp loops.

A package that declares loops under the entry-point group ``wmr_exp.controllers`` may ship
configs (e.g. ``conf/controller/NAME.yaml``, a preset combining an outer and an inner loop)
in a subpackage ``conf`` of its top-level package; Hydra then finds them as it finds
wmr_exp's own, so ``python -m wmr_exp controller=NAME`` selects such a preset. Kept light:
it reads entry-point metadata and imports nothing of wmr_exp (Hydra loads every plugin).
"""

import importlib.util
from importlib.metadata import entry_points

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

GROUP = "wmr_exp.controllers"  # wmr_exp.core.controllers.registry.ENTRY_POINT_GROUP


def conf_packages() -> list[str]:
    """``PKG.conf`` for each top-level package PKG with a loop entry point and a conf subpackage."""
    out = []
    for top in sorted({ep.value.split(":")[0].partition(".")[0] for ep in entry_points(group=GROUP)}):
        try:
            found = importlib.util.find_spec(f"{top}.conf") is not None
        except (ImportError, ValueError):
            found = False
        if found:
            out.append(f"{top}.conf")
    return out


class WmrExpLoopsSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for pkg in conf_packages():
            search_path.append(provider="wmr_exp-loops", path=f"pkg://{pkg}")
