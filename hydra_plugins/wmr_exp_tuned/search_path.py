"""Hydra's search path, extended on its public plugin API (``SearchPathPlugin``): the tuned
presets (``wmr-tuned://outputs/tuned``, :mod:`.tuned_source`) and the ``conf/`` package of every
installed loop package (entry point group ``wmr_exp.controllers``), so ``controller=tuned/NAME``
and a package's own presets are found whatever ``hydra.searchpath`` a command sets."""

import importlib.util
from importlib.metadata import entry_points

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from wmr_exp.names import TUNED_DIR

TUNED = f"wmr-tuned://{TUNED_DIR}"  # relative to the working folder, like every output folder
GROUP = "wmr_exp.controllers"


def package_confs() -> list[str]:
    """``pkg://TOP.conf`` of each installed loop package that ships a ``conf`` package."""
    out = []
    for ep in entry_points(group=GROUP):
        top = ep.value.split(":")[0].split(".")[0]
        try:
            found = importlib.util.find_spec(f"{top}.conf") is not None
        except (ImportError, ValueError):
            found = False
        if found and f"pkg://{top}.conf" not in out:
            out.append(f"pkg://{top}.conf")
    return out


class WmrExpSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        search_path.append(provider="wmr_exp-tuned", path=TUNED)
        for path in package_confs():
            search_path.append(provider="wmr_exp-loops", path=path)
