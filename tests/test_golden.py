"""Regression tests on every number the claims read: each experiment's quick scale, with its
fixed seeds, must reproduce the golden table committed in tests/golden/<name>.csv (its curves,
every record's scalar metrics and the arrays it names) within the experiment's declared
tolerance (see ``GoldenTolerance`` in the experiment module for why that is enough); and the
claims and aggregates must be computable from that file alone, so none of what they read is
left unguarded.

After a deliberate change of behaviour: ``lab golden update NAME`` and commit the new file.
"""

from __future__ import annotations

import pytest

from lab.harness import list_experiments
from lab.harness.golden import check, golden_path, records_from_golden
from lab.harness.stats import InsufficientData

EXPERIMENTS = [e for e in list_experiments()]


def test_every_experiment_has_a_golden_file():
    missing = [e.name for e in EXPERIMENTS if not golden_path(e.name).is_file()]
    assert not missing, f"no golden curves for {missing}; run `lab golden update NAME`"


@pytest.mark.parametrize("experiment", EXPERIMENTS, ids=lambda e: e.name)
def test_quick_curves_match_golden(experiment):
    problems = check(experiment)
    assert not problems, f"{experiment.name}: {len(problems)} value(s) moved:\n" + "\n".join(problems[:20])


@pytest.mark.parametrize("experiment", EXPERIMENTS, ids=lambda e: e.name)
def test_the_claims_and_aggregates_read_only_what_the_golden_file_holds(experiment):
    """Computed from the golden file's records (curves, metrics, the named arrays, nothing
    else), every claim and the aggregates run: a number they read that the golden file lacked
    would raise here (a KeyError naming it), so a regression in it cannot pass the golden test.
    A claim whose test needs more runs than the quick scale has (one seed) raises
    InsufficientData after reading what it tests, and is undecided there."""
    records = records_from_golden(experiment, golden_path(experiment.name))
    for claim in experiment.claims:
        try:
            claim.check(records)
        except InsufficientData:
            pass
        except (KeyError, IndexError) as missing:
            pytest.fail(f"{experiment.name}: claim {claim.id} reads {missing}, which the golden file does not hold "
                        "(add it to the records, or the array to golden_arrays)")
    if experiment.aggregates is not None:
        try:
            experiment.aggregates(records)
        except (KeyError, IndexError) as missing:
            pytest.fail(f"{experiment.name}: the aggregates read {missing}, which the golden file does not hold")
