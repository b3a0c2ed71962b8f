"""What a record's code fingerprint covers: the code that computed its job, and nothing else.

A record is fresh while its fingerprint matches the current one. The fingerprint hashes

(a) the job function (the expression given as ``Experiment(run=...)``) and the module-level
    definitions of the experiment module it refers to, transitively: names used in ``run`` ->
    the module's top-level functions, classes, assignments and imported names of that name ->
    the names those use, and so on. Figures, claims, aggregates and the ``EXPERIMENT``
    definition are not reached from ``run`` and do not count;
(b) the modules the job can execute: the static import closure of the experiment module (every
    ``import`` and ``from ... import`` in it, inside functions too), followed through the
    modules of ``lab`` and of ``lab_experiments`` (the experiment folders, e.g.
    ``lab_experiments._swingup`` is ``experiments/_swingup.py``). ``lab.harness`` and
    ``lab.cli`` are analysis and plumbing and never count; third-party modules are not
    followed (the record carries their versions). Importing ``a.b.c`` runs ``a`` and ``a.b``
    too, so a module's parent packages are in the closure with it;
(c) the condition's parameters and the lab's version;
(d) when the closure holds ``lab.sim.model`` (which compiles the MJCF models), every file of the
    models' folder (``models/``: MJCF, meshes, textures; not its ``.md`` prose), byte for byte:
    a job's physics is as much its code as the Python is. A model folder that a domain package
    claims (a string ``model_name = "<folder>"`` or ``model="<folder>"`` in its code) counts
    only for the jobs whose closure holds that domain; unclaimed folders (``common/``) count
    for every such job.

Domains are reached by name: ``lab.domains`` imports its domain packages by discovery (a new
domain is a new folder, no edit to a shared file), and a string in a followed module that
names a domain (``"cartpole"``, ``"cartpole/balance"``) or one of its env ids (a ``"lab/..."``
string in the domain package's ``__init__.py``, e.g. ``"lab/CartPole-v0"``) counts as an import
of that domain's package, as ``lab.make("cartpole")`` runs it. So a job's records stay fresh
when another domain is added or edited.

(e) a condition whose ``learner`` parameter names a learner from outside the lab (``lab run NAME
    --learner package.module:Name`` or ``path/to/file.py:Name``): that learner's module, its
    parent packages and the modules under its own top-level package and ``lab`` that it imports,
    as in (b); a module of an installed distribution (a scikit-learn regressor) counts as that
    distribution's name and version instead (an edit to an installed package shows only with a
    new version: install your own package editable, and its files count). A single-file module's
    imports of other single-file modules beside it are not followed.

Every piece is hashed as ``code_text`` (docstrings, comments and blank lines dropped), so
prose never makes a record stale. The closure is found from the files that exist, not from a
list, so it follows modules as they move; it is conservative: a change anywhere in a module of
the closure recomputes, whether or not the job calls the changed function.

Import resolution: ``import A.B`` is module ``A.B`` (and ``A``, the name it binds); ``from A
import b`` is module ``A.b`` if that exists, else ``A``; relative imports are resolved against
the importing module; a package is its ``__init__.py`` (a folder without one has no code of its
own). A string that is the full dotted name of a followed module (``"lab.learners.rfwr"``, as
``importlib.import_module`` and lazy ``__getattr__`` tables take them) counts as an import of
it, except in a package that is in the closure only as the parent of an imported module (its
lazy names are not looked up by that import).
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import io
import json
import re
import tokenize
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

EXCLUDED = ("lab.harness", "lab.cli")  # analysis and plumbing: never part of a job's code
MODELS_MODULE = "lab.sim.model"  # compiles the MJCF models: a job that can run it depends on models/
DOMAINS_PACKAGE = "lab.domains"  # its subpackages are the domains, reached by name (module docstring)
EXPERIMENTS_PACKAGE = "lab_experiments"  # the package registry.load_file loads experiment modules into
JOB_PART = "job function"  # the names of the parts in a record's ``code_parts``
PARAMS_PART = "condition parameters"
VERSION_PART = "lab version"
LEARNER_PART = "learner"  # part (e), named with its spec
LEARNER_PARAM = "learner"  # the condition parameter that may name one (lab.harness.experiment.LEARNER)


def _decode(source: bytes) -> str:
    encoding, _ = tokenize.detect_encoding(io.BytesIO(source).readline)  # "utf-8-sig" drops a BOM
    return source.decode(encoding).replace("\r\n", "\n").replace("\r", "\n")


def _strip_prose(text: str, filename: str) -> bytes:
    rows = text.split("\n")  # not splitlines(): Python ends lines only at \n (and \r, gone in _decode)
    lines = [row.encode() for row in rows]  # UTF-8 bytes: the unit of ast's column offsets
    tree = ast.parse(text, filename=filename)
    docstrings, spans, literal_rows = set(), [], set()  # spans: (row, byte, end row, end byte), rows from 1
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) \
                    and isinstance(first.value.value, str):
                docstrings.add(first.value)
                spans.append((first.lineno, first.col_offset, first.end_lineno, first.end_col_offset))
    for node in ast.walk(tree):
        if isinstance(node, (ast.Constant, ast.JoinedStr)) and node not in docstrings \
                and node.end_lineno > node.lineno:
            literal_rows.update(range(node.lineno, node.end_lineno))
    for token in tokenize.generate_tokens(io.StringIO(text).readline):
        if token.type == tokenize.COMMENT:  # tokenize counts characters, ast and the blanking bytes
            (row, col), (_, end_col) = token.start, token.end
            row_text = rows[row - 1]
            spans.append((row, len(row_text[:col].encode()), row, len(row_text[:end_col].encode())))
    for row, col, end_row, end_col in sorted(spans, reverse=True):  # from the end: offsets stay valid
        if row == end_row:
            lines[row - 1] = lines[row - 1][:col] + lines[row - 1][end_col:]
        else:
            lines[row - 1] = lines[row - 1][:col]
            lines[row:end_row - 1] = [b""] * (end_row - 1 - row)
            lines[end_row - 1] = lines[end_row - 1][end_col:]
    return b"\n".join(line if row in literal_rows else line.rstrip()
                      for row, line in enumerate(lines, 1) if row in literal_rows or line.strip())


def code_text(source: bytes, filename: str) -> bytes:
    """The module's source as UTF-8 text without its docstrings, comments, trailing spaces and
    blank lines (those inside multi-line string literals are kept: they are data). Prose edits
    keep records fresh; formatting is code here (re-wrapping a line makes records stale). Text,
    not ``ast.dump``, whose form changes between Python versions."""
    return _strip_prose(_decode(source), filename)


# --- (b) the import closure ---------------------------------------------------------------

_NAMESPACE = Path()  # a package folder without __init__.py: importable, but no code of its own


def _find(module: str, roots: Mapping[str, Sequence[Path]]) -> tuple[Path | None, bool]:
    """``(file, is_package)`` of ``module`` under ``roots`` (top-level package -> its folders,
    searched in order as Python searches a package's ``__path__``); file None if there is no
    such module, ``_NAMESPACE`` for a folder without ``__init__.py``."""
    top, _, rest = module.partition(".")
    for root in roots.get(top, ()):
        base = Path(root).joinpath(*rest.split(".")) if rest else Path(root)
        if (base / "__init__.py").is_file():  # a package wins over a module of its name, as in Python
            return base / "__init__.py", True
        if rest and base.with_name(base.name + ".py").is_file():
            return base.with_name(base.name + ".py"), False
        if base.is_dir():
            return _NAMESPACE, True
    return None, False


_DOTTED = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+")  # a full module name, as a string would give it


def domain_packages(roots: Mapping[str, Sequence[Path]]) -> dict[str, Path]:
    """``{module: folder}`` of the domain packages (``lab/domains/<name>/__init__.py``)."""
    top, _, rest = DOMAINS_PACKAGE.partition(".")
    found: dict[str, Path] = {}
    for root in roots.get(top, ()):
        base = Path(root).joinpath(*rest.split("."))
        for init in sorted(base.glob("*/__init__.py")) if base.is_dir() else ():
            found.setdefault(f"{DOMAINS_PACKAGE}.{init.parent.name}", init.parent)
    return found


def _strings(path: Path) -> list[str]:
    tree = _parse(path)
    return [] if tree is None else [n.value for n in ast.walk(tree)
                                    if isinstance(n, ast.Constant) and isinstance(n.value, str)]


def domain_names(roots: Mapping[str, Sequence[Path]]) -> dict[str, str]:
    """The strings that name a domain, to its package: its folder name and its env ids (the
    ``"lab/..."`` strings of its ``__init__.py``)."""
    names: dict[str, str] = {}
    for module, folder in domain_packages(roots).items():
        names[folder.name] = module
        for text in _strings(folder / "__init__.py"):
            if text.startswith("lab/") and "/" not in text[4:]:
                names[text] = module
    return names


def claimed_models(roots: Mapping[str, Sequence[Path]]) -> dict[str, str]:
    """``{model folder: domain package}`` of the model folders the domains claim: the strings a
    domain's code assigns to ``model_name`` or passes as ``model=``."""
    claims: dict[str, str] = {}
    for module, folder in domain_packages(roots).items():
        for path in sorted(folder.rglob("*.py")):
            tree = _parse(path)
            for node in ast.walk(tree) if tree is not None else ():
                values = []
                if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == "model_name"
                                                        for t in node.targets):
                    values.append(node.value)
                elif isinstance(node, ast.keyword) and node.arg == "model":
                    values.append(node.value)
                for value in values:
                    if isinstance(value, ast.Constant) and isinstance(value.value, str):
                        claims.setdefault(value.value, module)
    return claims


