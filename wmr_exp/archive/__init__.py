"""Reproducibility archives of sweeps: ``python -m wmr_exp.archive DIR [DIR ...] [-o FILE]`` packs,
``python -m wmr_exp.archive --verify FILE [--sample N]`` checks and re-runs.

An archive is one deterministic ZIP whose root is an RO-Crate: ``ro-crate-metadata.json``,
``CITATION.cff``, ``MANIFEST.sha256`` (SHA-256 of every other file), ``archive.json`` (index,
options, file sizes, the input files of runs), ``commands.txt``, ``environment/`` (Python, platform, ``pip freeze``),
``code/`` (commit, code hash, the diff when dirty, a copy of the source), ``sweeps/NAME/`` (the
sweep folders: summary, report, runs with their resolved configs and data), ``inputs/`` (files
the runs read, e.g. waypoint CSVs) and a ``README.md`` for a reviewer. ``--verify`` treats an
archive as hostile (:mod:`.guard`): every file is re-derived and compared, or named as not
verified (:mod:`.verify`), and "OK" means every file was checked.
"""

from .guard import TOLERANCES, Limits
from .pack import ArchiveError, fingerprint, pack
from .verify import verify

__all__ = ["pack", "verify", "fingerprint", "ArchiveError", "TOLERANCES", "Limits"]
