"""Records go stale when the code that computed them changes, and only then: a change to a
module the job imports recomputes; figures, claims, prose and the harness do not. ``lab status``
says how many jobs are fresh, stale or missing, and writes nothing."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from lab.cli import main
from lab.harness import Condition, Experiment, Scale, registry, run_sweep
from lab.harness.fingerprint import code_fingerprint, import_closure
from lab.harness.runner import run_experiment
from lab.harness.status import _job_time_line, status
from lab.harness.sweep import FAILED, FRESH, MISSING, STALE, JobState

FIXTURES = Path(__file__).parent / "fixtures" / "experiments"

# A lab-like package and an experiment folder, read as files (never imported): the fingerprint
# is static, so the tree only has to exist.
TREE = {
    "lab/__init__.py": '''
        """The package."""
        def make():
            from lab.envs import build  # imported where it is used: still the job's code
            return build()
        ''',
    "lab/envs/__init__.py": "from .base import build\n",
    "lab/envs/base.py": "def build():\n    return 1\n",
    "lab/learners/__init__.py": '''
        import importlib
        _EXPORTS = {"Lazy": "lab.learners.lazy"}  # loaded on first use of the name
        def __getattr__(name):
            return getattr(importlib.import_module(_EXPORTS[name]), name)
        ''',
    "lab/learners/lazy.py": "class Lazy:\n    pass\n",
    "lab/learners/ctd/__init__.py": "from lab.learners.ctd.agent import Agent\n",
    "lab/learners/ctd/agent.py": '''
        """A learner."""
        from .. import rfwr
        from ..rfwr import fit as _fit
        class Agent:
            def learn(self, x):
                # a remark
                return _fit(x) + 1.0
        ''',
    "lab/learners/rfwr.py": "def fit(x):\n    return 2 * x\n",
    "lab/learners/unused.py": "VALUE = 3\n",
    "lab/harness/__init__.py": "from lab.harness.plots import draw\n",
    "lab/harness/plots.py": "def draw():\n    return None\n",
    "lab/cli.py": "import lab.learners.unused\n",
    "lab/domains/pendulum/constants.py": "G = 9.81\n",  # a package folder without __init__.py
    "experiments/_helper.py": '''
        from lab.domains.pendulum.constants import G
        def seconds(scale):
            return G * scale
        ''',
    "experiments/toy.py": '''
        """A toy experiment."""
        import numpy as np
        from lab.harness import Condition, Experiment, Scale, claim
        from lab.harness.plots import draw
        from lab.harness.stats import compare_mean_to
        from lab.learners.ctd import Agent as Learner
        from lab_experiments._helper import seconds

        STEPS = 3
        SMOOTHING = 5
        UNUSED = 1

        def _steps(scale):
            return STEPS * scale.trials

        def run(condition, seed, scale):
            """The job."""
            import lab
            lab.make()
            return {"metrics": {"final": Learner().learn(seed) * _steps(scale) + seconds(1)}}

        @claim("positive", "It ends above zero", expected="t interval of the mean final above 0")
        def positive(records):
            return compare_mean_to(records.metric("a", "final"), 0.0, claim="greater"), None

        def figure(records, out_dir):
            return [draw(np.convolve(records.curve("a", "final"), np.ones(SMOOTHING)))]

        EXPERIMENT = Experiment(
            name="toy",
            figure="none",
            description="A toy.",
            conditions=(Condition("a", {"x": 1}),),
            scales={"quick": Scale("quick", 1), "full": Scale("full", 2)},
            run=run,
            figures=(figure,),
            claims=(positive,),
        )
        ''',
}


def _tree(root: Path) -> dict[str, list[Path]]:
    for name, text in TREE.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(textwrap.dedent(text).lstrip())
    return {"lab": [root / "lab"], "lab_experiments": [root / "experiments"]}


def _toy(root: Path, params=None) -> Experiment:
    def run(condition, seed, scale):  # stands in for the module's run: the fingerprint reads the file
        raise AssertionError("never called")

    return Experiment(name="toy", figure="none", description="", conditions=(Condition("a", params or {"x": 1}),),
                      scales={"quick": Scale("quick", 1), "full": Scale("full", 2)}, run=run,
                      source_file=str(root / "experiments" / "toy.py"))


def test_the_closure_follows_the_lab_and_experiment_modules_the_job_imports_from_the_files(tmp_path):
    roots = _tree(tmp_path)
    closure = import_closure(tmp_path / "experiments" / "toy.py", "lab_experiments.toy", roots)
    assert sorted(closure) == sorted([
        "lab",  # the parent of every lab module, and `import lab` inside run
        "lab.envs", "lab.envs.base",  # lab/__init__.py imports it inside a function; then a relative import
        "lab.learners", "lab.learners.ctd", "lab.learners.ctd.agent",
        "lab.learners.rfwr",  # `from .. import rfwr`: a module, so that module
        "lab_experiments._helper",
        "lab.domains.pendulum.constants",  # its folders have no __init__.py, so no code of their own
    ])
    assert closure["lab.learners.ctd"] == tmp_path / "lab" / "learners" / "ctd" / "__init__.py"
    # Never the harness or the command line, nor what only they import; never third-party code.
    assert not {"lab.harness", "lab.harness.plots", "lab.cli", "lab.learners.unused", "numpy"} & set(closure)
    # lab.learners runs as the parent of lab.learners.ctd, but its lazy names are loaded only
    # when the job takes one from it; then the module its table names counts.
    assert "lab.learners.lazy" not in closure
    toy = tmp_path / "experiments" / "toy.py"
    toy.write_text(toy.read_text().replace("    import lab\n", "    import lab\n    from lab.learners import Lazy\n"))
    closure = import_closure(toy, "lab_experiments.toy", roots)
    assert closure["lab.learners.lazy"] == tmp_path / "lab" / "learners" / "lazy.py"


def test_the_rule_works_from_whatever_files_exist_as_modules_move(tmp_path):
    roots = _tree(tmp_path)
    source = tmp_path / "experiments" / "toy.py"
    # lab.learners.rfwr becomes a package: the same import now means its __init__.py.
    (tmp_path / "lab" / "learners" / "rfwr.py").unlink()
    (tmp_path / "lab" / "learners" / "rfwr").mkdir()
    (tmp_path / "lab" / "learners" / "rfwr" / "__init__.py").write_text("from .core import fit\n")
    (tmp_path / "lab" / "learners" / "rfwr" / "core.py").write_text("def fit(x):\n    return 2 * x\n")
    closure = import_closure(source, "lab_experiments.toy", roots)
    assert closure["lab.learners.rfwr"].name == "__init__.py" and "lab.learners.rfwr.core" in closure


def _fingerprint_after(tmp_path, path: str, old: str, new: str, params=None) -> tuple[str, str]:
    roots = _tree(tmp_path)
    before = code_fingerprint(_toy(tmp_path), "a", roots)
    file = tmp_path / path
    text = file.read_text()
    assert old in text, old
    file.write_text(text.replace(old, new))
    return before, code_fingerprint(_toy(tmp_path, params), "a", roots)


@pytest.mark.parametrize("path, old, new", [
    ("lab/learners/ctd/agent.py", "return _fit(x) + 1.0", "return _fit(x) + 2.0"),  # a learner
    ("lab/learners/rfwr.py", "2 * x", "3 * x"),  # what the learner imports
    ("lab/envs/base.py", "return 1", "return 2"),  # imported inside a function
    ("lab/__init__.py", "return build()", "return build() + 0"),  # a parent package
    ("experiments/_helper.py", "G * scale", "G * scale * 2"),  # a shared helper of the experiments
    ("lab/domains/pendulum/constants.py", "9.81", "9.80665"),  # under a folder without __init__.py
    ("experiments/toy.py", "STEPS = 3", "STEPS = 4"),  # a constant the job function uses, through _steps
    ("experiments/toy.py", "seed) * _steps", "seed + 1) * _steps"),  # the job function itself
    ("experiments/toy.py", "lab.learners.ctd import Agent", "lab.learners.ctd.agent import Agent"),  # an import
])
def test_a_change_to_the_jobs_code_makes_its_records_stale(tmp_path, path, old, new):
    before, after = _fingerprint_after(tmp_path, path, old, new)
    assert before != after


@pytest.mark.parametrize("path, old, new", [
    ("experiments/toy.py", "SMOOTHING = 5", "SMOOTHING = 7"),  # a figure's constant
    ("experiments/toy.py", "np.ones(SMOOTHING)", "np.ones(SMOOTHING) / SMOOTHING"),  # a figure function
    ("experiments/toy.py", '0.0, claim="greater"', '0.5, claim="greater"'),  # a claim
    ("experiments/toy.py", 'expected="t interval of the mean final above 0"',
     'expected="t interval of the mean final above 0.5"'),  # a claim's statement
    ("experiments/toy.py", 'description="A toy."', 'description="A toy, reworded."'),  # the EXPERIMENT definition
    ("experiments/toy.py", "UNUSED = 1", "UNUSED = 2"),  # a constant nothing in the job uses
    ("experiments/toy.py", '"""The job."""', '"""The job, documented at length."""'),  # a docstring
    ("experiments/toy.py", "lab.make()\n", "lab.make()  # a comment\n\n"),  # a comment and a blank line
    ("lab/learners/ctd/agent.py", "# a remark", "# a longer remark"),  # a comment in a learner
    ("lab/learners/ctd/agent.py", '"""A learner."""', '"""A learner, documented."""'),  # a learner's docstring
    ("lab/harness/plots.py", "return None", "return 1"),  # analysis code
    ("lab/cli.py", "import lab.learners.unused", "import lab"),  # the command line
    ("lab/learners/unused.py", "VALUE = 3", "VALUE = 4"),  # a module the job does not import
    ("experiments/toy.py", "Agent as Learner", "Agent as Learner, Agent as Other"),  # a name beside the job's
])
def test_figures_claims_prose_and_the_harness_do_not(tmp_path, path, old, new):
    before, after = _fingerprint_after(tmp_path, path, old, new)
    assert before == after


def test_condition_parameters_count(tmp_path):
    before, after = _fingerprint_after(tmp_path, "experiments/toy.py", "UNUSED = 1", "UNUSED = 1", params={"x": 2})
    assert before != after


# --- through the store and the command line ----------------------------------------------------

JOB = '''
"""A toy experiment whose job uses a learner module of its own."""
from __future__ import annotations

from lab.harness import Condition, Experiment, Scale, claim
from lab.harness.stats import compare_means
from lab_experiments._toy_learner import learn

OFFSET = 1.0


def run(condition, seed, scale):
    return {"curves": {"value": [learn(seed) + condition.drift + OFFSET] * scale.trials},
            "metrics": {"final": learn(seed) + condition.drift + OFFSET}}


@claim("up_beats_flat", "up ends higher", expected="Welch's 95 % interval of final(up) - final(flat) above 0")
def up_beats_flat(records):
    return compare_means(records.metric("up", "final"), records.metric("flat", "final"), claim="greater"), None


EXPERIMENT = Experiment(
    name="toy-stale",
    figure="none (harness test)",
    description="Two conditions computed by a learner module.",
    conditions=(Condition("flat", {"drift": 0.0}), Condition("up", {"drift": 1.0})),
    scales={"quick": Scale("quick", seeds=3, params={"trials": 2}),
            "full": Scale("full", seeds=4, params={"trials": 3})},
    run=run,
    claims=(up_beats_flat,),
)
'''

LEARNER = '''
"""The toy learner."""


def learn(seed):
    return 0.5 * seed
'''


@pytest.fixture
def toy_folder(tmp_path, monkeypatch):
    folder = tmp_path / "experiments"
    folder.mkdir()
    (folder / "toy_stale.py").write_text(JOB)
    (folder / "_toy_learner.py").write_text(LEARNER)
    monkeypatch.setenv("LAB_EXPERIMENTS_PATH", f"{folder}:{FIXTURES}")
    yield folder
    for name in ("lab_experiments.toy_stale", "lab_experiments._toy_learner"):
        sys.modules.pop(name, None)
    registry._CACHE.pop((folder / "toy_stale.py").resolve(), None)


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new))


def _counts(text: str) -> dict[str, dict[str, int]]:
    """The table of ``lab status`` as {condition: {column: count}}."""
    lines = text.splitlines()
    header = next(i for i, line in enumerate(lines) if line.split()[:1] == ["condition"])
    columns = lines[header].split()[1:]
    rows = {}
    for line in lines[header + 1:]:
        cells = line.split()
        if len(cells) != len(columns) + 1 or not all(c.isdigit() for c in cells[1:]):
            break
        rows[cells[0]] = dict(zip(columns, map(int, cells[1:])))
    return rows


def _snapshot(root: Path) -> dict[str, int]:
    return {str(p): p.stat().st_mtime_ns for p in sorted(root.rglob("*"))}


def test_a_change_to_a_learner_module_makes_records_stale_and_lab_run_recomputes_only_those(tmp_path, toy_folder):
    out = tmp_path / "out"
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    run_sweep(experiment, experiment.scale("quick", seeds=2), out, progress=False)  # seed 2 not yet run
    record = json.loads((out / "toy-stale" / "runs" / "up" / "0.json").read_text())
    assert "lab_experiments._toy_learner" in record["code_parts"]  # what the job's code was, part by part
    assert {"numpy", "python"} <= set(record["versions"])  # and the third-party code it ran on
    assert _counts(status(experiment, quick=True, out_dir=out)) == {
        "flat": {"fresh": 2, "stale": 0, "missing": 1, "failed": 0},
        "up": {"fresh": 2, "stale": 0, "missing": 1, "failed": 0},
        "all": {"fresh": 4, "stale": 0, "missing": 2, "failed": 0},
    }
    # Analysis and prose: still fresh.
    _edit(toy_folder / "toy_stale.py", 'claim="greater"), None', 'claim="less"), None')
    _edit(toy_folder / "_toy_learner.py", '"""The toy learner."""', '"""The toy learner, explained."""\n# why')
    assert _counts(status(experiment, quick=True, out_dir=out))["all"] == {"fresh": 4, "stale": 0, "missing": 2,
                                                                           "failed": 0}
    # The learner: stale, and status says which module changed.
    _edit(toy_folder / "_toy_learner.py", "0.5 * seed", "0.25 * seed")
    text = status(experiment, quick=True, out_dir=out)
    assert _counts(text)["all"] == {"fresh": 0, "stale": 4, "missing": 2, "failed": 0}
    assert "changed since the stale records ran: lab_experiments._toy_learner (4 records)" in text
    assert "would compute 6 job(s) and keep 0" in text
    with pytest.warns(UserWarning) as caught:
        result = run_sweep(experiment, experiment.scale("quick"), out, progress=False)
    assert (result.ran, result.skipped) == (6, 0)
    messages = [str(w.message) for w in caught]  # one per change, naming it and the jobs it stales
    assert messages == [f"{out / 'toy-stale' / 'runs'}: 4 record(s) computed by other code or condition parameters "
                        "(changed: lab_experiments._toy_learner); recomputing flat/0-1, up/0-1"]
    assert _counts(status(experiment, quick=True, out_dir=out))["all"] == {"fresh": 6, "stale": 0, "missing": 0,
                                                                           "failed": 0}


def test_lab_status_prints_fresh_stale_missing_and_failed_and_writes_nothing(tmp_path, toy_folder, capsys):
    out = tmp_path / "out"
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    run_sweep(experiment, experiment.scale("quick"), out, progress=False)
    _edit(toy_folder / "toy_stale.py", "OFFSET = 1.0", "OFFSET = 2.0")  # the job's own code
    (out / "toy-stale" / "runs" / "up" / "1.json").unlink()
    (out / "toy-stale" / "runs" / "up" / "2.json").write_text('{"condition": "up", "se')  # cut off mid-write
    run_experiment("toy-failing", quick=True, out_dir=out, progress=False)
    before = _snapshot(out)

    assert main(["status", "toy-stale", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert _counts(text) == {
        "flat": {"fresh": 0, "stale": 3, "missing": 0, "failed": 0},
        "up": {"fresh": 0, "stale": 1, "missing": 2, "failed": 0},  # the unreadable record counts as missing
        "all": {"fresh": 0, "stale": 4, "missing": 2, "failed": 0},
    }
    assert "job function (4 records)" in text and "counted as missing" in text and "2.json" in text
    assert main(["status", "toy-failing", "--quick", "--out", str(out)]) == 0
    assert _counts(capsys.readouterr().out) == {
        "flat": {"fresh": 3, "stale": 0, "missing": 0, "failed": 0},
        "boom": {"fresh": 0, "stale": 0, "missing": 0, "failed": 3},
        "all": {"fresh": 3, "stale": 0, "missing": 0, "failed": 3},
    }
    # --seeds beyond what ran: missing, and the ones on disk beyond a smaller --seeds are named.
    assert main(["status", "toy-failing", "--quick", "--seeds", "5", "--out", str(out)]) == 0
    assert _counts(capsys.readouterr().out)["flat"] == {"fresh": 3, "stale": 0, "missing": 2, "failed": 0}
    assert main(["status", "toy-failing", "--quick", "--seeds", "1", "--out", str(out)]) == 0
    assert "4 more record(s) of seeds 1 and up" in capsys.readouterr().out
    assert _snapshot(out) == before  # nothing written, nothing removed


def test_lab_status_reports_records_of_another_scale_instead_of_raising(tmp_path, toy_folder, capsys):
    out = tmp_path / "out"
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    run_sweep(experiment, experiment.scale("full", seeds=2), out, progress=False)
    assert main(["status", "toy-stale", "--quick", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert _counts(text)["all"] == {"fresh": 0, "stale": 0, "missing": 2, "failed": 0, "other-scale": 4}
    assert "would refuse to run" in text and "--force" in text
    assert main(["status", "toy-stale", "--out", str(out)]) == 0  # the full scale: 2 of 4 seeds recorded
    assert _counts(capsys.readouterr().out)["all"] == {"fresh": 4, "stale": 0, "missing": 4, "failed": 0}


def test_metrics_and_report_state_the_runs_per_condition_against_the_scale(tmp_path, toy_folder):
    from lab.harness.report import render_report

    experiment = registry.load_file(toy_folder / "toy_stale.py")
    full, _ = run_experiment(experiment, seeds=4, out_dir=tmp_path / "full", progress=False)
    reduced, _ = run_experiment(experiment, seeds=2, out_dir=tmp_path / "reduced", progress=False)
    on_disk = json.loads((tmp_path / "reduced" / "toy-stale" / "metrics.json").read_text())
    assert on_disk["runs"]["per_condition"] == {"flat": 2, "up": 2} and on_disk["runs"]["reduced"] is True
    assert full["runs"]["statement"] == "4 runs per condition (full scale: 4)"
    assert reduced["runs"]["statement"] == ("2 runs per condition (full scale: 4); reduced with --seeds 2: "
                                            "not the full-scale protocol")
    report = render_report([full, reduced], tmp_path)
    assert "Runs: 4 runs per condition (full scale: 4)." in report
    assert "Runs: 2 runs per condition (full scale: 4); reduced with --seeds 2: not the full-scale protocol." in report
    assert "| 4 (full: 4) |" in report and "| **2 (full: 4), --seeds 2** |" in report
    failing, _ = run_experiment("toy-failing", quick=True, out_dir=tmp_path / "failing", progress=False)
    assert failing["runs"]["statement"] == ("runs per condition: flat 3, boom 0 of 3 seeds "
                                            "(3 job(s) failed; quick scale: 3)")


def test_a_job_that_loads_mjcf_models_depends_on_the_model_files(tmp_path, monkeypatch):
    """Part (d): an experiment whose code can compile MJCF models counts every file of the
    models' folder (its prose excepted); one whose code cannot does not."""
    import shutil

    from lab.harness import get_experiment
    from lab.harness.fingerprint import job_code
    from lab.sim import model as sim_model

    swingup = get_experiment("swingup-ctd")
    parts = job_code(swingup).parts({})
    assert "models/pendulum/pendulum.xml" in parts and "models/common/visual.xml" in parts
    assert not any(name.endswith(".md") for name in parts)
    before = code_fingerprint(swingup, "scratch")
    copy = tmp_path / "models"
    shutil.copytree(sim_model.models_dir(), copy)
    monkeypatch.setattr(sim_model, "models_dir", lambda: copy)
    assert code_fingerprint(swingup, "scratch") == before  # the same bytes elsewhere
    (copy / "README.md").write_text("prose only")
    assert code_fingerprint(swingup, "scratch") == before
    xml = copy / "pendulum" / "pendulum.xml"
    xml.write_text(xml.read_text().replace('damping="0.01"', 'damping="0.02"'))
    assert code_fingerprint(swingup, "scratch") != before


