"""A griffe extension: the package's Sphinx cross-reference roles as links of the site.

The docstrings say ``:func:`run_sweep```, ``:class:`~weaverbots.params.Params```
or ``:mod:`.render```, as Sphinx reads them. mkdocstrings renders Markdown, in
which such a role would stay as it is typed; this extension rewrites each one,
once the package is loaded, into an autorefs link to the object it names,
resolved in the scope of the docstring's object (as Sphinx would). A name the
reference does not render (a private module) stays code, without a link.
"""

from __future__ import annotations

import re

import griffe

_ROLE = re.compile(r":(?:py:)?(func|class|data|mod|meth|attr|exc|obj|const):`(~?)([.\w]+)(?:\(\))?`")


def _resolve(obj: griffe.Object, name: str) -> str:
    """The full path of ``name`` as seen from ``obj``'s docstring."""
    if name.startswith("weaverbots"):
        return name
    module = obj if obj.is_module else obj.module
    if name.startswith("."):  # relative to the module, then to its package
        for base in (module, module.parent):
            if base is not None and name[1:].split(".")[0] in base.members:
                return f"{base.path}{name}"
        return f"{module.path}{name}"
    head, _, rest = name.partition(".")
    for scope in (obj, *_parents(obj)):
        try:
            return scope.resolve(head) + (f".{rest}" if rest else "")
        except (griffe.NameResolutionError, ValueError, AttributeError):
            continue
    return name


def _parents(obj):
    while obj.parent is not None:
        obj = obj.parent
        yield obj


def _rewrite(obj: griffe.Object) -> None:
    doc = obj.docstring
    if doc is None or ":" not in doc.value:
        return

    def link(m: re.Match) -> str:
        short, name = m.group(2), m.group(3)
        title = name.rsplit(".", 1)[-1] if short else name.lstrip(".")
        if m.group(1) in ("func", "meth"):
            title += "()"
        return f'<autoref identifier="{_resolve(obj, name)}" optional><code>{title}</code></autoref>'

    doc.value = re.sub(r"::$", ":", _ROLE.sub(link, doc.value), flags=re.M)


class SphinxRoles(griffe.Extension):
    """Rewrite the Sphinx roles of every docstring of the package into links."""

    def on_package(self, *, pkg: griffe.Module, **kwargs) -> None:  # noqa: D102
        stack = [pkg]
        while stack:
            obj = stack.pop()
            _rewrite(obj)
            stack.extend(m for m in obj.members.values() if not m.is_alias)
