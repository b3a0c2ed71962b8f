"""Where the lab's data folders are: in the repository, or inside an installed wheel.

The repository keeps ``models/``, ``experiments/`` and ``benchmarks/`` at its top level, where a
reader finds them; the wheel carries the same folders inside the package (``lab/models`` ...),
see ``[tool.hatch.build.targets.wheel.force-include]`` in pyproject.toml.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent


def resource_dir(name: str) -> Path:
    """The folder ``name`` (``"models"``, ``"experiments"``, ``"benchmarks"``) of this installation."""
    for candidate in (PACKAGE_DIR / name, PACKAGE_DIR.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"no {name}/ folder next to {PACKAGE_DIR}; is lfd-lab installed correctly?")


def repository_root() -> Path | None:
    """The source checkout this package runs from, or None when installed from a wheel."""
    root = PACKAGE_DIR.parent
    return root if (root / "pyproject.toml").is_file() and (root / "tests").is_dir() else None