def _domains_tree(root: Path) -> dict[str, list[Path]]:
    """A lab with two domains found by discovery, each claiming its model folder, and a shared
    folder no domain claims; experiments name a domain by name or by env id."""
    files = {
        "lab/__init__.py": "",
        "lab/sim/__init__.py": "",
        "lab/sim/model.py": "def load_model(name):\n    return name\n",
        "lab/domains/__init__.py": "import importlib, pkgutil\nfor info in pkgutil.iter_modules(__path__):\n"
                                   "    importlib.import_module(f'{__name__}.{info.name}')\n",
        "lab/domains/alpha/__init__.py": "from lab.domains.alpha.tasks import Alpha\nTASK = 'lab/Alpha-v0'\n",
        "lab/domains/alpha/tasks.py": "import lab.sim.model\nclass Alpha:\n    model_name = 'alpha'\n",
        "lab/domains/beta/__init__.py": "from lab.domains.beta.tasks import Beta\nTASK = 'lab/Beta-v0'\n",
        "lab/domains/beta/tasks.py": "import lab.sim.model\nclass Beta:\n    model_name = 'beta'\n",
        "experiments/by_name.py": "import lab.domains\ndef run(condition, seed, scale):\n"
                                  "    return lab.domains.make('alpha/balance')\n",
        "experiments/by_env_id.py": "import lab.domains\ndef run(condition, seed, scale):\n"
                                    "    return lab.domains.make('lab/Beta-v0')\n",
        "models/alpha/alpha.xml": "<mujoco/>", "models/beta/beta.xml": "<mujoco/>",
        "models/common/visual.xml": "<mujoco/>",
    }
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return {"lab": [root / "lab"], "lab_experiments": [root / "experiments"]}


