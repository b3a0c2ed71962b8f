"""Count the places where one object reaches into another's private attributes.

An access is ``x._name`` (read, write or call) where ``x`` is not ``self``, ``cls`` or
``super()`` and ``_name`` is not a dunder: another object's, or another module's, private
state used as an interface (``os._exit``, public by its library's convention, is not counted). Usage: ``python tools/private_access.py [--list] [paths...]``
(default: lab/ experiments/ benchmarks/). Issue 36's measure; its closing note lists and
justifies each access that remains.
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OWN = {"self", "cls"}
# Public names that begin with an underscore by their library's convention, not privacy.
PUBLIC = {("os", "_exit")}


def _is_own(node: ast.expr) -> bool:
    if isinstance(node, ast.Name) and node.id in OWN:
        return True
    return (isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id == "super")


def private_accesses(path: Path) -> list[tuple[int, str]]:
    """(line, source text of the access) for each private access in ``path``."""
    source = path.read_text(encoding="utf-8")
    found = []
    for node in ast.walk(ast.parse(source, filename=str(path))):
        if not isinstance(node, ast.Attribute):
            continue
        name = node.attr
        if not name.startswith("_") or (name.startswith("__") and name.endswith("__")):
            continue
        if _is_own(node.value):
            continue
        if isinstance(node.value, ast.Name) and (node.value.id, name) in PUBLIC:
            continue
        found.append((node.lineno, ast.get_source_segment(source, node) or name))
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paths", nargs="*", default=["lab", "experiments", "benchmarks"])
    parser.add_argument("--list", action="store_true", help="print every access")
    args = parser.parse_args(argv)
    per_file: Counter[str] = Counter()
    for top in args.paths:
        top = (ROOT / top) if not Path(top).is_absolute() else Path(top)
        for path in sorted([top] if top.is_file() else top.rglob("*.py")):
            rel = path.relative_to(ROOT)
            for line, text in private_accesses(path):
                per_file[str(rel)] += 1
                if args.list:
                    print(f"{rel}:{line}: {text}")
    for name, count in per_file.most_common():
        print(f"{count:5d}  {name}")
    print(f"{sum(per_file.values()):5d}  total")
    return 0


if __name__ == "__main__":
    sys.exit(main())
