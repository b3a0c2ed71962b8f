"""The ``lab`` command.

    lab list
    lab demo cartpole --seconds 30 --out demo.npz [--seed 0] [--episodes 1] [--set key=value ...]
    lab render cartpole --policy expert --seconds 10 --out video.mp4 [--camera side]
    lab render slotcar --policy hsepsr --demo demo.npz --observe gyro_z --seconds 60 --out video.mp4
    lab run NAME [--quick] [--seeds N] [--jobs N] [--scheduler ADDR] [--out DIR] [--force]
    lab status NAME [--quick] [--seeds N] [--out DIR]
    lab verify NAME [--seed S ...] [--condition C ...] [--out DIR] [--jobs N] [--restamp]
    lab reproduce [NAME ...] [--quick] [--jobs N] [--scheduler ADDR] [--out DIR]
    lab golden update|check NAME [--exact]
    lab bench [--quick] [--out DIR] [NAME ...]
    lab bench --readme [README] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np


def _parse_overrides(pairs: Sequence[str]) -> dict[str, Any]:
    """``key=value`` pairs; values are JSON when they parse (numbers, lists, dicts), else strings."""
    overrides: dict[str, Any] = {}
    for pair in pairs:
        key, sep, raw = pair.partition("=")
        if not sep or not key:
            raise SystemExit(f"lab: --set expects key=value, got {pair!r}")
        try:
            value = json.loads(raw)
        except json.JSONDecodeError:
            value = raw
        overrides[key] = tuple(value) if isinstance(value, list) else value
    return overrides


def _make_env(name: str, overrides: dict[str, Any], steps: int, *, for_expert: bool, **kwargs):
    import gymnasium

    import lab.domains as suite

    task = suite.task(name)
    experts = suite.domain(task.domain).experts
    # An expert may demonstrate from its own start distribution (a balancer starts near the top).
    expert_config = experts[0].env_overrides if for_expert and experts else {}
    config = {**expert_config, **overrides}
    registered_steps = gymnasium.spec(task.env_id).max_episode_steps
    # The registered time limit must not cut a recording shorter than asked for.
    return task, suite.make(task.env_id, max_episode_steps=max(steps, registered_steps), **config, **kwargs)


def _steps(seconds: float, name: str, overrides: dict[str, Any]) -> tuple[int, float]:
    import lab.domains as suite

    if not (np.isfinite(seconds) and seconds > 0):
        raise SystemExit(f"lab: --seconds must be positive, got {seconds}")
    env = suite.make(name, **overrides)  # the --set values checked (by name) before any work
    rate = float(env.unwrapped.config.control_rate_hz)
    env.close()
    steps = int(round(seconds * rate))
    if steps < 1:
        raise ValueError(f"--seconds {seconds:g} is under one control step of {name} ({1 / rate:.4g} s at {rate:g} Hz)")
    return steps, rate


def _policy(kind: str, task, env, seed: int):
    from lab.domains import make_expert
    from lab.policy import Policy

    if kind == "expert":
        return make_expert(task.env_id, env)

    class _Constant(Policy):
        def __init__(self, space, rng):
            self.space, self.rng, self.zero = space, rng, kind == "zero"

        def act(self, observation):
            return np.zeros(self.space.shape) if self.zero else self.rng.uniform(self.space.low, self.space.high)

    return _Constant(env.action_space, np.random.default_rng(seed))


def cmd_list(args: argparse.Namespace) -> int:
    import lab.domains as suite
    from lab.sim import model_folder

    print("domains (model folder, tasks with their env ids, experts; the first expert is the default):")
    for d in suite.domains():
        print(f"  {d.name:<20} {d.description}  [models/{model_folder(d.model).name}/]")
        for t in d.tasks:
            print(f"    task   {t.env_id:<20} {d.name}/{t.name:<14} {t.description}")
        for x in d.experts:
            print(f"    expert {x.name:<20} {x.description}")
    from lab.harness.bench import list_benchmarks
    from lab.harness.registry import list_experiments

    print("experiments:")
    for exp in list_experiments():
        settings = "  settings: " + ", ".join(f"{k}={v}" for k, v in exp.settings.items()) if exp.settings else ""
        print(f"  {exp.name:<20} {exp.figure}{settings}")
    print("benchmarks:")
    for bench in list_benchmarks():
        print(f"  {bench.name:<20} {bench.description}")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from lab.data import save_npz
    from lab.rollout import demonstrations_from, rollout

    overrides = _parse_overrides(args.set)
    steps, _ = _steps(args.seconds, args.env, overrides)
    task, env = _make_env(args.env, overrides, steps, for_expert=True)
    expert = _policy("expert", task, env, args.seed)
    trajectories = []
    for i in range(args.episodes):
        traj = rollout(env, expert, steps=steps, seed=args.seed + i, name=f"{task.domain}-{i}")
        if traj.T < steps:
            print(f"lab demo: warning: episode {i} ended after {traj.T} of {steps} steps (terminated)", file=sys.stderr)
        trajectories.append(traj)
    demos = demonstrations_from(env, trajectories, source=f"expert:{_expert_name(task.domain)}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_npz(demos, args.out)
    total = sum(t.T for t in trajectories)
    print(f"wrote {args.out}: {len(trajectories)} trajectories, {total} steps at {demos.rate_hz:g} Hz "
          f"({total / demos.rate_hz:.1f} s) of {task.env_id}, channels {demos.observation_names} -> {demos.action_names}")
    if args.minari is not None:
        from lab.data import to_minari

        dataset = to_minari(demos, args.minari, data_path=args.minari_path)
        print(f"wrote Minari dataset {args.minari} ({dataset.total_episodes} episodes, {dataset.total_steps} steps): "
              f"minari.load_dataset({args.minari!r}) reads it")
    return 0


def _expert_name(domain: str) -> str:
    from lab.domains import domain as get_domain

    return get_domain(domain).expert().name


def cmd_render(args: argparse.Namespace) -> int:
    from lab.rollout import rollout
    from lab.sim import VideoWriter

    overrides = _parse_overrides(args.set)
    steps, rate = _steps(args.seconds, args.env, overrides)
    # The frame size the env's config gives (its camera's aspect) unless asked for another.
    overrides.update({key: value for key, value in (("render_width", args.width), ("render_height", args.height))
                      if value is not None})
    if args.camera:
        overrides["render_camera"] = args.camera
    task, env = _make_env(args.env, overrides, steps, for_expert=args.policy == "expert", render_mode="rgb_array")
    if args.policy in _learner_names():
        import gymnasium

        if isinstance(env.observation_space, gymnasium.spaces.Dict):  # refused before the fit, not after
            raise ValueError(f"--policy {args.policy} acts on an observation vector; {task.env_id} observes a Dict "
                             f"of {sorted(env.observation_space.spaces)} (camera frames among them). Render a task "
                             "that observes a vector, or the experiment's own video (the camera-fed learners run "
                             "inside the experiments)")
        policy = _learned_policy(args, task)
    else:
        if args.demo is not None:
            raise ValueError(f"--demo is what a learner fits on; --policy {args.policy} learns nothing")
        policy = _policy(args.policy, task, env, args.seed)
    if args.observe:
        from lab.envs.selection import select_observations

        try:
            env = select_observations(env, args.observe)
        except ValueError as error:
            raise ValueError(f"--observe: {error}") from None
    with VideoWriter(args.out, fps=rate) as video:
        traj = rollout(env, policy, steps=steps, seed=args.seed, on_frame=video.write)
    env.close()
    print(f"wrote {args.out}: {video.frames_written} frames at {rate:g} fps ({traj.T} steps, "
          f"{'terminated early' if traj.info['terminated'] else 'ran to the end'})")
    return 0


def _learner_names() -> tuple[str, ...]:
    from lab.learners.policy_id.registry import POLICY_LEARNERS

    return POLICY_LEARNERS


def _learned_policy(args: argparse.Namespace, task):
    """The learner ``args.policy`` fitted on the demonstrations in ``args.demo``, seeing the
    observation entries ``args.observe`` (default all of them)."""
    from lab.data import DemonstrationError, Trajectory, load_npz
    from lab.envs.selection import label_columns
    from lab.learners.policy_id.registry import make_policy_learner

    if args.demo is None:
        raise ValueError(f"--policy {args.policy} is learned from demonstrations; give --demo FILE.npz "
                         f"(record one with: lab demo {args.env} --seconds 250 --out FILE.npz)")
    try:
        demos = load_npz(args.demo)
    except (DemonstrationError, OSError) as error:
        raise ValueError(f"--demo {args.demo}: {error}") from None
    if demos.env_id != task.env_id:
        raise ValueError(f"--demo {args.demo} holds demonstrations of {demos.env_id}, not {task.env_id}")
    labels = list(args.observe or demos.observation_names)
    try:
        columns = label_columns(demos.observation_names, labels)
    except ValueError as error:
        raise ValueError(f"--observe, of {args.demo}: {error}") from None
    seen = [Trajectory(t=traj.t, observations=traj.observations[:, columns], actions=traj.actions, states=traj.states,
                       name=traj.name) for traj in demos.trajectories]
    learner = make_policy_learner(args.policy, seed=args.seed).fit(seen)
    print(f"fitted {args.policy} on {sum(t.T for t in seen)} steps of {args.demo} seeing {labels}; "
          f"cross-validation chose {learner.chosen_params_}")
    return learner


def cmd_run(args: argparse.Namespace) -> int:
    from lab.harness.runner import cli_run

    return cli_run(args.name, args)


def cmd_status(args: argparse.Namespace) -> int:
    from lab.harness.status import cli_status

    return cli_status(args.name, args)


def cmd_results(args: argparse.Namespace) -> int:
    import lab.results

    chosen = {"quick": args.quick, "seeds": args.seeds, "learners": args.learners, "learner_window": args.learner_window}
    if args.csv:
        print(f"wrote {lab.results.write_csv(args.out, args.name, **chosen)} "
              f"(the curves: {args.out / args.name / 'curves.csv'})")
        return 0
    table = lab.results.load(args.out, args.name, **chosen)
    if table.empty:
        raise ValueError(f"{args.out / args.name}: no records of {args.name}; run `lab run {args.name} --out {args.out}`")
    print(table.to_string(max_rows=20, max_cols=12))
    same = "".join([" --quick" if args.quick else "", f" --seeds {args.seeds}" if args.seeds else "",
                    *(f" --learner {spec}" for spec in args.learners),
                    f" --learner-window {args.learner_window}" if args.learner_window != 1 else ""])
    print(f"{len(table)} record(s), {table.shape[1]} columns; `lab results {args.name} --out {args.out}{same} --csv` "
          "writes them all as records.csv")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from lab.harness.registry import get_experiment
    from lab.harness.verify import restamp, spot_check

    experiment = get_experiment(args.name)
    runs = args.out / experiment.name / "runs"
    if args.restamp and args.seed:
        raise SystemExit("lab verify: --restamp recomputes its own sample (every condition, at least 10 % of the "
                         "records); it takes no --seed")
    if args.restamp:
        result = restamp(experiment, args.out, jobs=args.jobs, conditions=args.condition or None)
        checks = result.checks
    else:
        checks = spot_check(experiment, args.out, seeds=args.seed or None, jobs=args.jobs,
                            conditions=args.condition or None)
    for check in checks:
        verdict = "identical" if check.identical else f"DIFFERS in {len(check.differences)} value(s)"
        print(f"  {check.condition:<28} seed {check.seed:<3} {verdict}")
        for line in check.differences[:10]:
            print(f"      {line}")
    same = sum(c.identical for c in checks)
    print(f"{experiment.name}: {same} of {len(checks)} recomputed record(s) identical to {runs} "
          "(curves, metrics, arrays)" + ("" if args.restamp else "; nothing written"))
    if not args.restamp:
        return 0 if same == len(checks) else 1
    if not result.ok:
        print(f"refused to re-stamp, nothing written: {result.refused}")
        return 1
    if not result.restamped and not result.rewritten:
        print("no stale record: nothing to re-stamp")
    else:
        print(f"wrote the {len(result.rewritten)} recomputed record(s) and re-stamped {len(result.restamped)} "
              "stale record(s) with the current code fingerprint (each keeps a 'restamped' mark)")
    return 0


def cmd_reproduce(args: argparse.Namespace) -> int:
    from lab.harness.runner import reproduce

    report, ok = reproduce(quick=args.quick, out_dir=args.out, seeds=args.seeds, jobs=args.jobs,
                           scheduler=args.scheduler, force=args.force, progress=not args.no_progress,
                           names=args.names or None)
    print(f"wrote {report}")
    return 0 if ok else 1


def cmd_golden(args: argparse.Namespace) -> int:
    from lab.harness import golden
    from lab.harness.registry import get_experiment

    experiment = get_experiment(args.name)
    if args.action == "update":
        print(f"wrote {golden.update(experiment)} (review the diff before committing)")
        return 0
    problems = golden.check(experiment, exact=args.exact)
    for line in problems:
        print(line)
    print(f"{experiment.name}: {'matches' if not problems else f'{len(problems)} value(s) moved'} "
          f"{golden.golden_path(experiment.name)}")
    return 1 if problems else 0


def cmd_compile(args: argparse.Namespace) -> int:
    from lab.domains.precompile import compile_kernels

    seconds = compile_kernels()
    print(f"numba kernels compiled or loaded in {seconds:.1f} s; cache: {os.environ.get('NUMBA_CACHE_DIR', '')}")
    return 0


def cmd_readme(args: argparse.Namespace) -> int:
    from lab.harness.readme import rewrite_readme

    rewrite_readme(args.readme, args.out)
    print(f"rewrote the results block of {args.readme} from {args.out}/*/metrics.json")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from lab.harness.bench import headline_table, run_benchmarks, update_readme

    metrics_path = args.out / "bench" / "metrics.json"
    if args.readme is not None:
        if args.names or args.quick:
            raise SystemExit("lab bench --readme rewrites README from an existing metrics.json; it runs nothing "
                             "(run `lab bench` first, without --readme)")
        if not metrics_path.is_file():
            raise SystemExit(f"lab bench --readme: {metrics_path} not found; run `lab bench` first")
        update_readme(args.readme, metrics_path)
        print(f"rewrote the Performance section of {args.readme} from {metrics_path}")
        return 0
    metrics = run_benchmarks(args.out, quick=args.quick, names=args.names or None)
    if metrics["headline"]:
        print(headline_table(metrics["headline"]))
    for name in metrics["failed"]:
        print(f"lab bench: {name} failed: {metrics['benchmarks'][name]['error']}", file=sys.stderr)
    print(f"wrote {metrics_path} and {metrics_path.with_name('REPORT.md')}")
    return 1 if metrics["failed"] else 0


def _number(kind: type, low: float, what: str):
    """An argparse type: ``kind`` values of at least ``low`` (the error names the rule)."""
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None
        if not (value >= low) or (kind is float and value == float("inf")):
            raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}")
        return value
    return parse


def _can_create_in(folder: Path) -> bool:
    """Whether a file can be created in ``folder``: tried, as permissions alone do not tell (root
    passes ``os.access`` on /proc, where no file can be made)."""
    import tempfile

    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


def _output_file(suffix: str):
    """An argparse type: a path to write a ``suffix`` file to, checked before any work is done
    (not a folder; its folder exists or can be made, and is writable)."""
    def parse(text: str) -> Path:
        path = Path(text)
        if path.suffix.lower() != suffix:
            raise argparse.ArgumentTypeError(f"must be a {suffix} file path, got {text!r}")
        if path.is_dir():
            raise argparse.ArgumentTypeError(f"{text!r} is a folder; give the {suffix} file to write in it")
        folder = next((p for p in (path.parent, *path.parent.parents) if p.exists()), Path("."))
        if not folder.is_dir() or not _can_create_in(folder):
            raise argparse.ArgumentTypeError(f"cannot write {text!r}: {str(folder)!r} is not a writable folder")
        return path
    return parse


_POSITIVE_INT = _number(int, 1, "a positive integer")
_SEED = _number(int, 0, "a non-negative integer (a seed)")
_POSITIVE_SECONDS = _number(float, 1e-9, "a positive, finite number of seconds")


def build_parser() -> argparse.ArgumentParser:
    from lab import __version__

    parser = argparse.ArgumentParser(prog="lab", description="lfd-lab: learning from demonstration in MuJoCo")
    parser.add_argument("--version", action="version", version=f"lfd-lab {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    _add_tool_commands(sub)
    _add_recording_commands(sub)
    _add_experiment_commands(sub)
    return parser


def _add_rollout_arguments(p: argparse.ArgumentParser, seconds: float, suffix: str, out_help: str) -> None:
    p.add_argument("env", help="env id or domain name, e.g. cartpole")
    p.add_argument("--seconds", type=_POSITIVE_SECONDS, default=seconds)
    p.add_argument("--seed", type=_SEED, default=0)
    p.add_argument("--out", type=_output_file(suffix), required=True, help=out_help)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override an env config field, e.g. --set actuator_noise_std=0.5 (JSON values)")


def _add_recording_commands(sub) -> None:
    """``demo`` and ``render``: an env's rollouts written to .npz or .mp4."""
    p = sub.add_parser("demo", help="record expert demonstrations to .npz (and, with --minari, a Minari dataset)")
    _add_rollout_arguments(p, 30.0, ".npz", "the .npz file to write")
    p.add_argument("--episodes", type=_POSITIVE_INT, default=1)
    p.add_argument("--minari", metavar="ID", default=None,
                   help="also write the demonstrations as the local Minari dataset ID ('[namespace/]name-vN'), "
                        "readable by minari.load_dataset(ID), whose recover_environment() rebuilds the env")
    p.add_argument("--minari-path", type=Path, default=None, metavar="DIR",
                   help="the root of local Minari datasets (default Minari's: MINARI_DATASETS_PATH or ~/.minari)")
    p.set_defaults(func=cmd_demo)

    p = sub.add_parser("render", help="render a policy's rollout to MP4 (off-screen)")
    _add_rollout_arguments(p, 10.0, ".mp4", "the .mp4 file to write")
    p.add_argument("--policy", choices=["expert", "random", "zero", *_learner_names()], default="expert",
                   help="the domain's expert, random or zero commands, or a learner fitted on --demo")
    p.add_argument("--demo", type=Path, default=None, help="the .npz demonstrations a learner fits on (lab demo)")
    p.add_argument("--observe", type=lambda text: [label for label in text.split(",") if label], default=None,
                   metavar="LABEL[,LABEL...]", help="the observation entries the policy sees (default all), "
                                                    "e.g. gyro_z for the slotcar's learners")
    p.add_argument("--camera", default="", help="named camera (default: the env's)")
    p.add_argument("--width", type=_POSITIVE_INT, default=None, help="frame width (default: the env's render_width)")
    p.add_argument("--height", type=_POSITIVE_INT, default=None,
                   help="frame height (default: the env's render_height)")
    p.set_defaults(func=cmd_render)


