"""wmr_exp's configs beyond conf/ on Hydra's search path, through its public plugin API
(``SearchPathPlugin``), whatever ``hydra.searchpath`` a command sets:

- ``pkg://PKG.conf`` of each top-level package PKG that declares loops under the entry-point
  group ``wmr_exp.controllers`` and ships a ``conf`` subpackage (e.g. ``conf/controller/NAME.yaml``,
  a preset combining an outer and an inner loop), so ``controller=NAME`` selects it;
- ``wmr-tuned://outputs/tuned`` (:mod:`.tuned_source`), so ``controller=tuned/NAME`` is found.

Kept light (Hydra loads every plugin): entry-point metadata and :mod:`wmr_exp.names` only.
"""

import importlib.util
from importlib.metadata import entry_points

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from wmr_exp.names import TUNED_DIR

LOOPS_GROUP = "wmr_exp.controllers"  # wmr_exp.core.controllers.registry.ENTRY_POINT_GROUP
TUNED = f"wmr-tuned://{TUNED_DIR}"  # relative to the working folder, like every output folder


def conf_packages() -> list[str]:
    """``PKG.conf`` for each top-level package PKG with a loop entry point and a conf subpackage."""
    out = []
    for top in sorted({ep.value.split(":")[0].partition(".")[0] for ep in entry_points(group=LOOPS_GROUP)}):
        try:
            found = importlib.util.find_spec(f"{top}.conf") is not None
        except (ImportError, ValueError):
            found = False
        if found:
            out.append(f"{top}.conf")
    return out


class WmrExpSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        for pkg in conf_packages():
            search_path.append(provider="wmr_exp-loops", path=f"pkg://{pkg}")
        search_path.append(provider="wmr_exp-tuned", path=TUNED)
