"""The layering rule: gnep <- ridecharge (model) <- ridecharge.analysis (experiments).

``gnep`` imports nothing from ``ridecharge``; no module of the model imports the
experiment layer ``ridecharge.analysis``, except the command line, which loads its
subcommands lazily by name (``ridecharge/cli.py``).
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def _offenders(folder: Path, forbidden: str, allowed: tuple[Path, ...] = ()) -> list[str]:
    bad = []
    for path in sorted(folder.rglob("*.py")):
        if path in allowed:
            continue
        hits = [m for m in _imports(path) if m == forbidden or m.startswith(forbidden + ".")]
        if hits:
            bad.append(f"{path.relative_to(ROOT)} imports {sorted(hits)}")
    return bad


def test_gnep_knows_nothing_of_ridecharge() -> None:
    assert _offenders(ROOT / "gnep", "ridecharge") == []


def test_the_model_does_not_import_the_experiment_layer() -> None:
    analysis = ROOT / "ridecharge" / "analysis"
    model_files = [p for p in (ROOT / "ridecharge").rglob("*.py") if analysis not in p.parents]
    bad = []
    for path in model_files:
        hits = [m for m in _imports(path) if m.startswith("ridecharge.analysis")]
        if hits:
            bad.append(f"{path.relative_to(ROOT)} imports {sorted(hits)}")
    assert bad == []


def test_the_rule_catches_an_import(tmp_path: Path) -> None:
    (tmp_path / "m.py").write_text("from ridecharge.analysis.sweep import run_sweep\n")
    assert _imports(tmp_path / "m.py") == {"ridecharge.analysis.sweep"}
