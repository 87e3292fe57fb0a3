"""A Hydra config source that shows a folder of tuned presets as the group ``controller/tuned``.

``python -m wmr_exp +tune=NAME`` writes ``outputs/tuned/NAME.yaml`` (wmr_exp.names.TUNED_DIR);
:mod:`.search_path` puts ``wmr-tuned://outputs/tuned`` on Hydra's search path, so the preset
is selected as ``controller=tuned/NAME`` while the files beside it (trial history, record)
stay where the tuner wrote them. The folder is relative to the working directory, like every
output folder; a missing folder simply offers no tuned presets.
"""

import os
from typing import List, Optional

from hydra.core.object_type import ObjectType
from hydra.plugins.config_source import ConfigLoadError, ConfigResult, ConfigSource
from omegaconf import OmegaConf

GROUP = "controller/tuned"


class TunedConfigSource(ConfigSource):
    def __init__(self, provider: str, path: str) -> None:
        if path.find("://") == -1:
            path = f"{self.scheme()}://{path}"
        super().__init__(provider=provider, path=path)

    @staticmethod
    def scheme() -> str:
        return "wmr-tuned"

    def _inside(self, config_path: str) -> Optional[str]:
        """The file system path for a config path below controller/tuned, else None."""
        p = config_path.strip("/")
        if p == GROUP or p.startswith(GROUP + "/"):
            return os.path.join(self.path, p[len(GROUP):].lstrip("/"))
        return None

    def load_config(self, config_path: str) -> ConfigResult:
        full = self._inside(self._normalize_file_name(config_path))
        if full is None or not os.path.isfile(full):
            raise ConfigLoadError(f"Config not found : {config_path}")
        with open(full, encoding="utf-8") as f:
            # a tuned preset (wmr_exp.experiment.tune.preset) has no "# @package" line: the default package
            return ConfigResult(config=OmegaConf.load(f), path=self.full_path(), provider=self.provider,
                                header={"package": None})

    def available(self) -> bool:
        return True  # a folder not written yet is an empty group, not a problem

    def is_group(self, config_path: str) -> bool:
        p = config_path.strip("/")
        if p in ("", "controller", GROUP):
            return True
        full = self._inside(p)
        return full is not None and os.path.isdir(full)

    def is_config(self, config_path: str) -> bool:
        full = self._inside(self._normalize_file_name(config_path))
        return full is not None and os.path.isfile(full)

    def list(self, config_path: str, results_filter: Optional[ObjectType]) -> List[str]:
        p = config_path.strip("/")
        if p in ("", "controller"):
            names = ["controller"] if p == "" else ["tuned"]
            return names if results_filter in (None, ObjectType.GROUP) else []
        full = self._inside(p)
        files: List[str] = []
        if full is None or not os.path.isdir(full):
            return files
        for name in os.listdir(full):
            if name.endswith(".yaml") or os.path.isdir(os.path.join(full, name)):
                self._list_add_result(files=files, file_path=f"{p}/{name}", file_name=name,
                                      results_filter=results_filter)
        return sorted(set(files))