def _add_experiment_commands(sub) -> None:
    """``run``, ``status``, ``verify``, ``reproduce``, ``golden`` and ``readme``: experiments and their records."""
    from lab.harness.runner import add_run_arguments

    p = sub.add_parser("run", help="run an experiment's sweep (resumable) and write its outputs")
    p.add_argument("name", help="experiment name (see lab list)")
    add_run_arguments(p)
    p.set_defaults(func=cmd_run)

    from lab.harness.status import DESCRIPTION, add_status_arguments

    p = sub.add_parser("status", help="how many jobs of an experiment are fresh, stale or missing (runs nothing)",
                       description=DESCRIPTION)
    p.add_argument("name", help="experiment name (see lab list)")
    add_status_arguments(p)
    p.set_defaults(func=cmd_status)

    p = sub.add_parser("results", help="an experiment's records as a table: one row per record (runs nothing)",
                       description="One row per record of NAME in DIR/NAME/runs: condition, seed, status, state "
                                   "against the current code (fresh, restamped, stale, failed), every scalar metric, "
                                   "wall time and peak memory (lab.results.load; the curves: lab.results.curves, "
                                   "the rows of DIR/NAME/curves.csv). --csv writes DIR/NAME/records.csv.")
    p.add_argument("name", help="experiment name (see lab list)")
    add_status_arguments(p)
    p.add_argument("--csv", action="store_true", help="write the table as DIR/NAME/records.csv instead of printing it")
    p.set_defaults(func=cmd_results)

    p = sub.add_parser("verify", help="recompute a sample of stored records, compare them bit for bit; --restamp re-stamps the rest",
                       description="Spot check: recompute stored records at the scale they were stored at and "
                                   "compare their curves, metrics and arrays exactly with the stored ones; exit 1 if "
                                   "any differs. By default the verification sample: from the stale records if any, "
                                   "else the fresh ones, one of every condition (and of every code that stamped it), "
                                   "then the cheapest conditions' next seeds until at least 10 % of the records. "
                                   "--seed checks those seeds instead; --condition limits either to those conditions "
                                   "(with --restamp, the sample and the re-stamp: a change that moves one condition's "
                                   "numbers leaves the others to re-stamp). --restamp: see below.")
    p.add_argument("name", help="experiment name (see lab list)")
    p.add_argument("--seed", type=int, action="append", default=[], help="a seed to recompute (repeatable; default 0)")
    p.add_argument("--condition", action="append", default=[], help="a condition to check (repeatable; default all)")
    p.add_argument("--out", type=Path, default=Path("results"), help="the folder holding NAME/runs (default results)")
    p.add_argument("--jobs", type=_POSITIVE_INT, default=1, help="worker processes")
    p.add_argument("--restamp", action="store_true",
                   help="recompute the sample; if every record is identical, write those and re-stamp the other "
                        "stale records with the current code fingerprint (marked 'restamped'); else write nothing")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("reproduce", help="run every experiment (or those named) and write REPORT.md")
    p.add_argument("names", nargs="*", metavar="NAME", help="experiments to run (default: all)")
    add_run_arguments(p, learners=False)
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("golden", help="golden learning curves for the regression tests")
    p.add_argument("action", choices=["update", "check"])
    p.add_argument("name")
    p.add_argument("--exact", action="store_true",
                   help="check: compare at rtol 0 instead of the experiment's tolerance (a change meant to be neutral)")
    p.set_defaults(func=cmd_golden)

    p = sub.add_parser("readme", help="rewrite README's results block from the experiments' metrics.json (runs nothing)")
    p.add_argument("--out", type=Path, default=Path("full_results"), help="the folder of NAME/metrics.json (default full_results)")
    p.add_argument("--readme", type=Path, default=Path("README.md"), help="the README to rewrite (default README.md)")
    p.set_defaults(func=cmd_readme)