def _experiment(root: Path, module: str) -> Experiment:
    def run(condition, seed, scale):  # stands in for the module's run: the fingerprint reads the file
        raise AssertionError("never called")

    return Experiment(name=module, figure="none", description="", conditions=(Condition("a", {}),),
                      scales={"quick": Scale("quick", 1), "full": Scale("full", 2)}, run=run,
                      source_file=str(root / "experiments" / f"{module}.py"))


def test_a_job_reaches_the_domain_it_names_and_its_models_and_no_other(tmp_path, monkeypatch):
    """Domains are found by discovery, so a job's code holds the domains it names (``"alpha"``,
    ``"alpha/balance"``, an env id ``"lab/Beta-v0"``) with their model folders and the shared
    ones; adding or editing another domain, or its models, leaves its records fresh."""
    from lab.harness.fingerprint import job_code
    from lab.sim import model as sim_model

    roots = _domains_tree(tmp_path)
    monkeypatch.setattr(sim_model, "models_dir", lambda: tmp_path / "models")
    by_name, by_env_id = _experiment(tmp_path, "by_name"), _experiment(tmp_path, "by_env_id")
    parts = set(job_code(by_name, roots).texts)
    assert {"lab.domains.alpha", "lab.domains.alpha.tasks", "models/alpha/alpha.xml", "models/common/visual.xml"} <= parts
    assert not any("beta" in part for part in parts)
    assert "lab.domains.beta.tasks" in job_code(by_env_id, roots).texts
    assert not any("alpha" in part for part in job_code(by_env_id, roots).texts)

    def fingerprint():
        return code_fingerprint(by_name, "a", roots)

    before = fingerprint()
    (tmp_path / "lab/domains/gamma").mkdir()
    (tmp_path / "lab/domains/gamma/__init__.py").write_text("class Gamma:\n    model_name = 'gamma'\n")
    (tmp_path / "models/gamma").mkdir()
    (tmp_path / "models/gamma/gamma.xml").write_text("<mujoco/>")
    (tmp_path / "models/beta/beta.xml").write_text("<mujoco><option timestep='0.01'/></mujoco>")
    (tmp_path / "lab/domains/beta/tasks.py").write_text("import lab.sim.model\nclass Beta:\n    model_name = 'beta'\nX = 2\n")
    assert fingerprint() == before
    (tmp_path / "models/common/visual.xml").write_text("<mujoco><visual/></mujoco>")
    shared = fingerprint()
    assert shared != before
    (tmp_path / "models/alpha/alpha.xml").write_text("<mujoco><option timestep='0.01'/></mujoco>")
    assert fingerprint() != shared


