"""The layering docs/design.md states is the one import-linter checks (pyproject.toml)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _contract_layers() -> list[set[str]]:
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    (layers,) = [c for c in config["contracts"] if c["type"] == "layers"]
    assert layers["containers"] == ["weaverbots"] and layers.get("exhaustive") is True
    return [set(part.strip() for part in re.split(r"[|:]", layer)) for layer in layers["layers"]]


def _table_layers() -> list[set[str]]:
    text = (ROOT / "docs" / "design.md").read_text()
    section = text.split("## Layout of the package", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| (\d+) \| `([\w/.]+)` \|", section, re.M)
    assert rows, "no layer table in docs/design.md"
    out: list[set[str]] = []
    for number, module in rows:
        n = int(number)
        assert n in (len(out), len(out) + 1), f"layers out of order at {module}"
        if n > len(out):
            out.append(set())
        out[-1].add(module.rstrip("/").removesuffix(".py"))
    return out


def test_the_design_documents_layer_table_is_the_checked_one():
    assert _table_layers() == _contract_layers()


def test_every_module_of_the_package_has_a_layer():
    package = ROOT / "src" / "weaverbots"
    modules = {p.stem if p.is_file() else p.name for p in package.iterdir()
               if (p.suffix == ".py" and p.stem != "__init__") or (p / "__init__.py").is_file()}
    assert modules == set().union(*_contract_layers())
