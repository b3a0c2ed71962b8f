"""The hand-written mutants (``make mutants``) stay applicable: each snippet is in its file
exactly once and each names tests that exist, so the catalogue cannot drift from the code
unnoticed."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools" / "mutants"))

from catalogue import MUTANTS  # noqa: E402


@pytest.mark.parametrize("mutant", MUTANTS, ids=lambda m: m.name)
def test_each_mutant_applies_once_and_changes_the_code(mutant):
    text = (ROOT / mutant.file).read_text(encoding="utf-8")
    assert text.count(mutant.find) == 1, f"{mutant.file} holds {mutant.find!r} {text.count(mutant.find)} times"
    assert mutant.replace != mutant.find
    for test in mutant.tests:
        assert (ROOT / test.split("::")[0]).is_file(), test


def test_the_catalogue_has_at_least_twenty_distinct_mutants():
    assert len(MUTANTS) >= 20 and len({m.name for m in MUTANTS}) == len(MUTANTS)