def test_lab_status_judges_the_job_time_to_come_from_the_recorded_wall_times(tmp_path):
    """A stale or failed job counts its own record's wall time, a missing one its condition's
    median, a fresh one nothing; a condition with no record at all is named, not guessed."""
    def state(condition, seed, kind, wall=None):
        record = None if wall is None else {"status": "ok", "wall_time_s": wall}
        return JobState(condition, seed, kind, tmp_path / f"{condition}{seed}.json", record)

    states = [state("a", 0, FRESH, 30.0), state("a", 1, STALE, 60.0), state("a", 2, FAILED, 120.0),
              state("a", 3, MISSING), state("b", 0, MISSING), state("b", 1, MISSING)]
    line = _job_time_line(states)  # 60 + 120 + median(30, 60, 120) = 240 s
    assert line == ("job time, from the recorded wall times: 4.0 min (1 job(s) without a record of their own "
                    "counted at their condition's median), and no record to judge 2 job(s) of b by")
    assert _job_time_line([state("a", 0, STALE, 7200.0)]) == "job time, from the recorded wall times: 2.0 h"
    assert _job_time_line([state("b", 0, MISSING)]) == "job time, from the recorded wall times: no record to judge 1 job(s) of b by"


# --- verify, then re-stamp --------------------------------------------------------------------


