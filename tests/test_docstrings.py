"""Every public function and class the API reference shows has its docstring.

The reference (``docs/reference/*.md``) is rendered by mkdocstrings from the
docstrings, which it reads with griffe; these tests read them the same way
(statically, numpy style) and hold every public function, method and class
that a ``::: module`` directive of the reference shows to: a docstring, and,
when it takes parameters, a ``Parameters`` section (or ``Attributes`` for a
dataclass's fields) that names each one. ``mkdocs build --strict`` in
``.ci/run`` then fails on a docstring that names a parameter the signature
does not have. A new public module must appear in the reference (or be listed
here as internal), so that what it offers is documented too.
"""

from __future__ import annotations

import re
from pathlib import Path

import griffe
import pytest

ROOT = Path(__file__).resolve().parent.parent
REFERENCE = ROOT / "docs" / "reference"

#: Files (relative to src/weaverbots) whose docstrings are not yet held to this
#: (none now: the engines and the parameters were completed once their branches
#: merged). ``test_the_files_not_yet_held_still_lack_one`` fails once one listed is
#: complete, so that it leaves this list.
NOT_YET: tuple[str, ...] = ()

#: Modules of the package that are not part of its Python API, and why.
INTERNAL = {
    "weaverbots.cli": "the command line; its reference is docs/cli.md, generated from the Typer app",
    "weaverbots.checks": "checks of counts used by the commands and the engines",
    "weaverbots.limits": "what one command may ask of the machine",
    "weaverbots.dynamics": "the dynamics version, a constant (docs/design.md)",
}

_SECTIONS = {"parameters", "other parameters", "attributes"}


def _directives() -> list[tuple[str, list[str] | None]]:
    """``(module, members or None)`` for every ``::: module`` of the reference."""
    found = []
    for page in sorted(REFERENCE.glob("*.md")):
        lines = page.read_text(encoding="utf-8").splitlines()
        for i, line in enumerate(lines):
            m = re.match(r"^::: ([\w.]+)\s*$", line)
            if not m:
                continue
            members = None
            for follow in lines[i + 1:]:
                if follow.strip() and not follow.startswith(" "):
                    break
                if follow.strip() == "members:":
                    members = []
                elif members is not None and follow.strip().startswith("- "):
                    members.append(follow.strip()[2:])
            found.append((m.group(1), members))
    return found


@pytest.fixture(scope="module")
def package():
    # as mkdocs.yml loads it: a method that overrides a documented one inherits its docstring,
    # and a Sphinx-style ``#:`` comment is its attribute's docstring
    return griffe.load("weaverbots", search_paths=[str(ROOT / "src")], docstring_parser="numpy",
                       extensions=griffe.load_extensions("griffe_inherited_docstrings", "griffe_sphinx"),
                       resolve_aliases=True, resolve_external=False)


def _get(package, path: str):
    return package if path == "weaverbots" else package[path.removeprefix("weaverbots.")]


def _relative(obj) -> str:
    return Path(obj.filepath).resolve().relative_to(ROOT / "src" / "weaverbots").as_posix()


def _named(docstring) -> set[str]:
    """The names a docstring's Parameters / Attributes sections document."""
    names: set[str] = set()
    if docstring is None:
        return names
    for section in docstring.parsed:
        if section.kind.value in _SECTIONS:
            for item in section.value:
                names.update(n.strip().lstrip("*") for n in item.name.split(","))
    return names


def _parameters(function) -> list[str]:
    return [p.name for p in function.parameters if p.name not in ("self", "cls") and not p.name.startswith("_")]


