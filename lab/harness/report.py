"""``REPORT.md``: per experiment, the paper's claims beside what was measured, the figures,
and how to rerun it; a summary table at the top."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lab.atomic_io import write_text_atomic
from lab.harness.experiment import verdict_counts

VERDICT_MARKS = {"holds": "✓ holds", "fails": "✗ fails", "undecided": "? undecided"}


def format_value(value: Any) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, dict):
        return ", ".join(f"{k} = {format_value(v)}" for k, v in value.items())
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(format_value(v) for v in value) + "]"
    if value is None:
        return "—"
    return str(value)


def duration(seconds: float) -> str:
    """A time span as a reader wants it: 12.3 s, 45 min, 4.7 h."""
    if seconds < 60:
        return f"{seconds:.1f} s"
    if seconds < 3600:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def rerun_command(name: str, scale: str, out_dir: Path, learners: Sequence[str] = ()) -> str:
    return (f"lab run {name}{' --quick' if scale == 'quick' else ''} --out {out_dir}"
            + "".join(f" --learner {spec}" for spec in learners))


def runs_cell(r: dict[str, Any]) -> str:
    """The summary table's runs per condition against the scale's: "10 (full: 10)", and in
    bold when cut down with --seeds."""
    runs = r.get("runs")
    if not runs:
        return "—"
    counts = sorted(set(runs["per_condition"].values()))
    n = str(counts[0]) if len(counts) == 1 else f"{counts[0]}–{counts[-1]}"
    cell = f"{n} ({r['scale']['name']}: {runs['scale_seeds']})"
    return f"**{cell}, --seeds {runs['seeds']}**" if runs["reduced"] else cell


def claims_cell(claims: Sequence[dict[str, Any]]) -> str:
    """The summary table's claims: "3 / 1 / 0 of 4" (holds / fails / undecided)."""
    counts = verdict_counts(claims)
    return f"{counts['holds']} / {counts['fails']} / {counts['undecided']} of {len(claims)}"


def decision_cell(claim: dict[str, Any]) -> str:
    """What decided a claim: the test, its statistic, and its p-value and interval."""
    decision = claim.get("decision")
    if decision is None:
        return f"not computable: {claim.get('error', 'no decision')}"
    parts = [decision["test"], f"statistic {format_value(decision['statistic'])}"]
    if decision.get("p_value") is not None:
        parts.append(f"p = {decision['p_value']:.3g}")
    if decision.get("interval") is not None:  # metrics.json writes an infinite bound as null: unbounded there
        low, high = decision["interval"]
        parts.append(f"interval [{'-∞' if low is None else format_value(low)}, "
                     f"{'∞' if high is None else format_value(high)}]")
    if decision["level"]:
        parts.append(f"level {decision['level']:g}")
    return "; ".join(parts)


def score_cell(score: dict[str, Any]) -> str:
    """A learner table's score over runs: the mean with its 95 % interval, or, where a run has
    none (infinite: not reached), the median with its interval."""
    if "mean" in score:
        if not (np.isfinite(score["ci_low"]) and np.isfinite(score["ci_high"])):  # one run: no interval
            return format_value(score["mean"])
        return f"{format_value(score['mean'])} [{format_value(score['ci_low'])}, {format_value(score['ci_high'])}]"
    if "median" in score:
        high = "∞" if score["median_ci_high"] == float("inf") else format_value(score["median_ci_high"])
        return f"median {format_value(score['median'])} [{format_value(score['median_ci_low'])}, {high}]"
    return "—"


def learner_table(rows: Sequence[dict[str, Any]]) -> list[str]:
    """The learners side by side (the experiment's own and any added with ``lab run
    --learner``): one row each, one column per score, as Markdown lines."""
    names = list(dict.fromkeys(name for row in rows for name in row["scores"]))
    lines = ["| learner | from | runs | " + " | ".join(f"`{n}`" for n in names) + " |",
             "|---|---|---|" + "---|" * len(names)]
    for row in rows:
        cells = [score_cell(row["scores"][n]) if n in row["scores"] else "—" for n in names]
        source = "lab" if row["source"] == "lab" else f"`{row['source']}`"
        lines.append(f"| {row['learner']} | {source} | {row['runs']} | " + " | ".join(_cell(c) for c in cells) + " |")
    return lines


def provenance_cell(r: dict[str, Any]) -> str:
    """How many ok records the current code computed and how many were re-stamped after
    verification (``lab verify --restamp``); "—" for metrics written before this was kept."""
    provenance = r.get("provenance")
    if not provenance:
        return "—"
    return f"{provenance['computed']} / {provenance['restamped']}"


