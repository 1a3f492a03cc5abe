"""Plugin files: a user's rules, loadable here and in every worker of a sweep.

A rule registered by a plain ``register_rule`` call exists in this process
only. A rule registered by a *plugin file* (``weaverbots --plugin FILE.py``,
or :func:`load_plugin` from Python) can be sent to the places a sweep runs:
the plugin's source is kept when it is loaded, and spawned worker processes
and Dask workers execute the same source before they compute, so they know
the same rules.
"""

from __future__ import annotations

import hashlib
import inspect
import sys
import types
from dataclasses import dataclass
from pathlib import Path

from ..errors import UserCodeError, WeaverbotsError


@dataclass(frozen=True)
class Plugin:
    """A loaded plugin file: its module name, source text and the rules it registered.

    ``registered`` holds the very :class:`~weaverbots.rules.Rule` objects, so
    that a rule replaced since (by another version of the file, or by hand)
    is not taken for this plugin's.

    Attributes
    ----------
    module : str
        The name it was imported under (from the file's name and a hash of its source).
    path : str
        The file.
    source : str
        Its text, as sent to worker processes and Dask workers.
    registered : tuple of Rule
        The rules it registered.
    """

    module: str
    path: str
    source: str
    registered: tuple = ()

    @property
    def rules(self) -> tuple[str, ...]:
        """The names of the rules it registered."""
        return tuple(r.name for r in self.registered)

    def current(self) -> tuple[str, ...]:
        """The names of its rules that are still the ones it registered."""
        from . import registry

        return tuple(r.name for r in self.registered if r.name in registry and registry.get(r.name) is r)


#: Plugins loaded in this process, in load order.
loaded: list[Plugin] = []


def _module_name(path: Path, source: str) -> str:
    digest = hashlib.blake2b(source.encode(), digest_size=6).hexdigest()
    stem = "".join(c if c.isalnum() else "_" for c in path.stem)
    return f"weaverbots_plugin_{stem}_{digest}"


def _where(exc: BaseException, path: str, fallback: int | None = None) -> str:
    """``FILE, line N``: the deepest frame of the traceback in the user's file."""
    line = fallback
    tb = exc.__traceback__
    while tb is not None:
        if tb.tb_frame.f_code.co_filename == path:
            line = tb.tb_lineno
        tb = tb.tb_next
    if line is None and isinstance(exc, SyntaxError) and exc.filename == path:
        line = exc.lineno
    name = Path(path).name
    return f"{name}, line {line}" if line is not None else name


def _exc_text(exc: BaseException) -> str:
    if isinstance(exc, SystemExit):
        return f"called sys.exit({exc.code!r})"
    text = " ".join(str(exc).split())[:200]
    return f"raised {type(exc).__name__}" + (f": {text}" if text else "")


class UserRule:
    """A plugin's rule, called so that its failures name the rule, the file and the line.

    The engines call a rule as ``choose(values, rng, params)``; an exception
    (or ``sys.exit``) inside the user's code becomes one
    :class:`~weaverbots.errors.UserCodeError`, in this process as in a worker
    process or on a Dask worker (it pickles), with the original kept as its
    cause for ``--debug``.

    Parameters
    ----------
    name : str
        The rule's name.
    choose : callable
        The user's ``choose(values, rng, params)``.
    path : str
        The plugin file it came from.
    """

    def __init__(self, name: str, choose, path: str):
        self.name = name
        self.choose = choose
        self.path = path
        self.__doc__ = getattr(choose, "__doc__", None)
        code = getattr(choose, "__code__", None) or getattr(getattr(choose, "__call__", None), "__code__", None)
        self.line = code.co_firstlineno if code is not None and code.co_filename == path else None

    def __call__(self, values, rng, params):
        try:
            return self.choose(values, rng, params)
        except WeaverbotsError:
            raise
        except (Exception, SystemExit) as exc:
            raise UserCodeError(f"rule {self.name!r} ({_where(exc, self.path, self.line)}) {_exc_text(exc)}; "
                                "allowed: a rule choose(values, rng, params) that returns an object index "
                                "(weaverbots --debug shows the traceback)") from exc


def _check_signature(rule, path: str) -> None:
    """A rule that cannot be called as ``choose(values, rng, params)`` is an error at load time."""
    fn = rule.choose
    if rule.kernel is not None:
        return  # a compiled rule: its kernel's signature is checked when it compiles
    try:
        sig = inspect.signature(fn)
    except (TypeError, ValueError):  # a builtin or C callable: nothing to check
        return
    try:
        sig.bind(None, None, None)
    except TypeError:
        code = getattr(fn, "__code__", None)
        where = f"{Path(path).name}, line {code.co_firstlineno}" if code is not None else Path(path).name
        raise UserCodeError(f"rule {rule.name!r} ({where}) has the signature {getattr(fn, '__name__', 'choose')}"
                            f"{sig}; allowed: choose(values, rng, params)") from None


def _wrap(rule, path: str):
    """Register ``rule`` again with its choose wrapped in :class:`UserRule`."""
    from . import registry

    _check_signature(rule, path)
    # (a kernel given as its own choose was given its Python twin by the registry;
    # a kernel whose result is not an integer is refused by both engines alike)
    return registry.register(rule.name, UserRule(rule.name, rule.choose, path), kernel=rule.kernel,
                             description=rule.description, builtin=False, replace=True)


