"""Apply each hand-written mutant (``catalogue.MUTANTS``) to a scratch copy of the checkout, one
at a time, run the tests it names, and report which kill it. ``make mutants`` runs it; it is not
part of ``make test`` (each mutant reruns golden experiments: ~10-20 min for all).

    python tools/mutants/run.py [NAME ...]       # all mutants, or those named

Exit 1 if any mutant survives (its tests all pass) or cannot be applied (its snippet is not in
its file exactly once: the catalogue has drifted from the code).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from catalogue import MUTANTS, Mutant  # noqa: E402


def scratch_copy(target: Path) -> None:
    """The checkout's tracked files (as committed and as edited) copied to ``target``."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout.split(b"\0")
    for name in filter(None, (f.decode() for f in files)):
        if name.startswith("full_results/"):
            continue  # records are outputs, not code: a mutant never needs them
        source, destination = ROOT / name, target / name
        if source.is_file():
            destination.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, destination)


def run_mutant(mutant: Mutant, copy: Path) -> tuple[str, float, str]:
    """('killed' | 'survived' | 'unapplicable', seconds, detail)."""
    path = copy / mutant.file
    original = path.read_text(encoding="utf-8")
    if original.count(mutant.find) != 1:
        return "unapplicable", 0.0, f"{mutant.file} holds the snippet {original.count(mutant.find)} times, not once"
    path.write_text(original.replace(mutant.find, mutant.replace), encoding="utf-8")
    started = time.perf_counter()
    try:
        env = {**os.environ, "PYTHONPATH": str(copy), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
        done = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", *mutant.tests],
                              cwd=copy, env=env, capture_output=True, text=True)
    finally:
        path.write_text(original, encoding="utf-8")
    seconds = time.perf_counter() - started
    failed = [line.split(" ")[1] for line in done.stdout.splitlines() if line.startswith("FAILED ")]
    if done.returncode == 1 and failed:
        return "killed", seconds, failed[0]
    if done.returncode == 0:
        return "survived", seconds, "every named test passed"
    return "unapplicable", seconds, f"pytest exit {done.returncode}: {done.stdout.strip().splitlines()[-1:]}"


def main(names: list[str]) -> int:
    chosen = [m for m in MUTANTS if not names or m.name in names]
    unknown = sorted(set(names) - {m.name for m in MUTANTS})
    if unknown:
        print(f"no mutant {unknown[0]!r}; the mutants: {[m.name for m in MUTANTS]}", file=sys.stderr)
        return 2
    outcomes = []
    with tempfile.TemporaryDirectory(prefix="lab-mutants-") as tmp:
        copy = Path(tmp)
        scratch_copy(copy)
        for mutant in chosen:
            outcome, seconds, detail = run_mutant(mutant, copy)
            outcomes.append(outcome)
            print(f"{outcome:<12} {seconds:6.1f} s  {mutant.name}: {detail}", flush=True)
    killed = outcomes.count("killed")
    print(f"{killed} of {len(chosen)} mutants killed")
    return 0 if killed == len(chosen) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
