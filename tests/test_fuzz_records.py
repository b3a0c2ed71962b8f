"""Property-based fuzzing of the result store (Hypothesis): a record file damaged in any way
that keeps or breaks its JSON is either used (and then aggregates) or refused with a
RecordError naming the file, never silently aggregated on fewer points, never a crash."""

from __future__ import annotations

import copy
import json
import os
import tempfile
from pathlib import Path

from hypothesis import given
from hypothesis import strategies as st

from lab.harness import Records, get_experiment, run_sweep
from lab.harness.aggregate import curves_csv, summarise
from lab.harness.store import RunStore
from lab.harness.sweep import UNREADABLE, job_states

FIXTURES = Path(__file__).parent / "fixtures" / "experiments"

json_values = st.recursive(
    st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=5),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=5), children, max_size=3),
    max_leaves=8,
)

# Where a mutation lands: (key path inside the record). Curves and metrics get most attention.
PATHS = [(), ("curves",), ("curves", "value"), ("metrics",), ("metrics", "final"), ("metrics", "pid"), ("status",),
         ("condition",), ("seed",), ("scale_fingerprint",), ("code_fingerprint",), ("error",)]


def _toy_sweep() -> tuple[object, object, Path]:
    # The toy experiments are found through LAB_EXPERIMENTS_PATH only while loading this one:
    # set for good, every later test in the session would see them among the lab's experiments.
    before = os.environ.get("LAB_EXPERIMENTS_PATH")
    os.environ["LAB_EXPERIMENTS_PATH"] = str(FIXTURES)
    try:
        experiment = get_experiment("toy-sweep")
    finally:
        if before is None:
            del os.environ["LAB_EXPERIMENTS_PATH"]
        else:
            os.environ["LAB_EXPERIMENTS_PATH"] = before
    scale = experiment.scale("quick")
    out = Path(tempfile.mkdtemp(prefix="lab-fuzz-"))
    run_sweep(experiment, scale, out, progress=False)
    return experiment, scale, out


EXPERIMENT, SCALE, OUT = _toy_sweep()
STORE = RunStore(OUT / "toy-sweep")
VICTIM = STORE.path("up", 1)
GOOD = json.loads(VICTIM.read_text())


@st.composite
def mutations(draw):
    record = copy.deepcopy(GOOD)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        parent, key = record, None
        for part in path[:-1]:
            parent = parent.get(part) if isinstance(parent, dict) else None
        if not isinstance(parent, dict) or not path:
            continue
        key = path[-1]
        action = draw(st.sampled_from(["delete", "replace", "truncate", "extend"]))
        if action == "delete":
            parent.pop(key, None)
        elif action == "replace":
            parent[key] = draw(json_values)
        elif isinstance(parent.get(key), list):
            cut = draw(st.integers(0, len(parent[key])))
            parent[key] = parent[key][:cut] if action == "truncate" else parent[key] + [draw(json_values)]
    text = json.dumps(record, allow_nan=True)
    if draw(st.booleans()) and draw(st.integers(0, 9)) == 0:  # sometimes not even JSON any more
        text = text[: draw(st.integers(0, len(text)))]
    return text


@given(mutations())
def test_a_damaged_record_is_used_only_if_it_aggregates_and_else_refused_naming_its_file(text):
    VICTIM.write_text(text)
    try:
        states = job_states(EXPERIMENT, SCALE, STORE)  # must not raise, whatever the file holds
        (state,) = [s for s in states if (s.condition, s.seed) == ("up", 1)]
        if state.state == UNREADABLE:
            assert str(VICTIM) in state.detail
            return
        if state.state != "fresh":
            return  # stale, failed, missing or another scale: recomputed, never aggregated
        usable = [s.record for s in states if s.state == "fresh"]
        records = Records(EXPERIMENT, usable)
        summary = summarise(records)  # a record that is used aggregates
        curves_csv(records)
        # ... on every point of every trial: nothing was quietly cut short.
        assert len(state.record["curves"]["value"]) == SCALE.trials
        final = summary["up"]["final"]  # every run is counted: finite, infinite ("not reached") or missing (NaN)
        assert final["finite"] + final["infinite"] + final["missing"] == 4
    finally:
        VICTIM.write_text(json.dumps(GOOD, allow_nan=True))
