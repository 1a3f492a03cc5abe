"""What the documentation states and the code can check, kept in step with the code.

The README and docs/*.md name files, modules and their attributes, command
lines and their options, the parameters with their defaults, constants and
the exit statuses. Each such statement is checked here against the code
(``tests/test_layers.py`` does the same for the layer table), so that a
rename, a new default or a removed option fails a test instead of leaving a
page that is no longer true.
"""

from __future__ import annotations

import importlib
import inspect
import pkgutil
import re
import shlex
from pathlib import Path

import pytest

import weaverbots
from weaverbots.cli import click_command

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "src" / "weaverbots"
#: The README, CONTRIBUTING.md and every page of the site (docs/, its tutorials and concepts too).
DOCS = [ROOT / "README.md", ROOT / "CONTRIBUTING.md", *sorted((ROOT / "docs").rglob("*.md"))]
#: Pages the site's build generates (docs/_ext/hooks.py), which links may name.
GENERATED = {ROOT / "docs" / "cli.md"}


def _text(path: Path) -> str:
    return path.read_text(encoding="utf-8")


def _spans(text: str) -> list[str]:
    """Inline code spans and the lines of fenced code blocks."""
    blocks = re.findall(r"^```[^\n]*\n(.*?)^```", text, re.M | re.S)
    rest = re.sub(r"^```[^\n]*\n.*?^```", "", text, flags=re.M | re.S)
    return [line for b in blocks for line in b.splitlines()] + re.findall(r"`([^`\n]+)`", rest)


def _modules() -> dict[str, list[str]]:
    """Last name of every module of the package -> the modules' full names."""
    out: dict[str, list[str]] = {}
    for info in pkgutil.walk_packages(weaverbots.__path__, "weaverbots."):
        out.setdefault(info.name.rsplit(".", 1)[1], []).append(info.name)
    return out


# --- files --------------------------------------------------------------------------------

#: Folders a path in the docs may start with to mean a file of this repository.
_REPO_DIRS = ("src/", "bench/", "tests/", "docs/", ".ci/")
#: Files of the user's that the pages use as examples (plugins).
_EXAMPLES = {"myrules.py", "rules.py", "FILE.py"}


def _file_exists(name: str) -> bool:
    if name.startswith(_REPO_DIRS) or name in ("README.md", "CONTRIBUTING.md", "pyproject.toml"):
        return (ROOT / name).exists()
    # relative to the package (engines/fast.py), or a module's bare file name (tracefile.py)
    return (PACKAGE / name).exists() or any(PACKAGE.rglob(name))


def _named_files(text: str) -> set[str]:
    names = set(re.findall(r"\]\(([\w./-]+\.md)\)", text))  # links
    for span in _spans(text):
        for token in re.findall(r"[\w./-]+", span):
            token = token.rstrip(".")
            if (token.endswith(".py") and token not in _EXAMPLES) or token.startswith(_REPO_DIRS):
                names.add(token)
    return names


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_file_a_page_names_exists(doc):
    if not doc.exists():
        pytest.skip(f"{doc.name} does not exist")
    base = doc.parent
    missing = [n for n in sorted(_named_files(_text(doc)))
               if not (_file_exists(n) or (n.endswith(".md") and ((base / n).exists()
                                                                  or (base / n).resolve() in GENERATED)))]
    assert not missing, f"{doc.name} names files that do not exist: {missing}"


# --- modules and their attributes ----------------------------------------------------------

_FILE_SUFFIXES = {"py", "md", "toml", "json", "csv", "png", "svg", "pdf", "gif", "mp4", "html", "sqlite",
                  "sqlite3", "parquet", "c", "h", "ino", "txt"}


def _resolves(dotted: str, modules: dict[str, list[str]]) -> bool | None:
    """True/False for ``module.attr`` of this package; None when it names something else."""
    parts = dotted.split(".")
    if parts[0] == "weaverbots":
        for i in range(len(parts), 0, -1):  # the longest importable prefix
            try:
                module = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            return _walk(module, parts[i:])
    heads = modules.get(parts[0])
    if not heads:
        return None  # np.random, res.best: not a module of the package
    return any(_walk(importlib.import_module(h), parts[1:]) for h in heads)


def _arguments() -> dict[str, type]:
    """What ``params`` and ``rng`` also mean on a page: the arguments a rule is handed."""
    from weaverbots.params import Params
    from weaverbots.rng import TrialRandom

    return {"weaverbots.params": Params, "weaverbots.rng": TrialRandom}