def render_report(results: Sequence[dict[str, Any]], out_dir: Path, *, title: str = "lfd-lab report") -> str:
    lines = [f"# {title}", ""]
    if results:
        r0 = results[0]
        v = r0["versions"]
        lines += [
            f"Scale: **{r0['scale']['name']}**. lab {v['lab']}, mujoco {v['mujoco']}, numpy {v['numpy']}, "
            f"python {v['python']} on {r0['machine']['platform']} ({r0['machine']['cpus']} CPUs).",
            "",
        ]
    # job time, not this run's wall time: a resumed sweep (or one with nothing left to run) keeps its records,
    # and the sum of their jobs' times is what the experiment costs
    # The reproduce wall time is that of the last sweep that ran every job (a reproduction from scratch).
    lines += ["| experiment | reproduces | claims: holds / fails / undecided | failed jobs | runs per condition | records computed "
              "/ re-stamped | job time (sum) | reproduce wall time | peak RSS per worker |",
              "|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        reproduce_wall = r.get("reproduce_wall_s")
        wall = (duration(reproduce_wall) if reproduce_wall is not None
                else f"- ({r.get('jobs_run', '?')} of {r['jobs']['total']} jobs run)")
        peak = f"{r['peak_rss_mb']:.0f} MB" if r.get("peak_rss_mb") else "-"
        lines.append(
            f"| [{r['experiment']}](#{r['experiment']}) | {_cell(r['figure'])} | {claims_cell(r['claims'])} "
            f"| {r['jobs']['failed']}/{r['jobs']['total']} | {runs_cell(r)} | {provenance_cell(r)} "
            f"| {duration(r['job_time_s'])} "
            f"| {wall} | {peak} |"
        )
    lines.append("")
    for r in results:
        name = r["experiment"]
        lines += [f"## {name}", "", f"Reproduces: {r['figure']}.", ""]
        if r.get("runs"):
            lines += [f"Runs: {r['runs']['statement']}.", ""]
        if r.get("provenance", {}).get("restamped"):
            p = r["provenance"]
            lines += [f"Records: {p['computed']} computed by the current code, {p['restamped']} re-stamped with its "
                      "fingerprint after `lab verify --restamp` recomputed a sample of them bit for bit (each "
                      "re-stamped record's `restamped` names the sample).", ""]
        if r.get("description"):
            lines += [r["description"], ""]
        if r["claims"]:
            lines += ["| verdict | claim | rule | test and statistic | measured |", "|---|---|---|---|---|"]
            for c in r["claims"]:
                measured = format_value(c["measured"]) if "error" not in c else "—"
                lines.append(f"| {VERDICT_MARKS[c['verdict']]} | `{c['id']}`: {_cell(c['statement'])} "
                             f"| {_cell(c['expected'])} | {_cell(decision_cell(c))} | {_cell(measured)} |")
            lines.append("")
        if r.get("learners"):
            lines += ["Learners (over runs: the mean with its 95 % interval, a rate with its Wilson interval, or the "
                      "median with its order-statistic interval; the claims read the lab's own only):", "",
                      *learner_table(r["learners"]), ""]
        if r["failed_jobs"]:
            lines += [f"**{len(r['failed_jobs'])} job(s) failed** (tracebacks in `{name}/runs/<condition>/<seed>.json`):", ""]
            lines += [f"- {f['condition']} seed {f['seed']}: `{_cell(f['error'])}`" for f in r["failed_jobs"]]
            lines.append("")
        for error in r.get("figure_errors", []):
            lines += [f"Figure failed: `{_cell(error)}`", ""]
        for figure in r["figures"]:  # images shown; other outputs (a dataset, a video) linked
            image = Path(figure).suffix.lower() in (".png", ".jpg", ".svg")
            label = Path(figure).stem if image else Path(figure).name
            lines += [f"{'!' if image else ''}[{name}: {label}]({name}/{figure})", ""]
        added = [row["source"] for row in r.get("learners", []) if row["source"] != "lab"]
        lines += ["Rerun:", "", "```", rerun_command(name, r["scale"]["name"], out_dir, added), "```", ""]
    return "\n".join(lines)


def write_report(results: Sequence[dict[str, Any]], out_dir: Path) -> Path:
    path = Path(out_dir) / "REPORT.md"
    write_text_atomic(path, render_report(results, out_dir))
    return path


def write_learners_report(metrics: dict[str, Any], out_dir: Path) -> Path:
    """``REPORT-<NAME>.md`` beside ``REPORT.md``: one experiment's report with the learners
    added by ``lab run NAME --learner`` in its learner table (``lab reproduce``, which takes
    none, rewrites the experiment's metrics without them)."""
    name = metrics["experiment"]
    path = Path(out_dir) / f"REPORT-{name}.md"
    write_text_atomic(path, render_report([metrics], out_dir, title=f"lfd-lab report: {name} with your learners"))
    return path
