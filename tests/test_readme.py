"""README's results block is what the committed records say: regenerated from full_results'
metrics.json (``lab readme --out full_results``), it must equal the committed block, so a
recompute that moves a number and leaves the README unchanged fails here."""

from __future__ import annotations

from lab.harness.readme import committed_block, results_block
from lab.resources import repository_root


def test_the_readme_results_are_generated_from_the_committed_records():
    root = repository_root()
    assert committed_block(root / "README.md") == results_block(root / "full_results"), (
        "README's results block differs from its records: run `lab readme --out full_results`")