def execute(module: str, path: str, source: str) -> tuple:
    """Run a plugin's source as module ``module``, once per process.

    Returns the rules it registered (new, or replacing others), each wrapped
    so that its errors name it (:class:`UserRule`). An error of the file's
    own code, ``sys.exit`` included, is one :class:`~weaverbots.errors.UserCodeError`
    naming the file and line.

    Parameters
    ----------
    module : str
        The module name to run it as (:class:`Plugin`'s ``module``).
    path : str
        The file, as its errors name it.
    source : str
        The file's text.
    """
    from . import registry

    if module in sys.modules:
        return ()
    mod = types.ModuleType(module)
    mod.__file__ = path
    sys.modules[module] = mod
    before = {r.name: r for r in registry}
    try:
        exec(compile(source, path, "exec"), mod.__dict__)
    except BaseException as exc:
        del sys.modules[module]
        for r in list(registry):  # what it registered before failing goes too
            if before.get(r.name) is not r:
                if r.name in before:
                    old = before[r.name]
                    registry.register(old.name, old.choose, kernel=old.kernel, description=old.description,
                                      builtin=old.builtin, replace=True)
                else:
                    registry.unregister(r.name)
        if isinstance(exc, KeyboardInterrupt):
            raise
        if isinstance(exc, SyntaxError):
            raise UserCodeError(f"plugin: {str(path)!r} is not valid Python (line {exc.lineno}: {exc.msg}); "
                                "allowed: a Python file") from exc
        if isinstance(exc, WeaverbotsError):
            if not isinstance(exc, UserCodeError):
                raise UserCodeError(f"plugin: {str(path)!r} ({_where(exc, path)}): {exc}") from exc
            raise
        what = (f"called sys.exit({exc.code!r})" if isinstance(exc, SystemExit) else
                f"{type(exc).__name__}: {' '.join(str(exc).split())[:160]}")
        raise UserCodeError(f"plugin: {str(path)!r} failed while being imported ({what}) at {_where(exc, path)}; "
                            "allowed: a file that imports cleanly (weaverbots --debug shows the traceback)") from exc
    try:
        mine = [r for r in list(registry) if before.get(r.name) is not r]
        for r in mine:
            if r.name in before and before[r.name].builtin:
                # a paper rule's name must keep meaning the paper's rule: results
                # stored under it would no longer be the paper's
                old = before[r.name]
                registry.register(old.name, old.choose, kernel=old.kernel, description=old.description,
                                  builtin=True, replace=True)
                raise UserCodeError(f"plugin: {str(path)!r} replaces the paper's rule {r.name!r}; "
                                    "allowed: a rule under a new name")
        return tuple(_wrap(r, path) for r in mine)
    except BaseException:
        del sys.modules[module]
        raise


def load_plugin(path: str | Path) -> Plugin:
    """Import a user's Python file, e.g. one that calls ``register_rule``.

    The rules it registers can then run in worker processes and on Dask
    workers too. Loading the same file again does nothing.

    Parameters
    ----------
    path : str or Path
        The Python file.

    Returns
    -------
    Plugin
        The loaded file and the rules it registered.

    Raises
    ------
    weaverbots.errors.UserCodeError
        When the file is not valid Python, raises or calls ``sys.exit`` while
        it is imported, or registers a rule that cannot be called as
        ``choose(values, rng, params)``: one line naming the file and line.
    """
    from .._io import protect

    p = Path(path)
    if not p.is_file():
        raise WeaverbotsError(f"plugin: {str(p)!r} is not a file; allowed: a Python file")
    try:
        source = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise WeaverbotsError(f"plugin: {str(p)!r} cannot be read ({exc}); allowed: a Python file") from None
    protect(p)
    module = _module_name(p, source)
    for plugin in list(loaded):
        if plugin.module == module:
            if len(plugin.current()) == len(plugin.registered):
                return plugin
            # Some of its rules were unregistered or replaced since: load it afresh.
            loaded.remove(plugin)
            sys.modules.pop(module, None)
    mine = execute(module, str(p), source)
    plugin = Plugin(module, str(p), source, mine)
    loaded.append(plugin)
    return plugin


def plugins_for(rules) -> tuple[list[Plugin], list[str]]:
    """The plugins that registered these rules, and the user's rules no plugin registered.

    Parameters
    ----------
    rules : iterable of str
        Rule names (the paper's and the package's own rules need no plugin).
    """
    from . import registry

    needed = {r for r in rules if not registry.get(r).builtin}
    # A plugin counts for the rules that are still its own (a newer version of
    # a file replaces the older one's); they run in load order, as here.
    found = [p for p in loaded if needed.intersection(p.current())]
    covered = {r for p in found for r in p.current()}
    return found, sorted(needed - covered)


def execute_all(plugins: list[tuple[str, str, str]]) -> None:
    """Run plugins given as ``(module, path, source)``: a worker's start-up.

    Parameters
    ----------
    plugins : list of (str, str, str)
        As :func:`specs` gives them.
    """
    for module, path, source in plugins:
        execute(module, path, source)


def specs(plugins: list[Plugin]) -> list[tuple[str, str, str]]:
    """Plugins as plain, picklable ``(module, path, source)`` triples.

    Parameters
    ----------
    plugins : list of Plugin
        Loaded plugins.
    """
    return [(p.module, p.path, p.source) for p in plugins]
