"""The examples run as a new user runs them (README): `lab run slotcar --learner` with the two
learners of examples/my_learners.py, at the quick scale."""

from __future__ import annotations

from pathlib import Path

import pytest

from lab.cli import main

pytest.importorskip("sklearn")
EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


def test_my_learners_are_scored_beside_the_labs_on_the_slotcar(tmp_path, capsys):
    learners = [f"{EXAMPLES / 'my_learners.py'}:LeastSquaresPolicy", f"{EXAMPLES / 'my_learners.py'}:nearest_neighbours"]
    args = ["run", "slotcar", "--quick", "--seeds", "1", "--out", str(tmp_path), "--no-progress", "--learner-window", "2"]
    for spec in learners:
        args += ["--learner", spec]
    assert main(args) == 0
    printed = capsys.readouterr().out
    for row in ("| hsepsr | lab | 1 | ", "| LeastSquaresPolicy | `", "| nearest_neighbours | `"):
        assert row in printed
    report = (tmp_path / "REPORT-slotcar.md").read_text()
    assert "| LeastSquaresPolicy | `" in report and "| ridge | lab | 1 | " in report
    # LeastSquaresPolicy's fit takes DAgger's labels: DAgger ran for it as for the lab's ridge and HSE-PSR
    for learner in ("LeastSquaresPolicy", "nearest_neighbours"):  # both fit DAgger's labels: every column filled
        row = next(line for line in report.splitlines() if line.startswith(f"| {learner} |"))
        assert "—" not in row
        assert row.count("|") == 12  # learner, from, runs and the 8 scores