def _excluded(module: str, excluded: Iterable[str]) -> bool:
    return any(module == e or module.startswith(e + ".") for e in excluded)


def _imports(tree: ast.AST, module: str, is_package: bool, roots: Mapping[str, Sequence[Path]], *,
             named_in_strings: bool = True, domains: Mapping[str, str] | None = None) -> set[str]:
    """The modules ``tree`` (the code of ``module``) imports anywhere, resolved by the rule in
    the module docstring; names not under ``roots`` are kept too (the caller drops them).
    ``import a.b.c`` binds ``a``, through which the names of ``a`` and ``a.b`` are reachable:
    all three count (``import a.b.c as m`` only ``a.b.c``). With ``named_in_strings``, so do
    modules under ``roots`` that a string names in full, and the domains (``domains``, as
    ``domain_names`` gives them) a string names."""
    package = module if is_package else module.rpartition(".")[0]
    named = domain_names(roots) if domains is None and named_in_strings else domains
    found: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                parts = alias.name.split(".")
                found.update(".".join(parts[:depth]) for depth in range(len(parts) if alias.asname else 1,
                                                                        len(parts) + 1))
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".") if package else []
                if node.level - 1 >= len(parts):
                    continue  # beyond the top-level package: Python refuses it too
                parts = parts[:len(parts) - (node.level - 1)]
                base = ".".join(parts + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            for alias in node.names:
                candidate = f"{base}.{alias.name}" if base else alias.name
                found.add(candidate if alias.name != "*" and _find(candidate, roots)[0] is not None else base)
        elif named_in_strings and isinstance(node, ast.Constant) and isinstance(node.value, str):
            if _DOTTED.fullmatch(node.value) and node.value.partition(".")[0] in roots \
                    and _find(node.value, roots)[0] is not None:
                # A module named in full by a string: imported at run time (importlib.import_module,
                # a package's lazy __getattr__ table), so counted like an import.
                found.add(node.value)
            else:  # a domain by name or env id, as lab.make and the suite take them
                domain = named.get(node.value) or named.get(node.value.partition("/")[0])
                if domain is not None:
                    found.add(domain)
    found.discard("")
    return found


def import_closure(source: Path, module: str, roots: Mapping[str, Sequence[Path]], *,
                   excluded: Iterable[str] = EXCLUDED) -> dict[str, Path]:
    """The modules under ``roots`` that the module ``module`` (whose file is ``source``) can
    run, by imports followed transitively, with the parent packages of each; ``{name: file}``,
    without ``module`` itself, without ``excluded`` (and what only they import) and without
    folders that have no ``__init__.py``.

    A parent package that runs only because a submodule is imported (``lab.learners`` for
    ``from lab.learners.rfwr import RFWR``) counts with the modules its statements import, but
    not with those it names in strings: those it loads when one of its own names is used
    (``from lab.learners import RFWR``), which makes it an import of its own.
    """
    excluded = tuple(excluded)
    closure: dict[str, Path] = {}
    followed: dict[str, bool] = {module: True}  # name -> followed with its string-named modules too
    queue = [(module, Path(source), False, True)]
    domains = domain_names(roots)
    while queue:
        name, path, is_package, direct = queue.pop()
        tree = _parse(path)
        if tree is None:
            continue
        # a parent only: its statements run, its lazy names are not looked up
        for target in sorted(_imports(tree, name, is_package, roots, named_in_strings=direct, domains=domains)):
            if _excluded(target, excluded):  # nor the parents it alone would bring in (lab for lab.harness)
                continue
            parts = target.split(".")
            for depth in range(1, len(parts) + 1):  # the parents run first, on any import of a submodule
                step = ".".join(parts[:depth])
                step_direct = depth == len(parts)
                if _excluded(step, excluded) or followed.get(step) is True \
                        or (step in followed and not step_direct):
                    continue
                followed[step] = step_direct
                file, step_is_package = _find(step, roots)
                if file is None or file == _NAMESPACE:
                    continue
                closure[step] = file
                queue.append((step, file, step_is_package, step_direct))
    return closure


# Parsing the lab's modules again for every job and condition is most of a fingerprint's cost;
# keyed by content, not by modification time (two edits within a clock tick look alike).
_TEXT_CACHE: dict[bytes, tuple[bytes, ast.Module | None]] = {}


def _read(path: Path) -> tuple[bytes, ast.Module | None]:
    """``(code_text, tree)`` of a file; a file that does not parse is hashed as its bytes (it
    cannot have computed a record) and imports nothing."""
    source = Path(path).read_bytes()
    key = hashlib.sha256(source).digest()
    if key not in _TEXT_CACHE:
        try:
            _TEXT_CACHE[key] = (code_text(source, str(path)), ast.parse(_decode(source), filename=str(path)))
        except (SyntaxError, UnicodeDecodeError, ValueError):
            _TEXT_CACHE[key] = (source, None)
    return _TEXT_CACHE[key]


def _parse(path: Path) -> ast.Module | None:
    return _read(path)[1]


# --- (a) the job function and what it uses in its module -----------------------------------


def _bound_names(stmt: ast.stmt) -> set[str]:
    """The module-level names a top-level statement binds (not the locals of functions,
    lambdas and comprehensions inside it)."""
    names, stack = set(), [stmt]
    while stack:
        node = stack.pop()
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            names.add(node.name)  # also a def inside a top-level if / try
            continue
        if isinstance(node, (ast.Lambda, ast.ListComp, ast.SetComp, ast.DictComp, ast.GeneratorExp)):
            continue
        if isinstance(node, ast.Name) and isinstance(node.ctx, ast.Store):
            names.add(node.id)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name.split(".")[0]) for a in node.names if a.name != "*")
        elif isinstance(node, ast.ExceptHandler) and node.name:
            names.add(node.name)
        stack.extend(ast.iter_child_nodes(node))
    return names