def _lab_cli(*args: str, folder: Path) -> subprocess.CompletedProcess:
    """The lab's command in a fresh process: it loads the experiment files as they are now (this
    process has them loaded as they were)."""
    env = {**os.environ, "LAB_EXPERIMENTS_PATH": f"{folder}:{FIXTURES}"}
    return subprocess.run([sys.executable, "-m", "lab.cli", *args], capture_output=True, text=True, env=env)


def _records(out: Path) -> dict[str, dict]:
    return {f"{p.parent.name}/{p.stem}": json.loads(p.read_text()) for p in sorted((out / "toy-stale" / "runs").rglob("*.json"))}


def test_a_neutral_refactor_is_verified_and_re_stamped_and_the_marks_survive_until_a_recompute(tmp_path, toy_folder):
    out = tmp_path / "out"
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    run_sweep(experiment, experiment.scale("quick"), out, progress=False)  # 2 conditions x 3 seeds
    computed = _records(out)
    _edit(toy_folder / "toy_stale.py", "OFFSET = 1.0", "OFFSET = 0.5 + 0.5")  # the same number, other code
    assert _counts(status(experiment, quick=True, out_dir=out))["all"]["stale"] == 6

    done = _lab_cli("verify", "toy-stale", "--out", str(out), "--restamp", folder=toy_folder)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "2 of 2 recomputed record(s) identical" in done.stdout  # one per condition (>= 10 % of 6)
    after = _records(out)
    verified = ["flat/0", "up/0"]
    for key, record in after.items():
        old = computed[key]
        assert record["curves"] == old["curves"] and record["metrics"] == old["metrics"]
        assert record["code_fingerprint"] != old["code_fingerprint"]  # the current code's now
        if key in verified:  # recomputed by the current code: no mark
            assert "restamped" not in record
        else:
            assert record["restamped"]["from_fingerprint"] == old["code_fingerprint"]
            assert record["restamped"]["computed_fingerprint"] == old["code_fingerprint"]
            assert record["restamped"]["verified"] == verified
            assert record["wall_time_s"] == old["wall_time_s"]  # nothing else of the record moves
    text = status(experiment, quick=True, out_dir=out)
    assert _counts(text)["all"] == {"fresh": 2, "restamped": 4, "stale": 0, "missing": 0, "failed": 0}
    assert "would compute 0 job(s) and keep 6" in text and "4 fresh record(s) were re-stamped" in text

    # A second neutral change: re-stamped again, still naming the code that computed the numbers.
    _edit(toy_folder / "toy_stale.py", "OFFSET = 0.5 + 0.5", "OFFSET = 2.0 / 2.0")
    done = _lab_cli("verify", "toy-stale", "--out", str(out), "--restamp", folder=toy_folder)
    assert done.returncode == 0, done.stdout + done.stderr
    again = _records(out)
    assert again["up/2"]["restamped"]["computed_fingerprint"] == computed["up/2"]["code_fingerprint"]
    assert again["up/2"]["restamped"]["from_fingerprint"] == after["up/2"]["code_fingerprint"]

    # The marks survive a load (lab run keeps every record and counts them apart) ...
    registry._CACHE.pop((toy_folder / "toy_stale.py").resolve(), None)
    sys.modules.pop("lab_experiments.toy_stale", None)
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    metrics, result = run_experiment(experiment, quick=True, out_dir=out, progress=False)
    assert (result.ran, result.skipped) == (0, 6)
    assert metrics["provenance"] == {"computed": 2, "restamped": 4}
    from lab.harness.report import render_report
    assert "| 2 / 4 |" in render_report([metrics], out) and "4 re-stamped with its fingerprint" in render_report([metrics], out)
    # ... and a recompute clears them.
    metrics, result = run_experiment(experiment, quick=True, out_dir=out, progress=False, force=True)
    assert result.ran == 6 and metrics["provenance"] == {"computed": 6, "restamped": 0}
    assert not any("restamped" in r for r in _records(out).values())


