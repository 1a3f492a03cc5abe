"""A user's rule, called so that whatever goes wrong in it is one error naming the rule, the event, the file and the line.

Every call into a rule that is not weaverbots' own goes through this module:
the registry wraps a rule when it is registered
(:meth:`weaverbots.rules.RuleRegistry.register`), so the engines call the
wrapped object and need no checks of their own, in this process as in a
worker process of a sweep or on a Dask worker (the error pickles):

* a plain rule's ``choose(values, rng, params)``: :class:`UserRule`;
* every event of a rule with memory (``start``, ``choose``, ``join``,
  ``full``, ``others_join``, ``give_up``), its ``compiled``, ``reads`` and
  the memory display of the trial views: :class:`UserMemoryRule`;
* a compiled kernel run inside the fast engine, where no Python frame is
  left to catch it: :func:`running`, around a run of a point.

An exception, ``sys.exit``, a ``MemoryError``, and a ``KeyboardInterrupt``
raised anywhere but the main thread of the main process (where it is the
user's Ctrl-C and stays one) becomes one
:class:`~weaverbots.errors.UserCodeError`; the original is kept as its cause
for ``weaverbots --debug``. What a rule returns is checked here too: a wait
from ``join``, the numbers of a memory display.
"""

from __future__ import annotations

import contextlib
import hashlib
import inspect
import linecache
import math
import multiprocessing
import numbers
import os
import threading
import types
from pathlib import Path
from typing import Any, Mapping

from ..errors import UserCodeError, WeaverbotsError
from .memory import MemoryRule

__all__ = ["UserCode", "UserRule", "UserMemoryRule", "guard", "running", "where", "what"]

#: What the error line says is allowed, per event.
_ALLOWED = {
    "choose": "a rule choose(values, rng, params) that returns an object index",
    "display": "display(memory, params) that returns a dict of names to finite numbers",
    "join": "join(...) that returns a wait in steps (an integer >= 1) or None",
    "kernel": "a kernel that runs without an error on every point",
}


def _at(event: str) -> str:
    return {"display": "in its memory display", "kernel": "in its compiled kernel"}.get(event, f"at its {event} event")


def _first_code(obj) -> Any:
    """The code object a rule's own definition starts at."""
    kernel = getattr(obj, "kernel", None)  # a compiled rule's twin, or a compiled memory rule: the user's kernel
    for candidate in (getattr(kernel, "py_func", None), kernel, getattr(obj, "py_func", None)):
        if isinstance(candidate, types.FunctionType):
            return candidate.__code__
    if isinstance(obj, types.MethodType):
        obj = obj.__func__
    if isinstance(obj, types.FunctionType):
        return obj.__code__
    # a MemoryRule subclass or a callable object: the first method the user's own class defines
    for cls in type(obj).__mro__:
        if cls is object or cls.__module__.startswith("weaverbots."):
            continue
        for name in ("choose", "__call__", "start", "join", "full", "others_join", "give_up", "display"):
            fn = cls.__dict__.get(name)
            if isinstance(fn, types.FunctionType):
                return fn.__code__
    return None


def source_of(obj) -> tuple[str | None, int | None]:
    """``(file, first line)`` of a rule's own code, as far as Python knows them."""
    code = _first_code(obj)
    if code is not None:
        return code.co_filename, code.co_firstlineno
    with contextlib.suppress(TypeError, OSError):
        return inspect.getfile(type(obj)), None
    return None, None


def where(exc: BaseException, path: str | None, fallback: int | None = None) -> str:
    """``FILE, line N``: the deepest frame of the traceback in the user's file ``path``."""
    line = fallback
    tb = exc.__traceback__
    while tb is not None:
        if path is not None and tb.tb_frame.f_code.co_filename == path:
            line = tb.tb_lineno
        tb = tb.tb_next
    if isinstance(exc, SyntaxError) and exc.filename == path and exc.lineno is not None:
        line = exc.lineno
    name = Path(path).name if path else "its code"
    return f"{name}, line {line}" if line is not None else name


def what(exc: BaseException) -> str:
    """What happened, in a few words: ``raised ValueError: ...``, ``called sys.exit(3)``..."""
    if isinstance(exc, SystemExit):
        return f"called sys.exit({exc.code!r})"
    if isinstance(exc, MemoryError):
        return "ran out of memory (MemoryError)"
    text = " ".join(str(exc).split())[:200]
    return f"raised {type(exc).__name__}" + (f": {text}" if text else "")


