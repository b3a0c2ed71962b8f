"""Regression tests on learning curves: each experiment's quick scale, with its fixed seeds,
must reproduce the curves committed in tests/golden/<name>.csv within the experiment's
declared tolerance (see ``GoldenTolerance`` in the experiment module for why that is enough).

After a deliberate change of behaviour: ``lab golden update NAME`` and commit the new file.
"""

from __future__ import annotations

import pytest

from lab.harness import list_experiments
from lab.harness.golden import check, golden_path

EXPERIMENTS = [e for e in list_experiments()]


def test_every_experiment_has_a_golden_file():
    missing = [e.name for e in EXPERIMENTS if not golden_path(e.name).is_file()]
    assert not missing, f"no golden curves for {missing}; run `lab golden update NAME`"


@pytest.mark.parametrize("experiment", EXPERIMENTS, ids=lambda e: e.name)
def test_quick_curves_match_golden(experiment):
    problems = check(experiment)
    assert not problems, f"{experiment.name}: {len(problems)} value(s) moved:\n" + "\n".join(problems[:20])
