"""The longest functions of the lab (lab/, experiments/, benchmarks/), by source lines
(decorators and docstrings included): ``python tools/long_functions.py [N]``. Issue 36's
measure; a function over 60 lines is split or its closing note says why not."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def functions(paths=("lab", "experiments", "benchmarks")) -> list[tuple[int, str]]:
    found = []
    for top in paths:
        for path in sorted((ROOT / top).rglob("*.py")):
            tree = ast.parse(path.read_text(encoding="utf-8"))
            for node in ast.walk(tree):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    start = min([node.lineno] + [d.lineno for d in node.decorator_list])
                    found.append((node.end_lineno - start + 1, f"{path.relative_to(ROOT)}:{node.lineno} {node.name}"))
    return sorted(found, reverse=True)


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 10
    for lines, where in functions()[:n]:
        print(f"{lines:5d}  {where}")