def _add_tool_commands(sub) -> None:
    """``list``, ``compile`` and ``bench``."""
    p = sub.add_parser("list", help="domains (models, tasks, experts), experiments and benchmarks")
    p.set_defaults(func=cmd_list)

    p = sub.add_parser("compile", help="compile the numba kernels into their on-disk cache (make install runs it)",
                       description="Compile, or load if cached, every numba kernel the experiments use, in this one "
                                   "process, so that sweep workers load them instead of each compiling them.")
    p.set_defaults(func=cmd_compile)

    p = sub.add_parser("bench", help="run benchmarks (speed as side-by-side ratios)")
    p.add_argument("names", nargs="*", help="benchmarks to run (default: all)")
    p.add_argument("--quick", action="store_true", help="tiny sizes, 1 round: checks the benchmarks work, not speed")
    p.add_argument("--out", type=Path, default=Path("results"), help="writes OUT/bench/metrics.json and REPORT.md")
    p.add_argument("--readme", type=Path, nargs="?", const=Path("README.md"), default=None, metavar="README",
                   help="run nothing: rewrite README's Performance section (between <!-- bench:start --> and "
                        "<!-- bench:end -->) from OUT/bench/metrics.json")
    p.set_defaults(func=cmd_bench)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, KeyError, TypeError, OSError) as exc:
        # Bad input from the user: say what is wrong in one line, no traceback.
        message = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        print(f"lab {args.command}: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
