"""The result store: one JSON record per job, written atomically.

``DIR/NAME/runs/<condition>/<seed>.json`` appears only complete (``lab.atomic_io``), so a sweep
killed at any instant leaves either the old state or the whole new record, never half a file.
"""

from __future__ import annotations

import json
import math
import os
import socket
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from filelock import FileLock, Timeout

from lab.atomic_io import write_text_atomic


class RecordError(ValueError):
    """A record file exists but cannot be used (truncated, not JSON, wrong shape)."""


class FolderInUseError(OSError):
    """Another lab run holds the experiment's results folder."""


LOCK_NAME = ".lab-run.lock"  # in DIR/NAME: held by the one run that writes there
_LOCKS: dict[Path, FileLock] = {}  # one lock object per folder, so a run that holds it may take it again


@contextmanager
def folder_lock(root: Path) -> Iterator[None]:
    """Hold ``root``'s lock for the block (re-entrant within a thread), or raise
    :class:`FolderInUseError` at once, naming the folder and the run holding it: two runs
    writing one folder would compute the same jobs twice and delete each other's partial
    writes. The lock is an OS file lock, released however the holder dies, even by SIGKILL."""
    root = Path(root).resolve()
    root.mkdir(parents=True, exist_ok=True)
    # No soft-lock fallback: a lock file left by a killed holder must not look held.
    lock = _LOCKS.setdefault(root, FileLock(root / LOCK_NAME, fallback_to_soft=False))
    owner = root / (LOCK_NAME + ".owner")
    try:
        lock.acquire(timeout=0)
    except Timeout:
        try:
            holder = owner.read_text().strip()
        except OSError:
            holder = "another process"
        raise FolderInUseError(f"{root} is in use by another lab run ({holder}); wait for it to finish "
                               "or give this run another --out") from None
    outermost = lock.lock_counter == 1
    try:
        if outermost:
            write_text_atomic(owner, f"pid {os.getpid()} on {socket.gethostname()}\n")
        yield
    finally:
        if outermost:
            owner.unlink(missing_ok=True)
        lock.release()


def jsonable(value: Any) -> Any:
    """``value`` with numpy scalars and arrays turned into plain Python for JSON."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    return value


def finite_or_none(value: Any) -> Any:
    """Like ``jsonable`` but NaN/inf become None, for files read outside Python."""
    value = jsonable(value)
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, list):
        return [finite_or_none(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_json_atomic(path: Path, data: Any, *, strict: bool = False) -> None:
    """Write ``data`` as JSON to ``path`` atomically (temp file, fsync, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = finite_or_none(data) if strict else jsonable(data)
    text = json.dumps(payload, indent=1, sort_keys=False, allow_nan=not strict)
    write_text_atomic(path, text + "\n")


class RunStore:
    """The records of one experiment under ``root = DIR/NAME``."""

    def __init__(self, root: Path):
        self.root = Path(root)
        self.runs = self.root / "runs"

    def path(self, condition: str, seed: int) -> Path:
        return self.runs / condition / f"{seed}.json"

    def write(self, record: dict[str, Any]) -> Path:
        path = self.path(record["condition"], record["seed"])
        write_json_atomic(path, record)
        return path

    def read(self, condition: str, seed: int) -> dict[str, Any] | None:
        """The record of a job, None if there is none; RecordError naming the file if it is unusable."""
        path = self.path(condition, seed)
        if not path.exists():
            return None
        try:
            record = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            raise RecordError(f"{path}: not a complete JSON record ({exc})") from None
        if not isinstance(record, dict):
            raise RecordError(f"{path}: expected a JSON object, got {type(record).__name__}")
        for key in ("condition", "seed", "status"):
            if key not in record:
                raise RecordError(f"{path}: record has no {key!r} field")
        if record["condition"] != condition or record["seed"] != seed:
            raise RecordError(
                f"{path}: record says condition {record['condition']!r} seed {record['seed']}, "
                f"but lives at condition {condition!r} seed {seed}"
            )
        check_record(record, path)
        return record


RESTAMP_KEY = "restamped"  # a record's mark: {from_fingerprint, computed_fingerprint, verified, at}


def is_restamped(record: dict[str, Any] | None) -> bool:
    """Whether ``record`` holds its code fingerprint by verification (``lab verify --restamp``:
    a sample of its experiment's records recomputed identically) rather than by computation."""
    return isinstance(record, dict) and isinstance(record.get(RESTAMP_KEY), dict)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def check_record(record: dict[str, Any], path: Path | str) -> None:
    """RecordError naming ``path`` (a file, or the job) and the field unless ``record`` has the
    shape the harness aggregates: ``status`` "ok" with ``curves`` (name -> list of numbers) and
    ``metrics`` (name -> number), null or NaN for "not computed" and ±inf e.g. for "not reached"
    in either; or "failed" with an ``error`` string. A record damaged but still JSON would
    otherwise be aggregated on fewer points, or make every later run fail; the sweep checks each
    new record the same way, so a job that returns a bad one fails once, saying why."""
    status = record["status"]
    if status == "failed":
        if not isinstance(record.get("error"), str):
            raise RecordError(f"{path}: failed record has no 'error' message")
        return
    if status != "ok":
        raise RecordError(f"{path}: status is {status!r}; expected 'ok' or 'failed'")
    for key in ("curves", "metrics"):
        if not isinstance(record.get(key), dict):
            raise RecordError(f"{path}: ok record has no {key!r} object")
    for name, curve in record["curves"].items():
        if not isinstance(curve, list):
            raise RecordError(f"{path}: curves[{name!r}] is a {type(curve).__name__}, expected a list")
        bad = next((i for i, v in enumerate(curve) if not (v is None or _is_number(v))), None)
        if bad is not None:
            raise RecordError(f"{path}: curves[{name!r}][{bad}] is {curve[bad]!r}, expected a number")
    for name, value in record["metrics"].items():
        if not (value is None or _is_number(value)):
            raise RecordError(f"{path}: metrics[{name!r}] is {value!r}, expected a number")