def _interrupt_is_the_users(exc: BaseException) -> bool:
    """A Ctrl-C (or SIGTERM) reaches the main thread of the main process only; anywhere else,
    a ``KeyboardInterrupt`` was raised by the rule itself."""
    return (isinstance(exc, KeyboardInterrupt) and threading.current_thread() is threading.main_thread()
            and multiprocessing.parent_process() is None)


def code_digest(path: str | None, obj: Any) -> str:
    """A digest of the source file a rule is defined in (its helpers included); a token
    unique to this process when Python has no source for it (nothing stored under it is reused)."""
    lines = linecache.getlines(path) if path else []
    if not lines:
        return f"nosource-{os.getpid()}-{id(obj):x}"
    return hashlib.blake2b("".join(lines).encode("utf-8", "surrogatepass"), digest_size=8).hexdigest()


class UserCode:
    """Where a user's rule lives, and its failures said in one line.

    Parameters
    ----------
    name : str
        The rule's registered name.
    obj : object
        The user's callable or :class:`~weaverbots.rules.memory.MemoryRule`.
    """

    def __init__(self, name: str, obj: Any) -> None:
        self.name = name
        self.path, self.line = source_of(obj)
        self.memory = isinstance(obj, MemoryRule)

    def line_of(self, obj: Any, method: str) -> int | None:
        """The first line of ``obj``'s own ``method``, if the user's code defines it."""
        fn = getattr(type(obj), method, None)
        code = getattr(fn, "__code__", None)
        return code.co_firstlineno if code is not None and code.co_filename == self.path else None

    def failure(self, exc: BaseException, event: str) -> UserCodeError:
        """The error of ``exc`` raised in ``event``."""
        at = _at(event)
        if isinstance(exc, WeaverbotsError):  # e.g. a kernel drawing outside choose: its own words
            said = " ".join(str(exc).split())
            return UserCodeError(f"rule {self.name!r} ({where(exc, self.path, self.line)}), {at}: {said}")
        return UserCodeError(f"rule {self.name!r} ({where(exc, self.path, self.line)}), {at}, {what(exc)}; "
                             f"allowed: {self.allowed(event)} (weaverbots --debug shows the traceback)")

    def refuse(self, event: str, returned: Any, why: str, line: int | None = None,
               verb: str = "returned") -> UserCodeError:
        """The error of a value the rule returned (from code starting at ``line``) that cannot be used."""
        at = _at(event)
        shown = repr(returned)
        shown = shown if len(shown) <= 80 else shown[:77] + "..."
        line = line or self.line
        where_ = (Path(self.path).name if self.path else "its code") + (f", line {line}" if line else "")
        return UserCodeError(f"rule {self.name!r} ({where_}), {at}, {verb} {shown}: {why}; "
                             f"allowed: {self.allowed(event)}")

    def allowed(self, event: str) -> str:
        if event == "choose" and self.memory:
            return "choose(values, rng, params, memory, t) that returns an object index"
        return _ALLOWED.get(event, f"a rule whose {event} runs without an error")

    def call(self, event: str, fn, *args):
        """``fn(*args)``, with any failure of the user's code said as :meth:`failure`."""
        try:
            return fn(*args)
        except UserCodeError:
            raise  # said already, by an inner wrapper
        except BaseException as exc:
            if isinstance(exc, GeneratorExit) or _interrupt_is_the_users(exc):
                raise
            raise self.failure(exc, event) from exc


class UserRule:
    """A user's plain rule: ``choose(values, rng, params)`` through :class:`UserCode`."""

    def __init__(self, name: str, choose) -> None:
        self.choose = choose
        self.code = UserCode(name, choose)
        self.__doc__ = getattr(choose, "__doc__", None)

    @property
    def name(self) -> str:
        return self.code.name

    def __call__(self, values, rng, params):
        return self.code.call("choose", self.choose, values, rng, params)


