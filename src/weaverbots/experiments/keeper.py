"""The results store's side of a sweep: opened beside the computation, fed whole points.

:class:`StoreKeeper` is kept by the thread that collects a sweep's results
(:func:`weaverbots.experiments.runner.run_sweep`). Why the commits stay in
that thread, and when they happen, is in ``docs/design.md`` ("Sweeps: where
the work happens").
"""

from __future__ import annotations

import concurrent.futures as cf
import time

from ..storage import PreparedRows

#: Seconds between commits to the store, at least: points finished meanwhile
#: share a transaction (group commit). A crash loses at most this much work;
#: a commit per point would cost more than the fast engine spends on one.
COMMIT_INTERVAL = 0.25


class StoreKeeper:
    """The results store's side of a sweep, kept by the thread that collects results.

    Opening (or creating) the store and recording the run's start happen in a
    thread of their own, beside the computation, which does not wait for
    them. Finished points are encoded as they come and committed, whole
    points only, in group commits :data:`COMMIT_INTERVAL` seconds apart;
    :meth:`end` commits the rest in the transaction that records how the run
    ended.

    Everything after the opening happens in the caller's thread, on purpose:
    a second Python thread would wait for the GIL at each step of each
    statement while the caller summarises points or builds the DataFrame.

    Parameters
    ----------
    source : ResultStore, or a callable that opens one
        The store (a callable is called in the opening thread).
    begin : dict
        Keywords of :meth:`~weaverbots.storage.ResultStore.begin_run`.
    close : bool
        Close the store at :meth:`end` (a store the sweep opened).
    """

    def __init__(self, source, begin: dict, close: bool) -> None:
        self.store = None
        self.run_id: int | None = None
        self.committed = 0
        self.ended = False
        self._raw: list[dict] = []  # finished points, not yet encoded (the store is still opening)
        self._pending = PreparedRows()  # encoded, not yet committed
        self._last_commit = time.perf_counter()
        self._close = close
        self._pool = cf.ThreadPoolExecutor(1, thread_name_prefix="weaverbots-store")
        self._opening = self._pool.submit(self._open, source, begin)

    @staticmethod
    def _open(source, begin: dict):
        store = source() if callable(source) else source
        try:
            return store, store.begin_run(**begin)
        except BaseException:
            if callable(source):
                store.close()
            raise

    def _ready(self, wait: bool) -> bool:
        """Whether the store is open (waiting for it with ``wait``); re-raises a failed opening."""
        if self.store is None:
            if not wait and not self._opening.done():
                return False
            try:
                self.store, self.run_id = self._opening.result()
            finally:
                self._pool.shutdown(wait=False)
            self._encode()
        return True

    def _settle(self) -> None:
        """Wait for the opening to be over, through Ctrl-C (re-raised after), and
        take its store if it opened: nothing may close the store under it."""
        interrupted = None
        while True:
            try:
                cf.wait([self._opening])
                break
            except KeyboardInterrupt as exc:  # the opening takes milliseconds: see it through
                interrupted = exc
        try:
            self._ready(wait=True)
        except Exception:  # a failed opening: there is no store to take
            pass
        if interrupted is not None:
            raise interrupted

    def _encode(self) -> None:
        for r in self._raw:
            r["run_id"] = self.run_id
        self._pending.extend(self.store.prepare(self._raw))
        self._raw = []

    def add(self, records: list[dict]) -> None:
        """Finished points (whole, maybe none): encoded now, committed with the next
        group commit once it is due."""
        self._raw.extend(records)
        if self._ready(wait=False):
            self._encode()
            if self._pending and time.perf_counter() - self._last_commit >= COMMIT_INTERVAL:
                new = self.store.put_many(self._pending)
                self._pending = PreparedRows()
                self.committed += new
                self._last_commit = time.perf_counter()

    def end(self, status: str) -> None:
        """Commit what is left with the run's end (``complete``, ``interrupted`` or ``failed``), once.

        Waits for the opening. If that commit fails (or is interrupted), the
        run is still marked ``failed`` (``interrupted``) as well as can be,
        and the error is re-raised. Closes the store when asked to.
        """
        if self.ended:
            return
        self.ended = True
        try:
            self._ready(wait=True)
            new = self.store.finish_run(self.run_id, self._pending, points_before=self.committed,
                                        status=status)
            self._pending = PreparedRows()
            self.committed += new
        except BaseException as exc:
            final = "interrupted" if isinstance(exc, KeyboardInterrupt) else (
                "failed" if status == "complete" else status)
            self._end_anyway(final)
            raise
        finally:
            try:
                self._settle()
            finally:
                if self._close and self.store is not None:
                    self.store.close()

    def _end_anyway(self, status: str) -> None:
        """Record the run's end after a failure: with the held points if that
        works, else the end alone; silently, as the first error says more."""
        try:
            self._settle()
            if self.store is None or self.run_id is None:
                return
            try:
                self.committed += self.store.finish_run(self.run_id, self._pending,
                                                        points_before=self.committed, status=status)
                self._pending = PreparedRows()
            except Exception:
                self.store.end_run(self.run_id, points_computed=self.committed, status=status)
        except BaseException:
            pass