def _walk(obj, names: list[str]) -> bool:
    for i, name in enumerate(names):
        if hasattr(obj, name):
            obj = getattr(obj, name)
        elif i == 0 and getattr(obj, "__name__", "") in _arguments():
            # params.alpha, rng.below: the Params or TrialRandom a rule is handed
            return _walk(_arguments()[obj.__name__], names) or name in getattr(
                _arguments()[obj.__name__], "__dataclass_fields__", {})
        else:
            return False
    return True


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_module_attribute_a_page_names_exists(doc):
    if not doc.exists():
        pytest.skip(f"{doc.name} does not exist")
    modules = _modules()
    wrong = []
    for span in _spans(_text(doc)):
        for dotted in re.findall(r"(?<![\w/.])([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)+)(?![\w/])", span):
            if dotted.rsplit(".", 1)[1] in _FILE_SUFFIXES:
                continue
            if _resolves(dotted, modules) is False:
                wrong.append(dotted)
    assert not wrong, f"{doc.name} names what the package does not have: {sorted(set(wrong))}"


# --- command lines ------------------------------------------------------------------------


def _options(cmd) -> set[str]:
    return {o for p in cmd.params for o in getattr(p, "opts", ()) + getattr(p, "secondary_opts", [])}


def _command_lines(text: str) -> list[list[str]]:
    """Every ``weaverbots ...`` command line of the page, as words (comments and prompts dropped)."""
    lines = []
    for span in _spans(text):
        for m in re.finditer(r"(?:^|[\s/$])weaverbots((?: [^#`]*)?)", span):
            words = m.group(1).replace("\\", " ").replace("...", " ").split()
            lines.append([w for w in words if w != "|" and not w.startswith("#")])
    return lines


def test_every_command_line_in_the_docs_runs_on_the_app():
    app = click_command()
    root = _options(app)
    seen = 0
    for doc in DOCS:
        if not doc.exists():
            continue
        for words in _command_lines(_text(doc)):
            while words and words[0] in root:  # root options come before the command
                words = words[2:] if words[0] == "--plugin" else words[1:]
            if not words or words[0] in ("as",) or words[0].isupper():  # `import weaverbots as wb`, COMMAND
                continue
            assert words[0] in app.commands, f"{doc.name}: 'weaverbots {' '.join(words)}' names no command"
            cmd = app.commands[words[0]]
            flags = [w.split("=", 1)[0] for w in words if w.startswith("--")]
            unknown = [f for f in flags if f not in _options(cmd) | {"--help"}]
            assert not unknown, f"{doc.name}: 'weaverbots {' '.join(words)}': {unknown} not options of {words[0]}"
            seen += 1
    assert seen >= 15


def test_every_option_a_page_names_is_an_option_of_a_command():
    app = click_command()
    every = _options(app).union(*(_options(c) for c in app.commands.values()))
    for doc in DOCS:
        if not doc.exists():
            continue
        named = set(re.findall(r"`(--[a-z][a-z-]*)", _text(doc)))
        assert named <= every, f"{doc.name} names options no command has: {sorted(named - every)}"


def test_a_default_a_page_gives_an_option_is_its_default():
    """``--batch`` (8): the option's default in every command that has it."""
    app = click_command()
    found = 0
    for doc in DOCS:
        for flag, value in re.findall(r"`(--[a-z-]+)` \((\d+)\)", _text(doc)):
            for cmd in app.commands.values():
                for p in cmd.params:
                    if flag in getattr(p, "opts", ()):
                        assert str(p.default) == value, (doc.name, cmd.name, flag, p.default, value)
                        found += 1
    assert found >= 2


# --- parameters ---------------------------------------------------------------------------


def _parameter_table() -> dict[str, str]:
    text = _text(ROOT / "docs" / "parameters.md")
    out = {}
    for names, default in re.findall(r"^\| (`[^|]+`) \| [^|]+ \|([^|]*)\|$", text, re.M):
        default = default.strip()
        keys = re.findall(r"`(\w+)`", names)
        values = [v.strip() for v in default.split(",")] if "," in default else [default.strip()] * len(keys)
        assert len(values) == len(keys), names
        out.update(zip(keys, values))
    return out


def test_the_parameter_table_of_docs_parameters_md_is_params():
    from weaverbots.params import ADDED, defaults, names

    table = _parameter_table()
    assert set(table) == set(names())
    for name, default in defaults().items():
        shown = {True: "true", False: "false"}.get(default, default) if isinstance(default, bool) else default
        if isinstance(default, (int, float)) and not isinstance(default, bool):
            assert float(table[name]) == float(default), (name, table[name], default)
        else:
            assert table[name] == f"`{shown}`" or table[name] == str(shown), (name, table[name], default)
    for name in set(names()) - set(defaults()):
        assert not table[name] or table[name] == "from the scenario", name
    # docs/adaptive.md: the adaptive rules' parameters are in params.ADDED
    adaptive = _text(ROOT / "docs" / "adaptive.md")
    assert "params.ADDED" in adaptive
    for name in ("tune_step", "fail_growth", "wait_base", "wait_gamma"):
        assert name in ADDED and f"`{name}`" in adaptive


