"""What an experiment declares: conditions, scales, a run function, figures and claims.

An experiment is one module in ``experiments/`` defining ``EXPERIMENT = Experiment(...)``.
Everything about its size lives in its ``scales`` (data, not flags): ``quick`` for tests and
first looks, ``full`` for the paper's scale.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from lab.harness.stats import VERDICTS, Decision

LEARNER = "learner"  # the condition parameter naming its policy learner: a lab learner, or a spec from outside


def _param(obj: Any, key: str, kind: str) -> Any:
    """Attribute access to ``obj.params`` (called only for names that are not fields)."""
    params = obj.__dict__.get("params")
    if params is None or key.startswith("__"):  # mid-unpickling, or a dunder probe
        raise AttributeError(key)
    try:
        return params[key]
    except KeyError:
        raise AttributeError(f"{kind} {obj.__dict__.get('name')!r} has no parameter {key!r}") from None


@dataclass(frozen=True)
class Condition:
    """One experimental condition: a name and its parameters (JSON-serialisable)."""

    name: str
    params: Mapping[str, Any] = field(default_factory=dict)

    def __getattr__(self, key: str) -> Any:
        return _param(self, key, "condition")


@dataclass(frozen=True)
class Scale:
    """The size of a sweep: how many seeds and the experiment's own size parameters
    (trials, seconds, steps ...), readable as attributes (``scale.trials``). A scale's
    ``trials``, when it has one, is also the number of points of every curve of its records
    (one per trial; a record that has fewer is refused as damaged and computed again)."""

    name: str
    seeds: int
    params: Mapping[str, Any] = field(default_factory=dict)

    def __getattr__(self, key: str) -> Any:
        return _param(self, key, "scale")

    def fingerprint(self) -> str:
        """Identifies the scale's parameters (not its seed count): records made at another
        scale are not reused."""
        text = json.dumps({"name": self.name, "params": dict(self.params)}, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


class SettingError(ValueError):
    """An experiment setting (``lab run NAME --set KEY=VALUE``) it does not have or cannot run with."""


@dataclass(frozen=True)
class Claim:
    """A statement from a paper, decided by a stated test on the collected records.

    ``check(records)`` returns ``(decision, measured)``: a ``lab.harness.stats.Decision`` (the
    verdict, ``holds``, ``fails`` or ``undecided``, with the test, its statistic and its p-value
    or interval) and what was measured (a number, a string, or a small dict). ``expected``
    states the rule: the test, its level, and any margin with its reason.
    """

    id: str
    statement: str
    expected: str
    check: Callable[[Any], tuple[Decision, Any]]

    def evaluate(self, records) -> dict[str, Any]:
        """The claim's entry in metrics.json. Records that cannot decide it (a failed job, a
        check that raised) make it ``undecided``, with the reason in ``error``: a claim on the
        seeds that happened to succeed is not a claim on the sweep."""
        result = {"id": self.id, "statement": self.statement, "expected": self.expected}
        # A user's learner (lab run --learner) is scored beside the paper's, never in its claims.
        added = {c.name for c in getattr(getattr(records, "experiment", None), "added_conditions", ())}
        failed = [r for r in getattr(records, "failed", []) if r.get("condition") not in added]
        if failed:
            return {**result, **_undecided(), "measured": None,
                    "error": f"incomplete: {len(failed)} job(s) failed; claims need every job"}
        try:
            decision, measured = self.check(records)
        except Exception as exc:
            return {**result, **_undecided(), "measured": None, "error": f"{type(exc).__name__}: {exc}"}
        if not isinstance(decision, Decision):
            raise TypeError(f"claim {self.id!r}: check must return (Decision, measured), got {type(decision).__name__}")
        return {**result, "verdict": decision.verdict, "holds": decision.holds, "decision": decision.as_dict(),
                "measured": measured}


def _undecided() -> dict[str, Any]:
    return {"verdict": "undecided", "holds": None, "decision": None}


def claim(id: str, statement: str, *, expected: str) -> Callable[[Callable], Claim]:
    """Decorator: turn ``check(records) -> (decision, measured)`` into a ``Claim``."""

    def wrap(check: Callable) -> Claim:
        return Claim(id=id, statement=statement, expected=expected, check=check)

    return wrap


def verdict_counts(claims: Sequence[Mapping[str, Any]]) -> dict[str, int]:
    """How many of a metrics.json's claims hold, fail and are undecided."""
    return {v: sum(c["verdict"] == v for c in claims) for v in VERDICTS}