def test_a_one_ulp_change_in_a_job_refuses_the_re_stamp_and_writes_nothing(tmp_path, toy_folder):
    out = tmp_path / "out"
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    run_sweep(experiment, experiment.scale("quick"), out, progress=False)
    _edit(toy_folder / "toy_stale.py", "OFFSET = 1.0", "OFFSET = 1.0000000000000002")  # the next float up
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    done = _lab_cli("verify", "toy-stale", "--out", str(out), "--restamp", folder=toy_folder)
    assert done.returncode == 1
    runs = out / "toy-stale" / "runs"
    assert f"refused to re-stamp, nothing written: {runs / 'flat' / '0.json'}: curves.value[0]: 1.0 stored, " \
           "1.0000000000000002 now" in done.stdout
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # only the run lock came and went
    assert _counts(status(experiment, quick=True, out_dir=out))["all"]["stale"] == 6


def test_restamp_takes_its_own_sample(tmp_path, toy_folder):
    out = tmp_path / "out"
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    run_sweep(experiment, experiment.scale("quick"), out, progress=False)
    done = _lab_cli("verify", "toy-stale", "--out", str(out), "--restamp", "--seed", "1", folder=toy_folder)
    assert done.returncode != 0 and "takes no --seed" in done.stderr
    done = _lab_cli("verify", "toy-stale", "--out", str(out), "--restamp", folder=toy_folder)  # nothing stale
    assert done.returncode == 0 and "no stale record: nothing to re-stamp" in done.stdout
    done = _lab_cli("verify", "toy-stale", "--out", str(tmp_path / "empty"), folder=toy_folder)
    assert done.returncode == 2 and "no finished record to check against" in done.stderr