# --- constants and exit statuses ----------------------------------------------------------


def _default(command: str, flag: str) -> str:
    (param,) = [p for p in click_command().commands[command].params if flag in p.opts]
    return str(param.default)


def _constants():
    from weaverbots import dynamics
    from weaverbots.experiments import execution, keeper
    from weaverbots.reproduce.claims import CLAIMS
    from weaverbots.scenarios import builtin_scenarios

    # (page, the sentence as it stands, with {} where the value is, the value in the code)
    return [
        ("docs/design.md", "of at most {} trials", f"{execution.CHUNK_TRIALS:,}"),
        ("docs/design.md", "`COMMIT_INTERVAL` ({} s)", f"{keeper.COMMIT_INTERVAL:g}"),
        ("docs/design.md", "The dynamics version (`dynamics.py`, now {})", str(dynamics.DYNAMICS_VERSION)),
        ("docs/parameters.md", "`trials` (default {})", _default("sweep", "--trials")),
        ("docs/parameters.md", "`seed` (default {})", _default("sweep", "--seed")),
        ("docs/reproduction.md", "judges {} claims of the", str(len(CLAIMS))),
        ("docs/usage.md", "The {} scenarios of the paper are built in", ["zero", "one", "two", "three", "four", "five",
                                                             "six"][len(builtin_scenarios())]),
    ]


@pytest.mark.parametrize("page, sentence, value", _constants(), ids=lambda v: str(v)[:30])
def test_a_constant_a_page_states_is_the_codes(page, sentence, value):
    text = " ".join(_text(ROOT / page).split())
    pattern = re.escape(sentence).replace(r"\{\}", r"([\w.,]+)")
    m = re.search(pattern, text)
    assert m, f"{page} no longer says {sentence!r}"
    assert m.group(1) == value, f"{page}: {sentence.format(m.group(1))!r}, but the code has {value}"


def test_the_hostile_corpus_is_as_large_as_docs_errors_md_says():
    import test_hostile

    m = re.search(r"runs about (\d+) such inputs", " ".join(_text(ROOT / "docs" / "errors.md").split()))
    assert m and abs(int(m.group(1)) - len(test_hostile.CASES)) <= 0.1 * len(test_hostile.CASES)


def test_the_exit_statuses_docs_errors_md_lists_are_the_ones_main_returns():
    import weaverbots.cli as cli

    table = re.findall(r"^\| (\d+) +\|", _text(ROOT / "docs" / "errors.md"), re.M)
    returned = re.findall(r"\breturn (\d+)\b", inspect.getsource(cli._run))
    assert set(map(int, table)) == set(map(int, returned)) | {0}


# --- the README's examples ----------------------------------------------------------------


def _readme_examples():
    """``("console", command, shown)`` for each ``$ weaverbots`` line of the README's console
    blocks and ``("python", code, shown)`` for each Python block a ``text`` block (its output)
    follows. (The pages of the site run their examples while it is built.)"""
    text = _text(ROOT / "README.md")
    blocks = re.findall(r"^```(\w*)\n(.*?)^```\n", text, re.M | re.S)
    out = []
    for i, (lang, body) in enumerate(blocks):
        if lang == "console":
            for chunk in re.split(r"^\$ ", body, flags=re.M)[1:]:
                command, _, shown = chunk.partition("\n")
                out.append(("console", command, shown))
        elif lang == "python" and i + 1 < len(blocks) and blocks[i + 1][0] == "text":
            out.append(("python", body, blocks[i + 1][1]))
    return out


def test_the_readme_shows_examples_run_here():
    assert [kind for kind, _, _ in _readme_examples()].count("console") >= 3
    assert [kind for kind, _, _ in _readme_examples()].count("python") >= 2


@pytest.mark.parametrize("kind, code, shown", _readme_examples(), ids=lambda v: str(v).split("\n")[0][:40])
@pytest.mark.slow
def test_a_readme_example_prints_what_the_readme_shows(kind, code, shown, tmp_path, monkeypatch, capsys):
    from weaverbots.cli import _common, main

    monkeypatch.chdir(tmp_path)
    if kind == "console":
        monkeypatch.setattr(_common.console, "_width", 110)  # the README's tables, as a terminal shows them
        words = shlex.split(code)
        assert words[0] == "weaverbots"
        status = main(words[1:])
        printed = capsys.readouterr()
        printed = printed.out + printed.err
        assert status == (2 if "error:" in shown else 0), printed
    else:
        registered = set(weaverbots.rules.names())
        try:
            exec(compile(code, "README.md", "exec"), {})
        finally:
            for name in set(weaverbots.rules.names()) - registered:
                weaverbots.rules.unregister(name)
        printed = capsys.readouterr().out
    assert [line.rstrip() for line in printed.strip("\n").splitlines()] == \
        [line.rstrip() for line in shown.strip("\n").splitlines()]
