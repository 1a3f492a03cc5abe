"""Drawing a set of figures into a folder: only what changed, in worker processes.

A :class:`FigureJob` names a builder of :mod:`weaverbots.plotting.figures` and
the data it is drawn from. A :class:`FigureDrawer` draws jobs into a folder
while its caller goes on (the reproduction judges its claims meanwhile), and
:meth:`~FigureDrawer.wait` hands back every figure's files:

* a figure whose *content key* (a digest of its builder, its data, the code
  that draws and the matplotlib version) is the one its files were last
  drawn from, and whose files are all there, is not drawn again: the folder's
  index (``figures.json``) keeps each figure's key, written only once its
  files are;
* the others are drawn by worker processes, each with its own matplotlib
  (figures are CPU-bound Python: threads would take turns on the GIL), and
  by the caller once it waits for them;
* every file is written as the package writes all outputs
  (:func:`weaverbots._io.write_bytes`): complete or not at all, never over
  something that is not a regular file.

The workers are fresh interpreters (``python -c``, fed pickled jobs on their
standard input), not ``multiprocessing`` children: those run the caller's
main script again on start (``spawn``, ``forkserver``), which in a script
without an ``if __name__ == "__main__":`` guard would run a whole study
again, and ``fork`` is unsafe in a process that holds threads. Nothing here
depends on the calling process's matplotlib state: the builders set every
size and colour on the artists they make.
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
import queue
import subprocess
import sys
import threading
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from ._mpl import PlottingError

#: The folder's index of drawn figures: stem -> content key.
INDEX = "figures.json"

#: The modules whose code decides what a figure looks like (part of every key).
_CODE = ("figures.py", "style.py", "_mpl.py", "drawing.py")


@dataclass(frozen=True)
class FigureJob:
    """One figure: ``figures.<build>(*args, **kwargs)`` written as ``<stem>.png`` (and ``.svg``).

    Pass a builder only the data it draws: the content key is computed from
    exactly these arguments (DataFrames by their CSV text, anything else by
    ``repr``), so a change anywhere else does not draw the figure again.
    Arguments that take work to derive (statistics, say) may instead be a
    function that returns them, called only if the figure is to be drawn,
    with ``data`` what they are derived from: the key is then ``data``'s.
    """

    stem: str
    build: str
    args: tuple | Callable[[], tuple] = ()
    kwargs: Mapping[str, Any] = field(default_factory=dict)
    data: tuple | None = None

    def key(self) -> str:
        """The figure's content key: equal keys draw the same figure."""
        if self.data is None and callable(self.args):
            raise TypeError(f"figure {self.stem!r}: arguments given as a function need the data they come from")
        h = hashlib.sha256(_code_digest().encode())
        h.update(self.build.encode())
        for part in (*(self.args if self.data is None else self.data), *sorted(self.kwargs.items())):
            h.update(b"\x00")
            h.update(part.to_csv(index=False).encode() if hasattr(part, "to_csv") else repr(part).encode())
        return h.hexdigest()

    def resolved(self) -> "FigureJob":
        """The job with its arguments computed (to hand to a worker)."""
        return replace(self, args=self.args(), data=None) if callable(self.args) else self


_code_digest_cache: list[str] = []


def _code_digest() -> str:
    """The drawing code's digest and the matplotlib version (a new matplotlib may draw otherwise)."""
    if not _code_digest_cache:
        from importlib.metadata import version  # not matplotlib itself: this process may never draw

        from .. import __version__

        h = hashlib.sha256(f"{__version__} {version('matplotlib')}".encode())
        here = Path(__file__).parent
        for name in _CODE:
            h.update((here / name).read_bytes())
        _code_digest_cache.append(h.hexdigest())
    return _code_digest_cache[0]


def draw_job(job: FigureJob, out: str, vector: bool) -> tuple[list[str], tuple[float, float], list[str]]:
    """Draw one (resolved) job into ``out``, in whichever process runs it: its
    files, the seconds it took (wall, CPU), and the warnings it raised."""
    from . import figures

    t0, c0 = time.perf_counter(), time.process_time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        fig = getattr(figures, job.build)(*job.args, **dict(job.kwargs))
        paths = figures.save(fig, Path(out), job.stem, vector=vector)
    return ([str(p) for p in paths], (time.perf_counter() - t0, time.process_time() - c0),
            [str(w.message) for w in caught])


# -- worker processes -----------------------------------------------------------


def serve() -> None:
    """A worker's loop (``python -c``): draw each pickled job read from standard input,
    answer with a pickled ``(True, result)`` or ``(False, error)``; stop at its end."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the caller's to handle: it closes our input
    jobs, answers = sys.stdin.buffer, sys.stdout.buffer
    sys.stdout = sys.stderr  # nothing printed may end up in the answers
    while True:
        try:
            job, out, vector = pickle.load(jobs)
        except EOFError:
            return
        try:
            answer = (True, draw_job(job, out, vector))
        except Exception as exc:  # the figure's own error, raised again by the caller
            answer = (False, exc)
        pickle.dump(answer, answers)
        answers.flush()


class _Worker:
    """One worker process, used by one thread of the drawer's pool at a time."""

    def __init__(self) -> None:
        # this process's import path, in its order: the worker imports the same weaverbots
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
        self.proc = subprocess.Popen([sys.executable, "-c", "from weaverbots.plotting.drawing import serve; serve()"],
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                     env=env)

    def draw(self, job: FigureJob, out: str, vector: bool):
        try:
            pickle.dump((job, out, vector), self.proc.stdin)
            self.proc.stdin.flush()
            ok, value = pickle.load(self.proc.stdout)
        except (EOFError, OSError, pickle.UnpicklingError):
            raise PlottingError(f"figure {job.stem!r}: its drawing process stopped "
                                f"(exit status {self.proc.poll()}); rerun to draw the figures missing") from None
        if not ok:
            raise value
        return value

    def stop(self) -> None:
        try:
            self.proc.stdin.close()  # the worker ends after the figure it draws
        except OSError:
            pass
        self.proc.wait()