@dataclass(frozen=True)
class GoldenTolerance:
    """How far a quick-scale curve may move before the regression test fails.

    ``|now - golden| <= atol + rtol * |golden|`` per value; ``why`` says why that is enough
    (and is printed with every mismatch).
    """

    atol: float = 0.0
    rtol: float = 0.0
    why: str = "bit-identical: same seed and versions give the same numbers"


@dataclass(frozen=True)
class Experiment:
    """A registered experiment.

    Attributes:
        name: the id used by ``lab run NAME``.
        figure: the paper figure or table it reproduces (e.g. "001 Fig. 4").
        description: one paragraph for the report.
        conditions: the conditions, in the order figures and tables show them.
        scales: at least ``quick`` and ``full``.
        run: ``run(condition, seed, scale) -> record``; the record is a JSON-serialisable dict
            with optional keys ``curves`` ({metric: [value per trial]}), ``metrics``
            ({name: number}) and ``arrays`` ({name: list}) for figures.
        figures: functions ``(records, out_dir) -> list[Path]``: the figures, and any other
            output made from the records (a dataset, a table); the report shows images and
            links the rest.
        claims: ``Claim`` objects.
        aggregates: optional ``records -> dict`` of extra named numbers for metrics.json.
        golden: tolerance of the golden regression test.
        golden_arrays: the record arrays the claims or aggregates read, kept in the golden file
            beside every curve and metric (``lab.harness.golden``).
        summary: ``metrics.json dict -> str``, the experiment's README paragraph, every number in
            it read from the metrics (``lab.harness.readme``).
        settings: the experiment's options a user may change at any scale (``lab run NAME
            --set KEY=VALUE``), with their defaults; every scale's parameters include them, so
            records made with other settings are other-scale records, never mixed in.
        check_settings: ``settings -> None``, raising ``ValueError`` naming a value the
            experiment cannot run with; called on every changed setting before any job runs.
        learner_params: for an experiment that scores policy learners, the parameters of the
            condition that scores a learner from outside the lab (``lab run NAME --learner SPEC``;
            ``lab.learners.policy_id.external``), to which ``with_learners`` adds ``LEARNER`` (the
            spec) and, for a regressor, ``window``; ``run`` scores that learner as it scores its
            own (``make_learner(spec, seed, condition.params.get("window", 1))``). None: it takes none.
        learner_table: ``records -> rows``, one per learner (the experiment's own, then each
            added one) with its scores (``lab.harness.aggregate.learner_row``), for metrics.json's
            ``learners`` and the report.
        added_conditions: the conditions ``with_learners`` added (the claims never read them).
    """

    name: str
    figure: str
    description: str
    conditions: Sequence[Condition]
    scales: Mapping[str, Scale]
    run: Callable[[Condition, int, Scale], dict[str, Any]]
    figures: Sequence[Callable[[Any, Path], list[Path]]] = ()
    claims: Sequence[Claim] = ()
    aggregates: Callable[[Any], dict[str, Any]] | None = None
    golden: GoldenTolerance = GoldenTolerance()
    golden_arrays: Sequence[str] = ()
    summary: Callable[[dict[str, Any]], str] | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)
    check_settings: Callable[[Mapping[str, Any]], None] | None = None
    learner_params: Mapping[str, Any] | None = None
    learner_table: Callable[[Any], list[dict[str, Any]]] | None = None
    added_conditions: tuple[Condition, ...] = ()
    source_file: str = ""

    def __post_init__(self):
        for required in ("quick", "full"):
            if required not in self.scales:
                raise ValueError(f"experiment {self.name!r}: scales must include {required!r}")
        names = [c.name for c in self.conditions]
        if len(set(names)) != len(names) or not names:
            raise ValueError(f"experiment {self.name!r}: condition names must be unique and non-empty, got {names}")
        ids = [c.id for c in self.claims]
        if len(set(ids)) != len(ids):
            raise ValueError(f"experiment {self.name!r}: claim ids must be unique, got {ids}")

    def with_learners(self, specs: Sequence[str], window: int = 1) -> Experiment:
        """This experiment with one more condition per learner spec (``"package.module:Name"``
        or ``"path/to/file.py:Name"``), named by its ``Name``; each spec is imported and its
        learner made once here, so that a bad one is refused before any job runs. ``window``
        joins the parameters of a regressor's condition only (the others do not read it)."""
        from lab.learners.policy_id.external import LearnerSpecError, WindowRegressorPolicy, learner_label, make_learner
        from lab.learners.policy_id.registry import POLICY_LEARNERS

        if isinstance(window, bool) or not isinstance(window, int) or window < 1:
            raise SettingError(f"--learner-window must be an integer >= 1, got {window!r}")
        if not specs:
            if window != 1:
                raise SettingError("--learner-window is the window of a regressor given with --learner; none is given")
            return self
        if self.learner_params is None:
            raise SettingError(f"experiment {self.name!r} scores no policy learner, so it takes no --learner")
        # The lab's learner names too: an experiment names its metrics and aggregates by them.
        # Compared without case: a condition is a folder, and some file systems ignore case.
        taken = {**{name: f"the lab's learner {name!r}" for name in POLICY_LEARNERS},
                 **{c.name: f"the experiment's condition {c.name!r}" for c in self.conditions}}
        taken = {name.casefold(): what for name, what in taken.items()}
        conditions = []
        for spec in specs:
            try:
                name = learner_label(spec)
                if name.casefold() in taken:
                    raise SettingError(f"learner {spec!r} is named {name!r}, as is {taken[name.casefold()]}; give it "
                                       "another name")
                learner = make_learner(spec, seed=0, window=window)
            except LearnerSpecError as error:
                raise SettingError(str(error)) from None
            taken[name.casefold()] = f"learner {spec!r}"
            params = {**self.learner_params, LEARNER: spec}
            if isinstance(learner, WindowRegressorPolicy):
                params["window"] = window
            conditions.append(Condition(name, params))
        return self.with_conditions(tuple(conditions))

    def with_conditions(self, conditions: Sequence[Condition]) -> Experiment:
        """This experiment with ``conditions`` added after its own (a sweep's worker rebuilds
        ``with_learners``'s experiment this way)."""
        if not conditions:
            return self
        return replace(self, conditions=(*self.conditions, *conditions),
                                   added_conditions=(*self.added_conditions, *conditions))

    def condition(self, name: str) -> Condition:
        for c in self.conditions:
            if c.name == name:
                return c
        raise KeyError(f"experiment {self.name!r} has no condition {name!r}; conditions: {[c.name for c in self.conditions]}")

    def scale(self, name: str, seeds: int | None = None, settings: Mapping[str, Any] | None = None) -> Scale:
        """Scale ``name`` with ``seeds`` (default: its own) and the experiment's ``settings``
        (its defaults, changed by ``settings``; an unknown key is refused by name)."""
        if name not in self.scales:
            raise KeyError(f"experiment {self.name!r} has no scale {name!r}; scales: {sorted(self.scales)}")
        base = self.scales[name]
        unknown = sorted(set(settings or {}) - set(self.settings))
        if unknown:
            raise SettingError(f"experiment {self.name!r} has no setting {unknown[0]!r}; settings: "
                               f"{dict(self.settings) or 'none'}")
        if settings and self.check_settings is not None:
            try:
                self.check_settings({**self.settings, **settings})
            except ValueError as error:
                given = ", ".join(f"{k}={v!r}" for k, v in settings.items())
                raise SettingError(f"experiment {self.name!r} cannot run with {given}: {error}") from None
        if seeds is not None and seeds < 1:
            raise ValueError(f"--seeds must be >= 1, got {seeds}")
        if seeds is None and not self.settings:
            return base
        return Scale(name=base.name, seeds=base.seeds if seeds is None else seeds,
                     params={**base.params, **self.settings, **(settings or {})})
