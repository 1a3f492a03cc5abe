"""The Dask worker plugin that loads a sweep's plugin files (imported only with Dask)."""

from __future__ import annotations

from typing import Sequence

import distributed


class RulePlugins(distributed.WorkerPlugin):
    """Loads the user's plugin files on every worker: those there now, and
    those that join (or restart) later."""

    def __init__(self, plugins: Sequence[tuple[str, str, str]]) -> None:
        self.plugins = list(plugins)

    def setup(self, worker) -> None:
        from ..rules.plugins import execute_all

        execute_all(self.plugins)
