"""One-off migration of 2026-12-16: re-stamp the full-scale records with the job-code fingerprint.

Issue 12 moved the lab's code into domain packages and learner subpackages without changing
any number, and replaced the record fingerprint (the experiment module's text) by the job-code
fingerprint of ``lab/harness/fingerprint.py``. The records here stay valid only by evidence:
every golden quick curve is identical after the refactor, and ``lab verify`` recomputed one
seed per condition at full scale identically (see ``full_results/README.md``, "Migrations").
This script then re-stamps a record only if it was current under the old rule for the code
of the last commit before the refactor (``BEFORE``): its stored ``code_fingerprint`` must equal
sha256(code_text(experiment module at BEFORE) + condition parameters + lab version)[:16], the
old rule, recomputed here. Nothing but ``code_fingerprint`` and ``code_parts`` changes; records
are rewritten atomically. Run from the repository root: ``python full_results/migrations/<this>``.
"""

from __future__ import annotations

import hashlib
import json
import subprocess
import sys
from pathlib import Path

import lab
from lab.harness.fingerprint import code_text, job_code
from lab.harness.registry import get_experiment
from lab.harness.store import RunStore

BEFORE = "a59f35c"  # the last commit before the refactor (issue 12)
EXPERIMENTS = ("swingup-ctd", "swingup-dyna", "swingup-ablation", "swingup-rbf-learner")
OUT = Path("full_results")


def old_fingerprint(module_source: bytes, filename: str, params: dict) -> str:
    """The rule records were stamped by before: the experiment module's code text, the
    condition's parameters and the lab's version."""
    text = json.dumps(dict(params), sort_keys=True, default=str)
    return hashlib.sha256(code_text(module_source, filename) + text.encode() + lab.__version__.encode()).hexdigest()[:16]


def main() -> int:
    restamped = refused = 0
    for name in EXPERIMENTS:
        experiment = get_experiment(name)
        module = f"experiments/{Path(experiment.source_file).name}"
        before = subprocess.run(["git", "show", f"{BEFORE}:{module}"], capture_output=True, check=True).stdout
        code = job_code(experiment)
        store = RunStore(OUT / name)
        for condition in experiment.conditions:
            expected_old = old_fingerprint(before, module, condition.params)
            for path in sorted(store.runs.glob(f"{condition.name}/*.json"), key=lambda p: int(p.stem)):
                record = store.read(condition.name, int(path.stem))
                if record["status"] != "ok" or record.get("code_fingerprint") != expected_old:
                    print(f"refused {path}: not current under the old rule at {BEFORE}", file=sys.stderr)
                    refused += 1
                    continue
                record["code_fingerprint"] = code.fingerprint(condition.params)
                record["code_parts"] = code.parts(condition.params)
                store.write(record)
                restamped += 1
    print(f"re-stamped {restamped} record(s), refused {refused}")
    return 1 if refused else 0


if __name__ == "__main__":
    sys.exit(main())
