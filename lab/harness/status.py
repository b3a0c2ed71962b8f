"""``lab status``: per condition, how many jobs of an experiment are fresh, stale or missing,
without running anything and without writing anything.

The states are the ones ``lab run`` acts on (``lab.harness.sweep.job_states``): it keeps the
fresh records and computes the rest.
"""

from __future__ import annotations

import argparse
import statistics
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from lab.harness.experiment import Experiment, Scale, SettingError
from lab.harness.registry import get_experiment
from lab.harness.report import rerun_command
from lab.harness.runner import DEFAULT_OUT, add_learner_arguments
from lab.harness.store import RunStore, is_restamped
from lab.harness.sweep import FAILED, FRESH, MISSING, OTHER_SCALE, STALE, UNREADABLE, JobState, job_states

RESTAMPED = "restamped"  # a column of the table: fresh by verification (lab verify --restamp), not computed

DESCRIPTION = """\
Count, per condition, the jobs of an experiment by the state of their records in DIR/NAME/runs:
fresh (an ok record computed by the current code, condition parameters and scale: lab run keeps
it), restamped (shown when there are any: fresh too, but stamped with the current code by lab
verify --restamp after a sample of records recomputed identically, not computed by it), stale (an ok record computed by other code or condition parameters: lab run recomputes it),
missing (no record, or a file that is not a usable record: lab run computes it) and failed (a
record of a job that raised: lab run retries it). Records of another scale are counted apart
(lab run refuses to overwrite them without --force). The code is the job function and the lab
modules it imports (see full_results/README.md). Ends with the job time the jobs to compute should
take, judged from recorded wall times (divide by --jobs for the wall time). Runs nothing, writes
nothing; exit code 0."""


def add_status_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--quick", action="store_true", help="judge the records against the quick scale")
    parser.add_argument("--seeds", type=int, default=None, help="number of seeds (default: the scale's)")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder (default: results)")
    add_learner_arguments(parser)


def _extra_records(store: RunStore, experiment: Experiment, seeds: int) -> int:
    """Records of seeds at or beyond ``seeds``: on disk, but not part of this sweep."""
    extra = 0
    for condition in experiment.conditions:
        folder = store.runs / condition.name
        if folder.is_dir():
            extra += sum(1 for p in folder.glob("*.json") if p.stem.isdigit() and int(p.stem) >= seeds)
    return extra


def render_status(experiment: Experiment, scale: Scale, out_dir: Path, states: Sequence[JobState],
                  *, extra: int = 0) -> str:
    """The table and the notes ``lab status`` prints."""
    default = experiment.scales[scale.name].seeds
    counts = {c.name: Counter() for c in experiment.conditions}
    for s in states:
        state = MISSING if s.state == UNREADABLE else s.state  # unusable is as good as absent
        counts[s.condition][RESTAMPED if state == FRESH and is_restamped(s.record) else state] += 1
    total = sum(counts.values(), Counter())
    columns = [FRESH, RESTAMPED] if total[RESTAMPED] else [FRESH]
    columns += [STALE, MISSING, FAILED]
    if total[OTHER_SCALE]:
        columns.append(OTHER_SCALE)
    width = max(len("condition"), *(len(name) for name in counts))
    reduced = "" if scale.seeds == default else f", --seeds {scale.seeds}"
    lines = [f"{experiment.name} at scale {scale.name}: {scale.seeds} seed(s) per condition "
             f"({scale.name} scale: {default}{reduced}), records in {RunStore(Path(out_dir) / experiment.name).runs}",
             "  " + "condition".ljust(width) + "".join(f"  {c:>7}" for c in columns)]
    for name, row in [*counts.items(), ("all", total)]:
        lines.append("  " + name.ljust(width) + "".join(f"  {row[c]:>{max(7, len(c))}}" for c in columns))
    stale = [s for s in states if s.state == STALE]
    if stale:
        changed = Counter(part for s in stale for part in (s.changed or ()))
        unknown = sum(s.changed is None for s in stale)
        if changed:
            lines.append("changed since the stale records ran: "
                         + ", ".join(f"{part} ({n} record{'s' if n > 1 else ''})" for part, n in changed.most_common()))
        if unknown:
            lines.append(f"{unknown} stale record(s) carry no code parts (stamped by an older fingerprint rule): "
                         "what changed is not known")
    if total[RESTAMPED]:
        lines.append(f"{total[RESTAMPED]} fresh record(s) were re-stamped after verification, not computed by this code "
                     "(lab verify --restamp; each record's 'restamped' names the records recomputed to vouch for it)")
    for s in states:
        if s.state == UNREADABLE:
            lines.append(f"counted as missing: {s.detail}")
    if extra:
        lines.append(f"{extra} more record(s) of seeds {scale.seeds} and up are not part of a {scale.seeds}-seed sweep")
    command = rerun_command(experiment.name, scale.name, out_dir, [c.learner for c in experiment.added_conditions])
    if scale.seeds != default:
        command = command.replace(" --out ", f" --seeds {scale.seeds} --out ", 1)
    other = total[OTHER_SCALE]
    if other:
        lines.append(f"`{command}` would refuse to run: {other} record(s) were computed at another scale "
                     "(use another --out, or --force to overwrite them)")
    else:
        kept = total[FRESH] + total[RESTAMPED]
        todo = sum(total.values()) - kept
        lines.append(f"`{command}` would compute {todo} job(s) and keep {kept}")
        if todo:
            lines.append(_job_time_line(states))
    return "\n".join(lines)