class FigureDrawer:
    """Draws figures into ``out`` beside the caller's own work (see the module docstring).

    The caller's core is the caller's: ``workers - 1`` worker processes draw
    while it works, and :meth:`wait` draws in the caller too, until nothing
    is left to start (on two cores: one worker while the claims are judged,
    two drawers after; a single figure is drawn by the caller alone).

    Parameters
    ----------
    out : Path
        The folder (it exists; its outputs were checked by the caller).
    vector : bool
        Write an SVG beside each PNG.
    workers : int, optional
        Processes that draw, the caller's included (default: the cores).

    Use as a context manager, or call :meth:`close`: an error or an
    interrupt drops the figures not started and waits for the others.
    """

    def __init__(self, out: str | Path, *, vector: bool = True, workers: int | None = None) -> None:
        from ..checks import default_workers

        self.out = Path(out)
        self.vector = vector
        self.workers = default_workers() if workers is None else workers
        self.made: dict[str, list[Path]] = {}
        #: (wall, CPU) seconds each figure drawn took, in whichever process drew it
        self.seconds: dict[str, tuple[float, float]] = {}
        self._keys: dict[str, str] = {}
        self._pending: queue.SimpleQueue = queue.SimpleQueue()  # jobs to draw; None: no more
        self._results: queue.SimpleQueue = queue.SimpleQueue()  # (stem, result or error, ok)
        self._feeders: list[threading.Thread] = []  # each feeds a worker process of its own
        self._outstanding = 0
        self._index = self._read_index()

    def _read_index(self) -> dict[str, str]:
        try:
            index = json.loads((self.out / INDEX).read_text())
        except (OSError, ValueError):
            return {}
        return index if isinstance(index, dict) else {}

    def _exts(self) -> tuple[str, ...]:
        return ("png", "svg") if self.vector else ("png",)

    def submit(self, jobs: Iterable[FigureJob]) -> None:
        """Start drawing the jobs whose figures are not drawn already."""
        todo = []
        for job in jobs:
            key = self._keys[job.stem] = job.key()
            paths = [self.out / f"{job.stem}.{ext}" for ext in self._exts()]
            if self._index.get(job.stem) == key and all(p.is_file() for p in paths):
                self.made[job.stem] = paths
            else:
                todo.append(job.resolved())
        for job in todo:
            self._pending.put(job)
        self._outstanding += len(todo)
        # a worker process costs an interpreter and its imports: worth it for a second figure
        while self._outstanding > 1 and len(self._feeders) < self.workers - 1:
            feeder = threading.Thread(target=self._feed, name="weaverbots-figures", daemon=True)
            feeder.start()
            self._feeders.append(feeder)

    def _feed(self) -> None:
        worker = None
        try:
            while (job := self._pending.get()) is not None:
                try:
                    worker = worker or _Worker()
                    self._results.put((job.stem, worker.draw(job, str(self.out), self.vector), True))
                except BaseException as exc:
                    self._results.put((job.stem, exc, False))
        finally:
            if worker is not None:
                worker.stop()

    def _take(self, stem: str, value, ok: bool, failed: list) -> None:
        self._outstanding -= 1
        if not ok:
            failed.append(value)
            return
        paths, seconds, caught = value
        self.made[stem] = [Path(p) for p in paths]
        self.seconds[stem] = seconds
        for message in caught:
            warnings.warn(message, stacklevel=3)

    def wait(self) -> dict[str, list[Path]]:
        """Draw what no worker has started, wait for the rest; write the index;
        stem -> the figure's files.

        A figure that failed re-raises its error here, once the others are
        drawn (the index keeps those, so a rerun draws only what is missing).
        """
        failed: list[BaseException] = []
        try:
            while True:
                try:
                    job = self._pending.get_nowait()
                except queue.Empty:
                    break
                if job is None:
                    continue
                try:
                    self._take(job.stem, draw_job(job, str(self.out), self.vector), True, failed)
                except Exception as exc:
                    self._take(job.stem, exc, False, failed)
            while self._outstanding > 0:
                self._take(*self._results.get(), failed)
        finally:
            self._write_index()
        if failed:
            raise failed[0]
        return dict(self.made)

    def _write_index(self) -> None:
        from .._io import write_text

        # the figures drawn or found whole now, and what an earlier run drew
        # (a figure this run did not ask for keeps its entry)
        index = {**self._index, **{stem: self._keys[stem] for stem in self.made}}
        write_text(self.out / INDEX, json.dumps(index, indent=1, sort_keys=True) + "\n", "out")

    def close(self) -> None:
        """Drop the figures not started, wait for those drawing, stop the workers."""
        while True:
            try:
                self._pending.get_nowait()
            except queue.Empty:
                break
        for _ in self._feeders:
            self._pending.put(None)
        for feeder in self._feeders:
            feeder.join()
        self._feeders = []

    def __enter__(self) -> "FigureDrawer":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
