"""The layering of docs/architecture.md holds: the import-linter contracts in pyproject.toml (experiments and
the CLI over the harness, over the domains, over experts and envs, over lab.sim; learners and
data know no domain, env, simulator or expert; only lab.sim imports mujoco) are all kept."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_import_linter_contracts_are_kept(tmp_path):
    lint = shutil.which("lint-imports", path=str(Path(sys.executable).parent))
    if lint is None:
        pytest.fail("lint-imports is not installed; it is in the [test] extra of pyproject.toml")
    done = subprocess.run([lint, "--no-logo", "--no-cache"], cwd=ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "3 kept, 0 broken" in done.stdout


def _imported_modules(path: Path) -> set[str]:
    import ast

    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            found.add(node.module)
            if node.module == "lab_experiments":  # `from lab_experiments import x` imports module x
                found.update(f"lab_experiments.{alias.name}" for alias in node.names)
    return found


def test_no_experiment_imports_another():
    """Experiments share through ``experiments/_*.py`` helpers or ``lab``, never by importing each
    other: an experiment's whole module is in the fingerprint of every job that imports it, so
    editing one experiment's figure would stale another's records."""
    experiments = sorted(p for p in (ROOT / "experiments").glob("*.py") if not p.name.startswith("_"))
    assert len(experiments) >= 15
    names = {p.stem for p in experiments}
    crossings = {p.name: sorted(m for m in _imported_modules(p)
                                if m.startswith("lab_experiments.") and m.split(".")[1] in names)
                 for p in experiments}
    assert not {name: found for name, found in crossings.items() if found}


def test_the_import_scan_sees_an_experiment_importing_another(tmp_path):
    source = tmp_path / "x.py"
    source.write_text("from lab_experiments import arm_pole, _arm_pole\nimport lab_experiments.slotcar\n")
    assert {"lab_experiments.arm_pole", "lab_experiments._arm_pole", "lab_experiments.slotcar"} <= _imported_modules(source)