class _Display:
    """The checks of a memory display: finite numbers by name, the same names for every robot."""

    def __init__(self) -> None:
        self.params = None
        self.keys: tuple | None = None

    def check(self, code: UserCode, shown: Any, params, line: int | None) -> dict[str, float]:
        if not isinstance(shown, Mapping):
            raise code.refuse("display", shown, "not a dict", line)
        out = {}
        for k, v in shown.items():
            if not isinstance(k, str):
                raise code.refuse("display", shown, f"the name {k!r} is not a string", line)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)):
                raise code.refuse("display", shown, f"{k!r} is {v!r}, not a finite number", line)
            out[k] = float(v)
        keys = tuple(out)
        if params is not self.params:
            self.params, self.keys = params, keys
        elif keys != self.keys:
            raise code.refuse("display", shown, f"the names differ from the ones it showed before "
                                                f"({', '.join(self.keys) or 'none'})", line)
        return out


class UserMemoryRule(MemoryRule):
    """A user's rule with memory: every event, ``compiled``, ``reads`` and the memory display through
    :class:`UserCode` (and a wait from ``join``, the numbers of a display, checked)."""

    def __init__(self, name: str, rule: MemoryRule) -> None:
        self.rule = rule
        self.code = UserCode(name, rule)
        self._display = _Display()
        self.__doc__ = getattr(rule, "__doc__", None)

    @property
    def name(self) -> str:
        return self.code.name

    @property
    def size(self) -> int:
        return self.rule.size

    def __getattr__(self, name: str):
        # the rest of the user's object as it is (a compiled rule's kernel, fields...)
        if name in ("rule", "code", "_display") or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.rule, name)

    def start(self, memory, params):
        self.code.call("start", self.rule.start, memory, params)

    def choose(self, values, rng, params, memory, t):
        return self.code.call("choose", self.rule.choose, values, rng, params, memory, t)

    def join(self, memory, occupancy, t, params):
        w = self.code.call("join", self.rule.join, memory, occupancy, t, params)
        if w is not None and (isinstance(w, bool) or not isinstance(w, numbers.Integral) or w < 1):
            raise self.code.refuse("join", w, "a wait must be an integer >= 1 (None: w_time)",
                                   self.code.line_of(self.rule, "join"), verb="set a wait of")
        return w

    def full(self, memory, t, params):
        self.code.call("full", self.rule.full, memory, t, params)

    def others_join(self, memory, occupancy, t, params):
        self.code.call("others_join", self.rule.others_join, memory, occupancy, t, params)

    def give_up(self, memory, occupancy, t, params):
        self.code.call("give_up", self.rule.give_up, memory, occupancy, t, params)

    def compiled(self, params):
        return self.code.call("compiled", self.rule.compiled, params)

    def reads(self):
        return self.code.call("reads", self.rule.reads)

    def display(self, memory, params):
        shown = self.code.call("display", self.rule.display, memory, params)
        return self._display.check(self.code, shown, params, self.code.line_of(self.rule, "display"))


def guard(name: str, choose):
    """``choose`` wrapped for the registry: :class:`UserMemoryRule` for a rule with memory, else :class:`UserRule`."""
    if isinstance(choose, (UserRule, UserMemoryRule)):
        return choose
    if isinstance(choose, MemoryRule):
        return UserMemoryRule(name, choose)
    return UserRule(name, choose)


def user_code(rule) -> UserCode | None:
    """The :class:`UserCode` of a registered rule, or None for weaverbots' own rules."""
    return getattr(rule.choose, "code", None) if not getattr(rule, "shipped", False) else None


@contextlib.contextmanager
def running(rule_name: str):
    """Around a run of a point: an exception that escapes a user's *compiled* kernel
    (inside the fast engine no Python frame of it is left to catch it) is said as
    the rule's, at its ``kernel`` event. Python code of a rule is said by its wrapper already.
    """
    try:
        yield
    except WeaverbotsError:
        raise
    except BaseException as exc:
        if isinstance(exc, GeneratorExit) or _interrupt_is_the_users(exc):
            raise
        from . import registry

        rule = registry._rules.get(rule_name)
        code = user_code(rule) if rule is not None else None
        if code is None or not _is_compiled(rule):
            raise
        raise code.failure(exc, "kernel") from exc


def _is_compiled(rule) -> bool:
    if rule.kernel is not None:
        return True
    inner = getattr(rule.choose, "rule", None)
    return inner is not None and getattr(inner, "kernel", None) is not None