def _state(condition: str, seed: int, state: str = STALE, *, wall: float = 1.0, fingerprint: str = "old") -> JobState:
    return JobState(condition, seed, state, Path(f"{condition}/{seed}.json"),
                    {"code_fingerprint": fingerprint, "wall_time_s": wall, "status": "ok"})


def test_the_verification_sample_covers_every_condition_and_code_then_a_tenth_of_the_records_cheapest_first():
    from lab.harness.verify import verification_sample

    def picked(states):
        return [f"{s.condition}/{s.seed}" for s in verification_sample(states)]

    # 3 conditions x 10 seeds: one of each, the slowest included, is already 10 %.
    states = [_state(c, s, wall=w) for c, w in (("slow", 900.0), ("mid", 60.0), ("cheap", 2.0)) for s in range(10)]
    assert picked(states) == ["slow/0", "mid/0", "cheap/0"]
    # 2 conditions x 40 seeds: 8 records, the extra ones from the cheaper condition first, in turn.
    states = [_state(c, s, wall=w) for c, w in (("slow", 900.0), ("cheap", 2.0)) for s in range(40)]
    assert picked(states) == ["slow/0", "slow/1", "slow/2", "slow/3", "cheap/0", "cheap/1", "cheap/2", "cheap/3"]
    # Two codes stamped one condition's records: both are vouched for.
    states = [_state("a", s, fingerprint="x" if s < 5 else "y") for s in range(10)]
    assert picked(states) == ["a/0", "a/5"]
    # The stale records are the pool when there are any; else the fresh ones.
    states = [_state("a", 0, FRESH), _state("a", 1), _state("b", 0, FRESH), _state("b", 1, MISSING)]
    assert picked(states) == ["a/1"]
    assert picked([_state("a", 0, FRESH), _state("b", 3, FRESH), _state("b", 1, FAILED)]) == ["a/0", "b/3"]
    assert picked([_state("a", 0, MISSING)]) == []


