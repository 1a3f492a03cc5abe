"""Where a sweep's trials run: in this process, on local threads or processes, or on Dask.

A sweep is cut into *chunks*: consecutive trials ``first .. first + n - 1`` of
one point. Trial ``i`` of a point always draws from the stream keyed by
``(point_seed_of(params, seed), i)``, so a chunk's outcomes depend on nothing
but the point, the root seed and the trial indices; however the chunks are
spread, the joined batch (:meth:`~weaverbots.model.TrialBatch.concat`) is the
same. A chunk carries the point seed the runner computed for the point's
row and hands it to the engine, which checks it and does not hash again.
A chunk that is a whole point (the usual case: 500 trials) is summarised
where it ran, so only its measures travel back (a few hundred bytes instead
of the trials' arrays). Every backend here only decides *where* chunks run,
and yields the ``(chunk, result)`` pairs that finish together, in any
order: the result is the chunk's :class:`~weaverbots.model.TrialBatch`, or
the measures of a whole point (:func:`run_task`).

* ``serial``: one chunk after another in this thread (the reference for the others);
* ``threads``: a thread pool; the fast engine's kernel releases the GIL, so
  threads run on all cores without a process pool's start-up (importing
  Numba and loading the cached kernel, about a second, more than a whole
  sweep of the fast engine often takes);
* ``processes``: a process pool, for the pure-Python reference engine, which
  holds the GIL;
* ``dask``: an existing ``distributed`` cluster; work lost with a worker is
  simply run again elsewhere.

Chunks are grouped into *tasks* (:func:`pack`): a big point is several
chunks, many small points share a task, and there are enough tasks to keep
every worker busy.
"""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import queue
import sys
from typing import Any, Callable, Iterator, NamedTuple, Sequence

from ..checks import check_chunk_trials
from ..errors import WeaverbotsError
from ..measures import summarise
from ..model import TrialBatch
from ..params import Params
from ..rng import PointSeed

#: Largest number of trials in one task: big points are split so that they
#: spread over workers and a lost worker costs little.
CHUNK_TRIALS = 5000

#: Seconds to wait for a Dask scheduler before giving up.
CONNECT_TIMEOUT = 5.0


class SchedulerError(WeaverbotsError):
    """A Dask scheduler that cannot be reached or used."""


class Chunk(NamedTuple):
    """Trials ``first .. first + trials - 1`` of the point ``index`` of a sweep
    (``whole``: they are all of its trials, so the chunk comes back summarised).

    A named tuple: a study makes thousands, and a frozen dataclass takes ten
    times as long to make.
    """

    index: int
    params: Params
    seed: int
    first: int
    trials: int
    point_seed: PointSeed
    whole: bool = False

    def key(self, engine: str) -> str:
        """A Dask key that names exactly this computation (equal work, equal key)."""
        return f"weaverbots-chunk-{self.point_seed:016x}-{self.first}-{self.trials}-{engine}"