def _problems_of(obj, file_of=_relative) -> list[tuple[str, str, str]]:
    """(object path, its file, what is missing) for one object and its methods."""
    out = []
    if obj.kind.value == "function":
        if obj.docstring is None:
            out.append((obj.path, file_of(obj), "no docstring"))
        else:
            missing = [p for p in _parameters(obj) if p not in _named(obj.docstring)]
            if missing:
                out.append((obj.path, file_of(obj), f"parameters not in its docstring: {missing}"))
    elif obj.kind.value == "class":
        if obj.docstring is None:
            out.append((obj.path, file_of(obj), "no docstring"))
        init = obj.members.get("__init__")
        if "dataclass" in obj.labels:  # its own fields (a base class documents its own)
            wanted = [n for n, m in obj.members.items() if m.kind.value == "attribute" and not n.startswith("_")
                      and "property" not in m.labels
                      and m.annotation is not None and "ClassVar" not in str(m.annotation)]
        elif init is not None and init.kind.value == "function":
            wanted = _parameters(init)
        else:
            wanted = []
        documented = _named(obj.docstring) | (_named(init.docstring) if init is not None else set())
        missing = [p for p in wanted if p not in documented
                   and not (p in obj.members and obj.members[p].docstring is not None)]
        if missing:
            out.append((obj.path, file_of(obj), f"constructor parameters not in its docstring: {missing}"))
        for name, member in obj.members.items():
            if not name.startswith("_") and not member.is_alias and member.kind.value == "function":
                out += _problems_of(member, file_of)
    return out


def _shown(package):
    """Every function and class the reference shows."""
    seen = set()
    for module_path, members in _directives():
        module = _get(package, module_path)
        for name, member in module.members.items():
            if members is not None and name not in members:
                continue
            if members is None and (not member.is_public or member.kind.value == "module"):
                continue
            try:
                target = member.final_target if member.is_alias else member
            except griffe.AliasResolutionError:
                continue  # a name from outside the package
            if target.kind.value in ("function", "class") and target.path not in seen:
                seen.add(target.path)
                yield target


def _all_problems(package):
    return [p for obj in _shown(package) for p in _problems_of(obj)]


def test_the_reference_shows_modules_that_exist(package):
    directives = _directives()
    assert len(directives) >= 20
    for module_path, members in directives:
        module = _get(package, module_path)
        assert module.kind.value == "module", module_path
        for name in members or ():
            assert name in module.members, f"docs/reference: {module_path} has no {name}"


def test_every_public_module_is_in_the_reference_or_internal(package):
    shown = {m for m, _ in _directives()}
    for name, member in package.members.items():
        if member.is_alias or member.kind.value != "module" or name.startswith("_"):
            continue
        path = f"weaverbots.{name}"
        assert path in shown or path in INTERNAL, (
            f"{path} is not in the API reference: add it to a page of docs/reference/ (and the nav of "
            f"mkdocs.yml), or to INTERNAL in this file with the reason")


def test_every_function_and_class_the_reference_shows_has_its_docstring(package):
    problems = [p for p in _all_problems(package) if not p[1].startswith(NOT_YET)]
    assert not problems, "docstrings the API reference needs:\n" + "\n".join(
        f"  {path} ({file}): {what}" for path, file, what in problems)


def test_the_files_not_yet_held_still_lack_one(package):
    problems = _all_problems(package)
    for prefix in NOT_YET:
        assert any(p[1].startswith(prefix) for p in problems), (
            f"{prefix} now has every docstring the reference needs: remove it from NOT_YET")


def test_the_check_finds_what_is_missing():
    """The check itself, on a module made for it: each kind of gap is found, a complete docstring passes."""
    source = '''
from dataclasses import dataclass

def bare(a):
    pass

def no_section(a, b):
    """Text only."""

def partial(a, b):
    """Text.

    Parameters
    ----------
    a : int
        One.
    """

def complete(a, b=1, *rest, **options):
    """Text.

    Parameters
    ----------
    a, b : int
        Two.
    *rest
        More.
    **options
        Named.
    """

@dataclass
class Fields:
    """Text.

    Attributes
    ----------
    x : int
        One.
    """
    x: int
    y: int

class Methods:
    """Text."""
    def method(self, z):
        """Text."""
'''
    with griffe.temporary_visited_module(source, docstring_parser="numpy") as module:
        found = {path.rsplit(".", 1)[-1]: what for obj in module.members.values()
                 for path, _, what in _problems_of(obj, file_of=lambda o: "test")}
    assert set(found) == {"bare", "no_section", "partial", "Fields", "method"}, found
    assert "['b']" in found["partial"] and "['y']" in found["Fields"] and "['z']" in found["method"]

