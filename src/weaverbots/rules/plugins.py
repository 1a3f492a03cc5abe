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


def _check_signature(rule, path: str) -> None:
    """A rule that cannot be called as ``choose(values, rng, params)`` is an error at load time."""
    from .usercode import UserRule

    if rule.kernel is not None or not isinstance(rule.choose, UserRule):
        return  # a compiled rule (its kernel's signature is checked when it compiles), or one with memory
    fn = rule.choose.choose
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


def execute(module: str, path: str, source: str) -> tuple:
    """Run a plugin's source as module ``module``, once per process.

    Returns the rules it registered (new, or replacing others of its user's);
    the registry wraps each (:mod:`weaverbots.rules.usercode`), and here each
    gets the plugin's identity (its file name and a digest of its source) for
    the results store. An error of the file's own code, ``sys.exit``
    included, is one :class:`~weaverbots.errors.UserCodeError` naming the
    file and line; so is a rule that replaces one of weaverbots' own.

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
    from .usercode import what, where

    if module in sys.modules:
        return ()
    mod = types.ModuleType(module)
    mod.__file__ = path
    sys.modules[module] = mod
    before = registry.snapshot()
    try:
        exec(compile(source, path, "exec"), mod.__dict__)
        mine = [r for r in list(registry) if before.get(r.name) is not r]
        for r in mine:
            _check_signature(r, path)
    except BaseException as exc:
        del sys.modules[module]
        registry.restore(before)  # what it registered before failing goes too
        if isinstance(exc, KeyboardInterrupt):
            raise
        if isinstance(exc, SyntaxError):
            raise UserCodeError(f"plugin: {str(path)!r} is not valid Python (line {exc.lineno}: {exc.msg}); "
                                "allowed: a Python file") from exc
        if isinstance(exc, WeaverbotsError):
            if not isinstance(exc, UserCodeError):
                raise UserCodeError(f"plugin: {str(path)!r} ({where(exc, path)}): {exc}") from exc
            raise
        said = what(exc)
        if said.startswith("raised "):
            said = said[len("raised "):]
        raise UserCodeError(f"plugin: {str(path)!r} failed while being imported ({said}) at {where(exc, path)}; "
                            "allowed: a file that imports cleanly (weaverbots --debug shows the traceback)") from exc
    identity = f"plugin {Path(path).name}:{hashlib.blake2b(source.encode(), digest_size=8).hexdigest()}"
    return tuple(registry.set_identity(r.name, identity) for r in mine)


def load_plugin(path: str | Path) -> Plugin:
    """Import a user's Python file, e.g. one that calls ``register_rule``.

    The rules it registers can then run in worker processes and on Dask
    workers too; whatever fails in them is said as theirs
    (:mod:`weaverbots.rules.usercode`). Loading the same file again does nothing.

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
        ``choose(values, rng, params)``, or one named as one of weaverbots' own
        rules (the paper's four and the adaptive ones): one line naming the file and line.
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
        Rule names (weaverbots' own rules need no plugin).
    """
    from . import registry

    needed = {r for r in rules if not registry.get(r).shipped}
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