def split_trials(trials: int, chunk_trials: int = CHUNK_TRIALS) -> list[tuple[int, int]]:
    """``(first, n)`` pieces of ``0 .. trials - 1``, each at most ``chunk_trials`` long, as equal as can be.

    Parameters
    ----------
    trials : int
        The point's trials.
    chunk_trials : int
        The longest piece.
    """
    check_chunk_trials(chunk_trials)
    pieces = -(-trials // chunk_trials)
    base, extra = divmod(trials, pieces)
    out, first = [], 0
    for k in range(pieces):
        n = base + (1 if k < extra else 0)
        out.append((first, n))
        first += n
    return out


def run_chunk(params: Params, trials: int, seed: int, first: int, engine: str,
              point_seed: PointSeed | None = None) -> TrialBatch:
    """Run one chunk (the task every backend runs; importable by Dask workers).

    ``point_seed`` is the point's seed as the runner computed it for the
    point's row (:func:`weaverbots.rng.point_seed_of`); the engine runs the
    chunk's streams from it (and refuses one of another point).
    """
    from ..engines import run_trials
    from ..rules.usercode import running

    with running(params.rule):  # a user's compiled kernel failing inside the fast engine: said as the rule's
        return run_trials(params, trials, seed, first=first, engine=engine, point_seed=point_seed)


def pack(chunks: Sequence[Chunk], max_trials: int, parallelism: int = 0) -> list[tuple[Chunk, ...]]:
    """Group consecutive chunks into tasks of at most ``max_trials`` trials.

    Many small points then cost one task each handful, not one each: fewer
    futures and wake-ups locally, far less scheduling on Dask. A chunk larger
    than ``max_trials`` is a task on its own (chunks are never split here).

    With ``parallelism`` (the number of workers), tasks also shrink towards
    the end (guided scheduling): each holds at most ``1 / (2 * parallelism)``
    of the trials not yet packed, so the last tasks are small and no worker
    is left computing a big one alone while the others idle.
    """
    remaining = sum(c.trials for c in chunks)

    def limit() -> int:
        if parallelism < 1:
            return max_trials
        return max(1, min(max_trials, -(-remaining // (2 * parallelism))))

    tasks: list[tuple[Chunk, ...]] = []
    current: list[Chunk] = []
    size, cap = 0, limit()
    for c in chunks:
        if current and size + c.trials > cap:
            tasks.append(tuple(current))
            remaining -= size
            current, size, cap = [], 0, limit()
        current.append(c)
        size += c.trials
    if current:
        tasks.append(tuple(current))
    return tasks


#: What :func:`run_task` runs one chunk from: ``(params, trials, seed, first, point_seed, whole)``.
Spec = tuple[Params, int, int, int, PointSeed, bool]


def run_task(specs: Sequence[Spec], engine: str) -> list[TrialBatch | dict]:
    """Run a task's chunks one after another: for each, its batch of trials, or
    (``whole``) the measures of its point (:meth:`~weaverbots.measures.PointMeasures.to_dict`).

    Summarising where the trials ran keeps the collecting thread's share of a
    point small (it has no core of its own while every worker computes) and
    sends a whole point's measures, not its arrays, back from a process or a
    Dask worker. The measures are those of the same batch, wherever computed.
    """
    out: list[TrialBatch | dict] = []
    for p, n, seed, first, ps, whole in specs:
        batch = run_chunk(p, n, seed, first, engine, ps)
        out.append(summarise(batch).to_dict() if whole else batch)
    return out


def _specs(task: Sequence[Chunk]) -> list[Spec]:
    return [(c.params, c.trials, c.seed, c.first, c.point_seed, c.whole) for c in task]


def choose_backend(engine: str, workers: int, scheduler: Any, rules: Sequence[str] = ()) -> str:
    """The backend for a sweep: ``dask`` with a scheduler, else by engine and workers.

    The reference engine (and an engine family such as the embodied world's)
    holds the GIL, so it gets processes, but only when
    every rule is built in or comes from a plugin file (which the processes
    load too): a rule registered in this process only would be unknown in a
    freshly spawned one.
    """
    if scheduler is not None:
        return "dask"
    if workers <= 1:
        return "serial"
    from ..engines import FAMILIES, holds_gil

    if holds_gil(engine):
        from ..rules.plugins import plugins_for

        unsendable = plugins_for(rules)[1]
        if engine in FAMILIES:
            # An engine family never runs in threads (the embodied world's physics is not
            # thread-safe, and holds the GIL anyway). The package's own rules (shipped, the
            # adaptive ones too) are known in a spawned process as they are here; a rule
            # registered in this process only is not: then one worker, here.
            if unsendable:
                return "serial"
        if not unsendable:  # every rule built in, or from a plugin file the processes load too
            return "processes"
    return "threads"


def run_local(tasks: Sequence[Sequence[Chunk]], engine: str, workers: int,
              backend: str = "threads", plugins: Sequence[tuple[str, str, str]] = (),
              tick: float | None = None) -> Iterator[list[tuple[Chunk, TrialBatch | dict]]]:
    """Run tasks (see :func:`pack`) here, yielding each task's ``(chunk, result)``
    pairs (see :func:`run_task`) as it finishes.

    With ``tick``, an empty list is yielded whenever ``tick`` seconds pass
    with nothing finished (so the caller can commit what it holds).
    """
    if backend == "serial" or workers <= 1 or len(tasks) <= 1:
        from ..engines import holds_gil

        if holds_gil(engine):
            # Nothing to overlap: the reference engine holds the GIL. Computed in
            # this thread, each chunk handed on alone (a reference task may take
            # many seconds); Ctrl-C reaches it between two of its steps.
            for task in tasks:
                for c in task:
                    yield [(c, run_task(_specs([c]), engine)[0])]
            return
        # One worker computes, task after task, in a thread of its own (the
        # fast kernel releases the GIL), while the caller makes the rows and
        # stores the task before: the sweep's own work hides behind the engine's.
        # A single chunk too: this thread then waits on a queue, where Ctrl-C
        # and SIGTERM reach it, and not inside a compiled trial, which they do
        # not reach until it ends (at a time_limit of 10**12, in minutes).
        pool: cf.Executor = cf.ThreadPoolExecutor(1, thread_name_prefix="weaverbots")
    elif backend == "processes":
        import multiprocessing

        # spawn, chosen here and not globally: forking a process that may hold
        # threads (a Dask client, a thread pool) is unsafe.
        start_resource_tracker()
        pool = cf.ProcessPoolExecutor(min(workers, len(tasks)), mp_context=multiprocessing.get_context("spawn"),
                                      initializer=start_worker, initargs=(list(plugins),))
    else:
        pool = cf.ThreadPoolExecutor(min(workers, len(tasks)), thread_name_prefix="weaverbots")
    finished = False
    try:
        yield from _as_finished(pool, tasks, engine, tick)
        finished = True
    finally:
        stop(pool, finished)


#: The warnings filter the resource tracker of a sweep's process pool starts with (see below).
TRACKER_WARNINGS = "ignore:resource_tracker:UserWarning"


def start_resource_tracker() -> None:
    """Start multiprocessing's resource tracker, if it is not running, deaf to its shutdown report.

    A spawned pool's queues hold named semaphores, which the tracker (a process
    of its own, writing on this process's stderr) unlinks at the end if this
    process did not. After an error or an interrupt the pool's workers are ended
    and the command line leaves; now and then the tracker then printed, after the
    one error line, that semaphores had leaked and that one was already gone (its
    finalizer, most likely, cut short by the exit between unlinking it and telling
    the tracker). The tracker still unlinks every semaphore left; only its report
    of them is silenced, by a warnings filter passed to that process alone (it
    takes this process's ``-W`` options when it starts). A tracker already
    running is left as it is.
    """
    from multiprocessing import resource_tracker

    saved = sys.warnoptions[:]
    sys.warnoptions.append(TRACKER_WARNINGS)
    try:
        resource_tracker.ensure_running()
    finally:
        sys.warnoptions[:] = saved


def start_worker(plugins: Sequence[tuple[str, str, str]]) -> None:
    """A worker process's start: it ends with its parent, leaves Ctrl-C to it, and loads the plugins.

    Ctrl-C reaches every process of the terminal's group: the parent stops
    the sweep (and its workers), so a worker ignores it. Should the parent die
    outright (``kill -9``), Linux ends the worker too (``PR_SET_PDEATHSIG``),
    even one running a rule that never returns.
    """
    import multiprocessing
    import os
    import signal

    from ..rules.plugins import execute_all

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = multiprocessing.parent_process()
    try:
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # 1: PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux: the worker ends when its parent closes the pool
        pass
    if parent is not None and os.getppid() != parent.pid:  # the parent died before that
        os._exit(1)
    execute_all(plugins)


def stop(pool: cf.Executor, finished: bool) -> None:
    """Shut a local pool down: after the work, waiting for it; after an error or an
    interrupt, without waiting for what still runs (a user's rule may never return):
    what has not started is dropped and worker processes are ended (SIGTERM, then
    SIGKILL after 2 s). A thread cannot be ended: each is given up to 2 s to finish
    the chunk it computes (an engine's chunk does), and one still running then
    (a user's rule that never returns) is left behind for the command line's exit."""
    if finished:
        pool.shutdown(wait=True)
        return
    import time

    processes = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        if proc.is_alive():
            proc.terminate()
    deadline = time.monotonic() + 2.0
    for proc in processes:
        proc.join(max(0.0, deadline - time.monotonic()))
        if proc.is_alive():
            proc.kill()
            proc.join(1.0)
    for thread in list(getattr(pool, "_threads", ()) or ()):
        thread.join(max(0.0, deadline - time.monotonic()))
    # A process pool's manager thread ends once its processes are gone, closing its queues. Left
    # running, it would make the command line leave by its stuck-threads exit (os._exit), skipping
    # the exit handlers that release the queues' semaphores (start_resource_tracker says the rest).
    manager = getattr(pool, "_executor_manager_thread", None)
    if manager is not None:
        manager.join(2.0)


def off_this_thread(fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """``fn(*args, **kwargs)`` computed in a worker thread, this one waiting for it.

    For a compiled trial run from the thread that takes Ctrl-C and SIGTERM: in
    compiled code it would not see them until the trial ends (at a huge
    ``time_limit``, hours), while a wait does at once. On an interrupt the
    worker is left to the command line's exit, as :func:`stop` leaves a sweep's.
    Only for code that releases the GIL (the fast engine): a Python rule's own
    ``KeyboardInterrupt`` would otherwise come back here as the user's.
    """
    pool = cf.ThreadPoolExecutor(1, thread_name_prefix="weaverbots")
    try:
        return pool.submit(fn, *args, **kwargs).result()
    finally:
        pool.shutdown(wait=False)


def _as_finished(pool: cf.Executor, tasks: Sequence[Sequence[Chunk]], engine: str,
                 tick: float | None) -> Iterator[list[tuple[Chunk, TrialBatch | dict]]]:
    """Submit every task to ``pool``; yield each one's pairs as it finishes (``[]`` per idle ``tick``).

    Each future announces itself on a queue when done, so a finished task
    costs one queue read: ``concurrent.futures.wait`` on the futures still
    running would visit all of them for every task that finishes (hundreds
    in a study's sweep).
    """
    finished: queue.SimpleQueue = queue.SimpleQueue()
    running: dict[cf.Future, Sequence[Chunk]] = {}
    for task in tasks:
        fut = pool.submit(run_task, _specs(task), engine)
        running[fut] = task
        fut.add_done_callback(finished.put)
    while running:
        try:
            fut = finished.get(timeout=tick)
        except queue.Empty:
            yield []
            continue
        yield list(zip(running.pop(fut), fut.result()))


#: Address schemes a sweep can use; ``tls`` needs the certificates of Dask's config.
SCHEMES = ("tcp", "tls")
_ADDRESS_ALLOWED = "allowed: an address such as tcp://HOST:PORT (or tls://HOST:PORT), e.g. tcp://127.0.0.1:8786"


def check_address(address: Any) -> tuple[str, str, int]:
    """``(scheme, host, port)`` of a scheduler address, or a :class:`SchedulerError` at once.

    Checked without Dask and without the network: the scheme, a host, and a
    port of ASCII digits in 1..65535 (IPv6 hosts in brackets: ``tcp://[::1]:8786``).
    """
    if not isinstance(address, str) or "://" not in address:
        raise SchedulerError(f"scheduler: {address!r} is not allowed; {_ADDRESS_ALLOWED}")
    scheme, rest = address.split("://", 1)
    if scheme not in SCHEMES:
        raise SchedulerError(f"scheduler: {address!r} has the scheme {scheme!r}, which is not allowed; "
                             f"{_ADDRESS_ALLOWED}")
    rest = rest.rstrip("/")
    host, sep, port_text = rest.rpartition(":")
    if not sep or not host or not port_text:
        raise SchedulerError(f"scheduler: {address!r} needs a host and a port; {_ADDRESS_ALLOWED}")
    if host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    if not host or any(c.isspace() or c in "/[]@?#" for c in host) or not host.isascii():
        raise SchedulerError(f"scheduler: {address!r} has the host {host!r}, which is not allowed; {_ADDRESS_ALLOWED}")
    if not (port_text.isascii() and port_text.isdigit() and 1 <= int(port_text) <= 65535):
        raise SchedulerError(f"scheduler: {address!r} has the port {port_text!r}, which is not allowed; "
                             f"allowed: a port in 1..65535, e.g. tcp://127.0.0.1:8786")
    return scheme, host, int(port_text)


#: Loggers whose lines would repeat, as tracebacks, a failure this package reports in one line.
_DASK_LOGGERS = ("distributed", "tornado", "asyncio")


def quiet_dask() -> None:
    """Silence Dask's own log lines: the failure they would describe is reported by us."""
    import logging

    for name in _DASK_LOGGERS:
        logging.getLogger(name).disabled = True
        for child in list(logging.root.manager.loggerDict):
            if child.startswith(name + "."):
                logging.getLogger(child).disabled = True
    # A client that failed half-way complains again when it is collected
    # ("Exception ignored in Client.__del__"): that too is said already.
    previous = sys.unraisablehook

    def hook(unraisable):
        if type(getattr(unraisable, "object", None)).__module__.startswith("distributed") or \
                getattr(getattr(unraisable, "object", None), "__module__", "").startswith("distributed"):
            return
        previous(unraisable)

    sys.unraisablehook = hook


def _unreachable(address: str, timeout: float, reason: str) -> SchedulerError:
    quiet_dask()
    return SchedulerError(f"scheduler: {address!r} is unreachable within {timeout:g} s ({reason[:160]}); "
                          "allowed: the address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786")


def connect(address: str, timeout: float = CONNECT_TIMEOUT):
    """A ``distributed.Client`` on the scheduler at ``address``, or a :class:`SchedulerError` fast.

    A malformed address fails at once (:func:`check_address`); an unreachable
    one within ``timeout`` seconds in all: the port is tried with a plain TCP
    connection first (quick to refuse, bounded when nothing answers), then
    the client gets what is left of the time. Dask's own log lines about the
    failure are silenced; the error says it in one line.

    Parameters
    ----------
    address : str
        ``tcp://HOST:PORT`` of a running ``dask scheduler``.
    timeout : float
        Seconds to wait before giving up.
    """
    import socket
    import time

    scheme, host, port = check_address(address)
    try:
        import distributed
    except ImportError:  # pragma: no cover - dask is a dependency
        raise SchedulerError("scheduler: the dask distributed package is missing; "
                             "install it with `pip install 'dask[distributed]'`") from None
    security = None
    if scheme == "tls":
        import dask

        cfg = dask.config.get("distributed.comm.tls", default={}) or {}
        client_cfg = cfg.get("client", {}) or {}
        if not (cfg.get("ca-file") and client_cfg.get("cert")):
            raise SchedulerError(f"scheduler: {address!r} is a TLS address, but Dask's configuration has no TLS "
                                 "certificates (distributed.comm.tls.ca-file and .client.cert); allowed: tcp://HOST:PORT, "
                                 "or tls:// with those set")
    start = time.monotonic()
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            if scheme == "tcp":
                # A scheduler sends its handshake at once; something else that
                # accepts connections (a proxy, another server) would leave the
                # client waiting far beyond the time promised.
                sock.settimeout(max(0.1, timeout - (time.monotonic() - start)))
                try:
                    hello = sock.recv(256)
                except TimeoutError:
                    raise _unreachable(address, timeout, "something accepts connections there, but no Dask "
                                       "scheduler answers") from None
                if b"compression" not in hello and b"python" not in hello:
                    raise _unreachable(address, timeout, "what answers there is not a Dask scheduler")
    except SchedulerError:
        raise
    except socket.gaierror as exc:
        raise _unreachable(address, timeout, f"unknown host {host!r}: {exc.strerror or exc}") from None
    except TimeoutError:
        raise _unreachable(address, timeout, "no answer") from None
    except OSError as exc:
        raise _unreachable(address, timeout, exc.strerror or str(exc)) from None
    left = max(0.5, timeout - (time.monotonic() - start))
    try:
        return distributed.Client(address, timeout=left, set_as_default=False, security=security)
    except (Exception, MemoryError) as exc:  # whatever the client meets, the scheduler is not usable
        reason = " ".join(str(exc).split()) or type(exc).__name__
        raise _unreachable(address, timeout, reason) from None


def worker_version() -> str:
    """The weaverbots version of the process it runs in (run on Dask workers)."""
    from .. import __version__

    return __version__


def check_cluster(client) -> None:
    """Fail early when the cluster has no workers, or they run another weaverbots.

    A row records the version that computed it; a worker of another version
    could compute other numbers under this version's name.
    """
    from .. import __version__

    try:
        client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
    except (TimeoutError, OSError):
        quiet_dask()
        raise SchedulerError(f"scheduler: {client.scheduler.address!r} has no workers after "
                             f"{CONNECT_TIMEOUT:g} s; allowed: a cluster with at least one worker") from None
    try:
        versions = client.run(worker_version)
    except Exception as exc:  # whatever the workers raise: no usable weaverbots there
        quiet_dask()
        raise SchedulerError(f"scheduler: the workers cannot run weaverbots ({type(exc).__name__}: "
                             f"{' '.join(str(exc).split())[:160]}); allowed: workers with weaverbots "
                             f"{__version__} installed") from None
    other = sorted({v for v in versions.values() if v != __version__})
    if other:
        raise SchedulerError(f"scheduler: workers run weaverbots {', '.join(other)}, this process "
                             f"{__version__}; allowed: workers with the same version")


def worker_rules() -> list[str]:
    """The rules known where it runs (run on Dask workers)."""
    from ..rules import registry

    return registry.names()


def send_rules(client, rules: Sequence[str]) -> None:
    """Make the user's rules among ``rules`` known on the cluster's workers, or fail early.

    Rules from plugin files are sent as a worker plugin; a rule registered in
    this process only cannot be, and is an error before any work is queued.
    """
    from ..rules.plugins import plugins_for, specs

    plugins, unsendable = plugins_for(rules)
    if unsendable:
        raise SchedulerError(
            f"rule: {', '.join(map(repr, unsendable))} is registered in this process only and cannot run on "
            "Dask workers; allowed: the paper's rules, or rules from a plugin file (weaverbots --plugin "
            "FILE.py, or weaverbots.load_plugin), which are sent to the workers")
    if not plugins:
        return
    payload = specs(plugins)
    name = "weaverbots-rules-" + hashlib.blake2b(repr(payload).encode(), digest_size=8).hexdigest()
    try:
        from ._dask_plugin import RulePlugins

        client.register_plugin(RulePlugins(payload), name=name)
    except Exception as exc:  # the plugin's own error on a worker, e.g. an import it needs
        quiet_dask()
        raise SchedulerError(f"plugin: the workers cannot load {', '.join(p.path for p in plugins)} "
                             f"({type(exc).__name__}: {' '.join(str(exc).split())[:160]})") from None
    missing = {r for known in client.run(worker_rules).values() for r in rules if r not in known}
    if missing:
        raise SchedulerError(f"rule: {', '.join(map(repr, sorted(missing)))} is unknown on some workers "
                             "after loading the plugins; allowed: rules the plugin files register")


def run_dask(tasks: Sequence[Sequence[Chunk]], engine: str,
             client) -> Iterator[list[tuple[Chunk, TrialBatch | dict]]]:
    """Run tasks (see :func:`pack`) on a Dask cluster, yielding each task's ``(chunk, result)``
    pairs (see :func:`run_task`) as it finishes.

    Each task has a key naming exactly its computation; if a worker dies, the
    scheduler runs its lost tasks on another (the outcomes are the same,
    whoever computes them).
    """
    import distributed

    by_key: dict[str, Sequence[Chunk]] = {}
    futures = []
    for task in tasks:
        h = hashlib.blake2b(",".join(c.key(engine) for c in task).encode(), digest_size=16)
        key = f"weaverbots-task-{h.hexdigest()}"
        by_key[key] = task
        futures.append(client.submit(run_task, _specs(task), engine, key=key, pure=False, retries=2))
    done = False
    try:
        for fut, batch in distributed.as_completed(futures, loop=client.loop, with_results=True,
                                                   raise_errors=False):
            if fut.status == "error":
                # The task's own error, e.g. a rule that misbehaves (as_completed
                # yields the error's (type, value, traceback) here, not the error).
                raise fut.exception()
            if fut.status != "finished":
                quiet_dask()  # the client's reconnect attempts would say it again, as tracebacks
                raise SchedulerError(
                    f"scheduler: task {fut.key!r} was {fut.status}: the cluster went away mid-sweep; "
                    "points finished so far are in the store (if any): rerun to compute the rest")
            yield list(zip(by_key[fut.key], batch))
            fut.release()
        done = True
    finally:
        if not done:  # an error or an interrupt: do not leave work queued on the cluster
            try:
                client.cancel(futures)
            except Exception:  # the cluster is gone already: nothing left to cancel
                pass