def _used_names(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}


def _run_expressions(tree: ast.Module) -> list[ast.expr]:
    """The expressions given as ``run`` to ``Experiment(...)`` calls in the module."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            func = node.func
            name = func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""
            if name != "Experiment":
                continue
            found += [k.value for k in node.keywords if k.arg == "run"]
            if len(node.args) > 5:  # Experiment(name, figure, description, conditions, scales, run, ...)
                found.append(node.args[5])
    return found


def job_source(source: bytes, filename: str, run_name: str = "") -> bytes:
    """Part (a): ``code_text`` of each top-level definition of the experiment module that the
    job function reaches, in source order; imported names as one canonical line each (an alias
    is code: ``from m import f as run_it``). The job function is the ``run=`` of the module's
    ``Experiment(...)``, else the top-level function ``run_name``; with neither, the whole
    module counts (when in doubt, recompute)."""
    text = _decode(source)
    tree = ast.parse(text, filename=filename)
    definitions: dict[str, list[ast.stmt]] = {}
    imported: dict[str, str] = {}  # a name bound by a top-level import -> its canonical line
    for stmt in tree.body:
        if isinstance(stmt, (ast.Import, ast.ImportFrom)):
            for alias in stmt.names:
                if alias.name == "*":
                    continue
                if isinstance(stmt, ast.Import):
                    bound = alias.asname or alias.name.split(".")[0]
                    line = f"import {alias.name}" + (f" as {alias.asname}" if alias.asname else "")
                else:
                    bound = alias.asname or alias.name
                    line = f"from {'.' * stmt.level}{stmt.module or ''} import {alias.name} as {bound}"
                imported[bound] = line
            continue
        for name in _bound_names(stmt):
            definitions.setdefault(name, []).append(stmt)
    roots = set().union(*map(_used_names, _run_expressions(tree)))
    if not roots and run_name in definitions:
        roots = {run_name}
    if not roots:
        return code_text(source, filename)
    included: dict[int, ast.stmt] = {}
    used_imports: set[str] = set()
    queue, seen = sorted(roots), set()
    while queue:
        name = queue.pop()
        if name in seen:
            continue
        seen.add(name)
        if name in imported:
            used_imports.add(name)
        for stmt in definitions.get(name, ()):
            if id(stmt) not in included:
                included[id(stmt)] = stmt
                queue += sorted(_used_names(stmt) - seen)
    rows = text.split("\n")
    pieces, spans = [], set()
    for stmt in sorted(included.values(), key=lambda s: s.lineno):
        first = min([stmt.lineno] + [d.lineno for d in getattr(stmt, "decorator_list", [])])
        span = (first, stmt.end_lineno)
        if span in spans:  # two statements on one line (a = 1; b = 2)
            continue
        spans.add(span)
        pieces.append(_strip_prose("\n".join(rows[first - 1:stmt.end_lineno]), filename))
    pieces += [imported[name].encode() for name in sorted(used_imports)]
    return b"\n".join(pieces)


# --- the fingerprint ------------------------------------------------------------------------


def package_roots(experiment_file: str | Path | None = None) -> dict[str, list[Path]]:
    """Where the followed packages' modules live: ``lab`` (this installation) and
    ``lab_experiments`` (the experiment folders, and the folder of ``experiment_file``)."""
    import lab
    from lab.harness.registry import experiment_dirs

    experiments = [Path(d).resolve() for d in experiment_dirs()]
    if experiment_file and Path(experiment_file).resolve().parent not in experiments:
        experiments.append(Path(experiment_file).resolve().parent)  # as load_file adds it
    return {"lab": [Path(lab.__file__).resolve().parent], EXPERIMENTS_PACKAGE: experiments}


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


@dataclass(frozen=True)
class JobCode:
    """The code of an experiment's jobs as named texts: ``JOB_PART`` (a) and one per module
    of the closure (b); ``parts(params)`` adds a condition's parameters and the lab's version
    (c), ``fingerprint(params)`` hashes those parts."""

    texts: Mapping[str, bytes]
    version: str

    def parts(self, params: Mapping[str, Any]) -> dict[str, str]:
        """``{part: digest}``, stored with each record, so that a stale one can say what changed."""
        modules = sorted(set(self.texts) - {JOB_PART})
        learner = params.get(LEARNER_PARAM)
        external = {f"{LEARNER_PART} {learner}": _digest(learner_code(learner))} if _is_spec(learner) else {}
        return {
            JOB_PART: _digest(self.texts[JOB_PART]),
            **{name: _digest(self.texts[name]) for name in modules},
            **external,
            PARAMS_PART: _digest(json.dumps(dict(params), sort_keys=True, default=str).encode()),
            VERSION_PART: self.version,
        }

    def fingerprint(self, params: Mapping[str, Any]) -> str:
        return _digest(json.dumps(self.parts(params)).encode())


def _is_spec(value: Any) -> bool:
    from lab.learners.policy_id.external import is_spec

    return is_spec(value)


def _installed_distribution(file: Path, module: str) -> str | None:
    """``"name==version"`` of the installed distribution ``file`` belongs to, or None for a
    file of the user's own (outside site-packages)."""
    from importlib import metadata

    if not {"site-packages", "dist-packages"} & set(file.parts):
        return None
    top = module.partition(".")[0]
    names = metadata.packages_distributions().get(top, [])
    return ", ".join(f"{name}=={metadata.version(name)}" for name in sorted(set(names))) or top