def test_a_change_that_moves_one_condition_re_stamps_the_others_by_condition(tmp_path, toy_folder):
    out = tmp_path / "out"
    experiment = registry.load_file(toy_folder / "toy_stale.py")
    run_sweep(experiment, experiment.scale("quick"), out, progress=False)
    job = toy_folder / "toy_stale.py"
    job.write_text(job.read_text().replace("condition.drift + OFFSET", "1.5 * condition.drift + OFFSET"))
    done = _lab_cli("verify", "toy-stale", "--out", str(out), "--restamp", folder=toy_folder)
    assert done.returncode == 1 and f"{out / 'toy-stale' / 'runs' / 'up' / '0.json'}: curves.value[0]" in done.stdout
    done = _lab_cli("verify", "toy-stale", "--out", str(out), "--restamp", "--condition", "flat", folder=toy_folder)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "1 of 1 recomputed record(s) identical" in done.stdout  # flat/0 alone: >= 10 % of flat's 3
    assert _counts(status(experiment, quick=True, out_dir=out)) == {
        "flat": {"fresh": 1, "restamped": 2, "stale": 0, "missing": 0, "failed": 0},
        "up": {"fresh": 0, "restamped": 0, "stale": 3, "missing": 0, "failed": 0},
        "all": {"fresh": 1, "restamped": 2, "stale": 3, "missing": 0, "failed": 0},
    }