def _recorded_wall_time(s: JobState) -> float | None:
    """The wall time ``s``'s own record of this scale gives, if it gives one."""
    own = None if s.record is None or s.state == OTHER_SCALE else s.record.get("wall_time_s")
    return float(own) if isinstance(own, (int, float)) else None


def _job_time_line(states: Sequence[JobState]) -> str:
    """The job time the jobs to compute will take, judged from recorded wall times: a stale or
    failed job's own record, else the median of its condition's records of this scale (the
    code may have changed since, so it is a guide, not a promise)."""
    times: dict[str, list[float]] = {}
    for s in states:
        if (own := _recorded_wall_time(s)) is not None:
            times.setdefault(s.condition, []).append(own)
    seconds, judged, borrowed, unknown = 0.0, 0, 0, Counter()
    for s in states:
        if s.state == FRESH:
            continue
        if (own := _recorded_wall_time(s)) is not None:
            seconds += own
        elif s.condition in times:
            seconds += statistics.median(times[s.condition])
            borrowed += 1
        else:
            unknown[s.condition] += 1
            continue
        judged += 1
    line = "job time, from the recorded wall times: "
    if judged:
        line += _hours(seconds)
        if borrowed:
            line += f" ({borrowed} job(s) without a record of their own counted at their condition's median)"
    if unknown:
        line += (", and " if judged else "") + "no record to judge " + ", ".join(
            f"{n} job(s) of {c}" for c, n in unknown.items()) + " by"
    return line


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.1f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"


def status(experiment: Experiment | str, *, quick: bool = False, seeds: int | None = None,
           out_dir: Path = DEFAULT_OUT, learners: Sequence[str] = (), learner_window: int = 1) -> str:
    """What ``lab status NAME`` prints (with ``learners``: their conditions too, as ``lab run
    NAME --learner`` adds them)."""
    if isinstance(experiment, str):
        experiment = get_experiment(experiment)
    experiment = experiment.with_learners(learners, learner_window)
    scale = experiment.scale("quick" if quick else "full", seeds)
    store = RunStore(Path(out_dir) / experiment.name)
    return render_status(experiment, scale, out_dir, job_states(experiment, scale, store),
                         extra=_extra_records(store, experiment, scale.seeds))


def cli_status(name: str, args: argparse.Namespace) -> int:
    try:
        text = status(name, quick=args.quick, seeds=args.seeds, out_dir=args.out, learners=args.learners,
                      learner_window=args.learner_window)
    except SettingError as error:
        raise SystemExit(f"lab status: {error}") from None
    print(text)
    return 0
