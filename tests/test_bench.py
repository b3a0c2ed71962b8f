"""lab bench: side-by-side timing, headline validation and targets, metrics.json / REPORT.md,
README's generated block, and the policy-learner and sweep benchmarks at tiny sizes. No speed
is asserted."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lab.harness import bench
from lab.harness.bench import (
    README_END,
    README_START,
    Benchmark,
    list_benchmarks,
    meets_target,
    repeats_for,
    replace_readme_section,
    run_benchmarks,
    side_by_side,
    validate_headline,
)

ROOT = Path(__file__).resolve().parent.parent


def _entry(**overrides):
    return {"value": 1.2, "min": 1.0, "max": 1.5, "target": "<= 1.5", "unit": "x", "note": "a note"} | overrides


def test_side_by_side_reports_median_min_max_and_per_round_ratios():
    calls = []
    timing = side_by_side({"a": lambda: calls.append("a"), "b": lambda: calls.append("b")}, repeats=3, warmup=1)
    assert calls == ["a", "b"] * 4  # interleaved, warm-up round first
    for key in ("median_s", "min_s", "max_s"):
        assert set(timing[key]) == {"a", "b"}
    for name in "ab":
        assert timing["min_s"][name] <= timing["median_s"][name] <= timing["max_s"][name]
        assert len(timing["times_s"][name]) == 3
    assert timing["ratio_to_a"]["a"] == 1.0 and timing["repeats"] == 3
    rounds = timing["round_ratio_to_a"]
    assert rounds["a"] == {"median": 1.0, "min": 1.0, "max": 1.0}
    assert rounds["b"]["min"] <= rounds["b"]["median"] <= rounds["b"]["max"]
    expected = sorted(b / a for a, b in zip(timing["times_s"]["a"], timing["times_s"]["b"]))
    assert rounds["b"]["min"] == expected[0] and rounds["b"]["median"] == expected[1]


def test_self_timed_candidates_report_their_own_times():
    """A self-timed candidate's time is what it returns (its set-up left out), not the call's."""
    timing = side_by_side({"a": lambda: 2.0, "b": lambda: 0.5}, repeats=3, warmup=1, self_timed=True)
    assert timing["times_s"] == {"a": [2.0] * 3, "b": [0.5] * 3}
    assert timing["ratio_to_a"]["b"] == 0.25
    with pytest.raises(ValueError, match="'b' returned None"):
        side_by_side({"a": lambda: 1.0, "b": lambda: None}, repeats=1, warmup=0, self_timed=True)


def test_full_mode_needs_five_repeats(monkeypatch):
    assert repeats_for(True) == 1 and repeats_for(False) == bench.MIN_REPEATS == 5
    with pytest.raises(ValueError, match="at least 5"):
        repeats_for(False, full=3)
    side_by_side({"a": lambda: None}, repeats=2, warmup=0)  # quick (outside run_benchmarks): allowed
    monkeypatch.setattr(bench, "_FULL_RUN", True)
    with pytest.raises(ValueError, match="at least 5 interleaved repeats, got 2"):
        side_by_side({"a": lambda: None}, repeats=2, warmup=0)
    side_by_side({"a": lambda: None}, repeats=5, warmup=0)


@pytest.mark.parametrize("value, target, expected", [
    (1.5, "<= 1.5", True), (1.51, "<= 1.5", False),
    (1.5, "< 1.5", False), (1.49, "<1.5", True),
    (10.0, ">= 10", True), (9.99, ">= 10", False),
    (0.9, "> 0.9", False), (0.91, ">0.9", True),
    (0.3, "<= 0.33", True), (-1.0, "> -2e0", True),
    (3.0, None, None),
])
def test_meets_target_for_each_operator(value, target, expected):
    assert meets_target(value, target) is expected
    if target is not None:
        checked = validate_headline("b", {"m": _entry(value=value, min=value, max=value, target=target)})
        assert checked["m"]["meets_target"] is expected and checked["m"]["benchmark"] == "b"


@pytest.mark.parametrize("entry, message", [
    ({k: v for k, v in _entry().items() if k != "unit"}, r"'speed': missing field\(s\) \['unit'\]"),
    (_entry(value=float("nan")), "field 'value' must be a finite number"),
    (_entry(min="1.0"), "field 'min' must be a finite number"),
    (_entry(max=True), "field 'max' must be a finite number"),
    (_entry(value=2.0), "'min' <= 'value' <= 'max' do not hold"),
    (_entry(target="== 1"), "field 'target': target must be an operator"),
    (_entry(target="<= fast"), "field 'target'"),
    (_entry(target=1.5), "field 'target'"),
    (_entry(note=None), "field 'note' must be a string"),
    (_entry(colour="red"), r"unknown field\(s\) \['colour'\]"),
    (3.0, "'speed' must be a dict"),
])
def test_a_malformed_headline_entry_is_rejected_naming_benchmark_and_field(entry, message):
    with pytest.raises(ValueError, match=message) as info:
        validate_headline("my-bench", {"speed": entry})
    assert "benchmark 'my-bench'" in str(info.value)


def test_headline_must_be_a_dict_of_identifier_metrics():
    with pytest.raises(ValueError, match="benchmark 'b': headline must be a dict"):
        validate_headline("b", [1, 2])
    with pytest.raises(ValueError, match="identifiers"):
        validate_headline("b", {"not a name": _entry()})
    validate_headline("b", {"env_step_ratio_raw[lab/CartPole-v0]": _entry()})  # qualified by what was measured
    validate_headline("b", {"render_ratio_raw[lab/CartPole-v0:camera=side]": _entry()})
    with pytest.raises(ValueError, match="identifiers"):
        validate_headline("b", {"ratio[has space]": _entry()})


def test_run_benchmarks_collects_headlines_and_records_failures(tmp_path, monkeypatch):
    list_benchmarks()  # load the real ones first, then add fakes beside them
    monkeypatch.setitem(bench._BENCHMARKS, "fake-ok", Benchmark("fake-ok", "works", lambda quick: {
        "rounds": 1, "headline": {"fake_ratio": _entry(), "fake_rate": _entry(value=5.0, min=4.0, max=6.0,
                                                                             target=">= 10", unit="1/s")}}))
    monkeypatch.setitem(bench._BENCHMARKS, "fake-bad", Benchmark("fake-bad", "malformed", lambda quick: {
        "headline": {"broken": _entry(target="about 1")}}))
    metrics = run_benchmarks(tmp_path, quick=True, names=["fake-ok", "fake-bad"])
    on_disk = json.loads((tmp_path / "bench" / "metrics.json").read_text())
    assert on_disk["headline"] == metrics["headline"]
    assert set(on_disk["headline"]) == {"fake_ratio", "fake_rate"}
    assert on_disk["headline"]["fake_ratio"]["meets_target"] is True
    assert on_disk["headline"]["fake_rate"]["meets_target"] is False
    assert on_disk["benchmarks"]["fake-ok"]["measurements"] == {"rounds": 1}
    assert on_disk["failed"] == ["fake-bad"]
    assert "benchmark 'fake-bad': headline 'broken': field 'target'" in on_disk["benchmarks"]["fake-bad"]["error"]
    assert on_disk["command"] == f"lab bench --quick fake-ok fake-bad --out {tmp_path}"
    report = (tmp_path / "bench" / "REPORT.md").read_text()
    assert "| `fake_ratio` | 1.2 x | [1, 1.5] | <= 1.5 | yes |" in report
    assert "| `fake_rate` | 5 1/s | [4, 6] | >= 10 | **no** |" in report
    assert on_disk["command"] in report and "fake-bad" in report and "mujoco" in report
    # A metric two benchmarks both report is an error of the second.
    monkeypatch.setitem(bench._BENCHMARKS, "fake-dup", Benchmark("fake-dup", "dup", lambda quick: {
        "headline": {"fake_ratio": _entry()}}))
    metrics = run_benchmarks(tmp_path, quick=True, names=["fake-ok", "fake-dup"])
    assert metrics["failed"] == ["fake-dup"] and "already reported by ['fake-ok']" in metrics["benchmarks"]["fake-dup"]["error"]


def test_readme_rewrite_replaces_only_the_marked_block(tmp_path):
    before, after = "# Title\n\nintro\n\n## Performance\n\n", "\n\n## Next\n\ntail text\n"
    text = before + README_START + "\nold table\n" + README_END + after
    new = replace_readme_section(text, README_START + "\nnew table\n" + README_END)
    assert new == before + README_START + "\nnew table\n" + README_END + after
    with pytest.raises(ValueError, match="no <!-- bench:start -->"):
        replace_readme_section("no markers here", "x")
    with pytest.raises(ValueError, match="more than one"):
        replace_readme_section(text + text, "x")
    # The whole path: metrics.json -> README block, and the project README has exactly one block.
    metrics = {"quick": False, "command": "lab bench", "started": "now", "failed": [], "versions": {"lab": "0"},
               "machine": {"cpus": 2}, "headline": validate_headline("b", {"speed": _entry()})}
    (tmp_path / "metrics.json").write_text(json.dumps(metrics))
    readme = tmp_path / "README.md"
    readme.write_text(text)
    bench.update_readme(readme, tmp_path / "metrics.json")
    rewritten = readme.read_text()
    assert rewritten.startswith(before) and rewritten.endswith(after) and "old table" not in rewritten
    assert "| `speed` | 1.2 x | [1, 1.5] | <= 1.5 | yes | a note |" in rewritten and "make bench" in rewritten
    project = (ROOT / "README.md").read_text()
    assert project.count(README_START) == 1 and project.count(README_END) == 1


HEADLINES = {
    "n4sid-vs-nfoursid": {"n4sid_time_ratio_nfoursid", "n4sid_error_ratio_nfoursid"},
    "hsepsr-scaling": {"hsepsr_fit_scaling"},
    "sweep-scaling": {"sweep_scaling"},
    "rfwr-update": {f"rfwr_{what}[{d}d]" for what in ("updates_per_s", "speedup_per_field_loop", "speedup_vectorized")
                    for d in (2, 4)},
    # ctd_trial_speedup needs the baseline commit from git (skipped, and said so, in a shallow clone)
    "swingup-trial": {"ctd_trial_speedup_engine_only", "ctd_real_trial_s", "ctd_mental_trial_s",
                      "ctd_mental_trial_speedup_compiled", "ctd_rbf_trial_speedup_compiled",
                      "ctd_native_rollout_speedup"},
}


@pytest.mark.parametrize("name", sorted(HEADLINES))
def test_benchmark_runs_quick_and_returns_its_headline(name):
    (found,) = [b for b in list_benchmarks() if b.name == name]
    result = found.run(True)
    headline = validate_headline(name, result["headline"])
    expected = set(HEADLINES[name])
    if name == "swingup-trial" and "skipped" not in result["baseline"]:
        expected.add("ctd_trial_speedup")
    assert set(headline) == expected
    for entry in headline.values():
        assert all(math.isfinite(entry[k]) for k in ("value", "min", "max")) and entry["note"]
    if name == "n4sid-vs-nfoursid":
        assert headline["n4sid_error_ratio_nfoursid"]["target"] == "<= 1"
        assert result["error_ratio_ours_to_true_system"]["median"] >= 0.99  # nothing beats the true predictor by much
    if name == "sweep-scaling":
        assert headline["sweep_scaling"]["target"] == ">= 1.6" and result["jobs_per_sweep"] >= 2


def test_lab_bench_cli_prints_the_table_and_rewrites_a_readme(tmp_path):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    run = lambda *args: subprocess.run([sys.executable, "-m", "lab.cli", "bench", *args],  # noqa: E731
                                       capture_output=True, text=True, env=env, cwd=tmp_path)
    result = run("--quick", "--out", str(tmp_path), "n4sid-vs-nfoursid")
    assert result.returncode == 0, result.stderr
    assert "| `n4sid_error_ratio_nfoursid` |" in result.stdout and "REPORT.md" in result.stdout
    (tmp_path / "README.md").write_text(f"top\n{README_START}\n{README_END}\nbottom\n")
    result = run("--readme", "--out", str(tmp_path))
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "README.md").read_text()
    assert text.startswith("top\n") and text.endswith("bottom\n") and "n4sid_time_ratio_nfoursid" in text
    assert "quick run" in text
    assert run("--readme", "--quick", "--out", str(tmp_path)).returncode != 0
