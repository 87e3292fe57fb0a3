"""How the suite is shared out between pytest-xdist workers (``make test``: ``-n 2``, and
``--dist loadgroup`` from pyproject's addopts).

Tests that use the same expensive module-scoped fixture, or the same sweep made once per session
(``report_util.shared``), carry the same ``xdist_group`` mark: one worker builds it once and runs
them all (with ``--dist load`` each worker could build a module's fixture again, or wait on the
other's lock). The tests marked ``slow`` are handed out first, so that the workers do not end
with one long test each while the other has nothing left to do.
"""

from __future__ import annotations


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # stable: the order otherwise kept
