"""DESIGN.md's layering holds: the import-linter contracts in pyproject.toml (experiments and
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