def learner_code(spec: str) -> bytes:
    """Part (e): the code of the learner ``spec`` names, or its distribution's version."""
    from lab.learners.policy_id.external import module_file

    module = spec.rpartition(":")[0]
    file = module_file(spec)
    if file is None:  # a built-in or compiled module: what the record's versions say is all we know
        return module.encode()
    installed = _installed_distribution(file, module)
    if installed is not None:
        return installed.encode()
    roots = dict(package_roots())
    if module.endswith(".py"):
        name = file.stem
    else:
        name = module
        top = module.partition(".")[0]
        package = importlib.util.find_spec(top)  # a top-level name: found, not run
        if top not in roots and package is not None and package.submodule_search_locations:
            roots[top] = [Path(p) for p in package.submodule_search_locations]  # the user's package, followed
    modules = import_closure(file, name, roots)
    parts = name.split(".")
    for depth in range(1, len(parts)):  # importing a.b.c runs a and a.b first
        parent, _ = _find(".".join(parts[:depth]), roots)
        if parent is not None and parent != _NAMESPACE:
            modules[".".join(parts[:depth])] = parent
    texts = [b"module " + name.encode(), _read(file)[0]]
    for other, path in sorted(modules.items()):
        texts += [b"module " + other.encode(), _read(path)[0]]
    return b"\n".join(texts)


