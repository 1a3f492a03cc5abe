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
import sys
import types
from dataclasses import dataclass
from pathlib import Path

from ..errors import WeaverbotsError


@dataclass(frozen=True)
class Plugin:
    """A loaded plugin file: its module name, source text and the rules it registered.

    ``registered`` holds the very :class:`~weaverbots.rules.Rule` objects, so
    that a rule replaced since (by another version of the file, or by hand)
    is not taken for this plugin's.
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


def execute(module: str, path: str, source: str) -> None:
    """Run a plugin's source as module ``module``, once per process."""
    if module in sys.modules:
        return
    mod = types.ModuleType(module)
    mod.__file__ = path
    sys.modules[module] = mod
    try:
        exec(compile(source, path, "exec"), mod.__dict__)
    except BaseException:
        del sys.modules[module]
        raise


def load_plugin(path: str | Path) -> Plugin:
    """Import a user's Python file, e.g. one that calls ``register_rule``.

    The rules it registers can then run in worker processes and on Dask
    workers too. Loading the same file again does nothing.
    """
    from . import registry

    p = Path(path)
    if not p.is_file():
        raise WeaverbotsError(f"plugin: {str(p)!r} is not a file; allowed: a Python file")
    try:
        source = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise WeaverbotsError(f"plugin: {str(p)!r} cannot be read ({exc}); allowed: a Python file") from None
    module = _module_name(p, source)
    for plugin in list(loaded):
        if plugin.module == module:
            if len(plugin.current()) == len(plugin.registered):
                return plugin
            # Some of its rules were unregistered or replaced since: load it afresh.
            loaded.remove(plugin)
            sys.modules.pop(module, None)
    before = {r.name: r for r in registry}
    try:
        execute(module, str(p), source)
    except SyntaxError as exc:
        raise WeaverbotsError(f"plugin: {str(p)!r} is not valid Python (line {exc.lineno}: {exc.msg})") from None
    except WeaverbotsError:
        raise  # e.g. a rule name that is not allowed: its own message says it
    except Exception as exc:
        raise WeaverbotsError(f"plugin: {str(p)!r} failed while being imported ({type(exc).__name__}: "
                              f"{' '.join(str(exc).split())[:160]}); allowed: a file that imports cleanly") from None
    mine = tuple(r for r in registry if before.get(r.name) is not r)  # new, or replaced by this file
    plugin = Plugin(module, str(p), source, mine)
    loaded.append(plugin)
    return plugin


def plugins_for(rules) -> tuple[list[Plugin], list[str]]:
    """The plugins that registered these rules, and the user's rules no plugin registered."""
    from . import registry

    needed = {r for r in rules if not registry.get(r).builtin}
    # A plugin counts for the rules that are still its own (a newer version of
    # a file replaces the older one's); they run in load order, as here.
    found = [p for p in loaded if needed.intersection(p.current())]
    covered = {r for p in found for r in p.current()}
    return found, sorted(needed - covered)


def execute_all(plugins: list[tuple[str, str, str]]) -> None:
    """Run plugins given as ``(module, path, source)``: a worker's start-up."""
    for module, path, source in plugins:
        execute(module, path, source)


def specs(plugins: list[Plugin]) -> list[tuple[str, str, str]]:
    """Plugins as plain, picklable ``(module, path, source)`` triples."""
    return [(p.module, p.path, p.source) for p in plugins]
