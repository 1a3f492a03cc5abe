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
    """A loaded plugin file: its module name, source text and the rules it registered."""

    module: str
    path: str
    source: str
    rules: tuple[str, ...]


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
            if all(r in registry for r in plugin.rules):
                return plugin
            # Some of its rules were unregistered since: load it afresh.
            loaded.remove(plugin)
            sys.modules.pop(module, None)
    before = set(registry.names())
    try:
        execute(module, str(p), source)
    except SyntaxError as exc:
        raise WeaverbotsError(f"plugin: {str(p)!r} is not valid Python (line {exc.lineno}: {exc.msg})") from None
    except WeaverbotsError:
        raise  # e.g. a rule name that is not allowed: its own message says it
    except Exception as exc:
        raise WeaverbotsError(f"plugin: {str(p)!r} failed while being imported ({type(exc).__name__}: "
                              f"{' '.join(str(exc).split())[:160]}); allowed: a file that imports cleanly") from None
    plugin = Plugin(module, str(p), source, tuple(n for n in registry.names() if n not in before))
    loaded.append(plugin)
    return plugin


def plugins_for(rules) -> tuple[list[Plugin], list[str]]:
    """The plugins that registered these rules, and the user's rules no plugin registered."""
    from . import registry

    needed = {r for r in rules if not registry.get(r).builtin}
    found = [p for p in loaded if needed.intersection(p.rules)]
    covered = {r for p in found for r in p.rules}
    return found, sorted(needed - covered)


def execute_all(plugins: list[tuple[str, str, str]]) -> None:
    """Run plugins given as ``(module, path, source)``: a worker's start-up."""
    for module, path, source in plugins:
        execute(module, path, source)


def specs(plugins: list[Plugin]) -> list[tuple[str, str, str]]:
    """Plugins as plain, picklable ``(module, path, source)`` triples."""
    return [(p.module, p.path, p.source) for p in plugins]