def job_code(experiment, roots: Mapping[str, Sequence[Path]] | None = None) -> JobCode:
    """The code of ``experiment``'s jobs (parts (a) and (b)); ``roots`` default to
    ``package_roots``."""
    import lab

    path = experiment.source_file
    if not path:  # built in memory, not loaded from a file: nothing to read
        return JobCode({JOB_PART: b""}, lab.__version__)
    roots = package_roots(path) if roots is None else roots
    module = f"{EXPERIMENTS_PACKAGE}.{Path(path).stem}"
    texts = {JOB_PART: job_source(Path(path).read_bytes(), str(path), getattr(experiment.run, "__name__", ""))}
    closure = import_closure(Path(path), module, roots)
    for name, file in closure.items():
        texts[name] = _read(file)[0]
    if MODELS_MODULE in closure:
        claims = claimed_models(roots)
        texts.update(model_texts(lambda folder: folder not in claims or claims[folder] in closure))
    return JobCode(texts, lab.__version__)


def model_texts(counts: Callable[[str], bool] = lambda folder: True) -> dict[str, bytes]:
    """Part (d): ``{"models/<path>": bytes}`` of every file under the MJCF models' folder but
    its prose (``.md``) whose top-level folder ``counts``, for a job whose closure loads models."""
    from lab.sim.model import models_dir

    base = models_dir()
    files = sorted(p for p in base.rglob("*") if p.is_file() and p.suffix.lower() != ".md"
                   and counts(p.relative_to(base).parts[0]))
    return {f"models/{p.relative_to(base).as_posix()}": p.read_bytes() for p in files}


def code_fingerprint(experiment, condition: str, roots: Mapping[str, Sequence[Path]] | None = None) -> str:
    """Identifies what a record of ``condition`` is computed by (module docstring); a record
    whose fingerprint differs is stale."""
    return job_code(experiment, roots).fingerprint(experiment.condition(condition).params)


def changed_parts(old: Mapping[str, str] | None, new: Mapping[str, str]) -> list[str] | None:
    """The parts that differ between a record's ``code_parts`` and the current ones (modules
    added or dropped included); None if the record has none (stamped before they were kept)."""
    if not isinstance(old, Mapping):
        return None
    return [name for name in [*new, *sorted(set(old) - set(new))] if old.get(name) != new.get(name)]
