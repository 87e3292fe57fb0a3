"""The tuned presets on Hydra's search path through its public plugin API (``SearchPathPlugin``):
``wmr-tuned://outputs/tuned`` (:mod:`.tuned_source`), so ``controller=tuned/NAME`` is found
whatever ``hydra.searchpath`` a command sets (the loop packages' presets: ``wmr_exp_loops``)."""

from hydra.core.config_search_path import ConfigSearchPath
from hydra.plugins.search_path_plugin import SearchPathPlugin

from wmr_exp.names import TUNED_DIR

TUNED = f"wmr-tuned://{TUNED_DIR}"  # relative to the working folder, like every output folder


class WmrExpSearchPath(SearchPathPlugin):
    def manipulate_search_path(self, search_path: ConfigSearchPath) -> None:
        search_path.append(provider="wmr_exp-tuned", path=TUNED)
