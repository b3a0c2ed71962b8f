"""Learners from outside the lab, given as ``"package.module:Name"`` or ``"path/to/file.py:Name"``
(``lab run NAME --learner SPEC``), made into ``PolicyLearner``s the experiments score as their own.

``Name`` is a class or any callable returning a fresh learner; it is called with ``seed=`` (the
run's seed) when its signature takes one, else with no argument. What it returns is either

- an object with the lab's policy face: ``fit(demos) -> self`` (a list of ``lab.data.Trajectory``,
  each with ``observations`` (T, do) and ``actions`` (T, da)), ``reset()``, ``act(o) -> a`` and
  ``observe(a)``; wrapped as an ``ExternalPolicy``. DAgger needs ``fit(demos, targets=...)``
  (one (T, da) array of expert labels per trajectory): a learner whose ``fit`` takes no
  ``targets`` is scored without it;
- or a scikit-learn regressor (``fit(X, y)``, ``predict(X)``, no ``act``): wrapped as a
  ``WindowRegressorPolicy``, reactive over a window of the ``window`` latest observations and
  as many previous actions (window 1: 000's reactive inputs, ``o_k`` and ``a_{k-1}``). A
  regressor with a ``random_state`` left at None gets the run's seed.

A ``PolicyLearner`` subclass is used as it is. A learner that needs a history may say so with
``min_samples() -> int`` (the shortest trajectory it can fit; DAgger drops shorter rollouts).

Modules are imported once per process: the spec's own module is imported again when its file
has changed since (a file spec is loaded by its content), the modules it imports are not (a
new ``lab run`` process reads them anew).
"""

from __future__ import annotations

import copy
import hashlib
import importlib
import importlib.util
import inspect
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from lab.learners.policy_id.policies import PolicyLearner, Segment, check_positive, check_seed
from lab.learners.policy_id.reactive import _Reactive

__all__ = ["ExternalPolicy", "LearnerSpecError", "WindowRegressorPolicy", "is_spec", "learner_label", "load_object",
           "make_learner", "module_file", "takes_targets"]

SPEC_FORMS = "'package.module:Name' or 'path/to/file.py:Name'"
POLICY_FACE = ("fit", "reset", "act", "observe")


class LearnerSpecError(ValueError):
    """A learner spec that does not name a usable learner (the spec and the reason named)."""


def is_spec(name: str) -> bool:
    """Whether ``name`` names a learner from outside the lab (the lab's own are plain names)."""
    return isinstance(name, str) and ":" in name


def _split(spec: str) -> tuple[str, str]:
    if not is_spec(spec):
        raise LearnerSpecError(f"learner {spec!r} is not of the form {SPEC_FORMS}")
    module, _, attribute = spec.rpartition(":")
    if not module or not attribute.isidentifier():
        raise LearnerSpecError(f"learner {spec!r} is not of the form {SPEC_FORMS}")
    return module, attribute


def learner_label(spec: str) -> str:
    """The name a learner's rows carry: the ``Name`` of its spec."""
    return _split(spec)[1]


def module_file(spec: str) -> Path | None:
    """The source file of the spec's module (None for a module without one), found without
    running it."""
    module, _ = _split(spec)
    if module.endswith(".py"):
        return Path(module).resolve()
    try:
        found = importlib.util.find_spec(module)
    except (ImportError, ValueError) as exc:
        raise LearnerSpecError(f"learner {spec!r}: cannot find module {module!r} ({exc})") from None
    if found is None:
        raise LearnerSpecError(f"learner {spec!r}: no module {module!r} on the Python path "
                               "(install its package, set PYTHONPATH, or give the file: path/to/file.py:Name)")
    return Path(found.origin) if found.origin and found.has_location else None


def _import_file(path: Path) -> Any:
    # One module per file and content: a re-import finds the same one, an edited file runs anew
    # (its records' fingerprint says the edit; the code they run must be the edited one too).
    digest = hashlib.sha256(str(path).encode() + b"\0" + path.read_bytes()).hexdigest()[:12]
    name = f"lab_external_{path.stem}_{digest}"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"{path} is not a Python file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module


# The content of each named module's file when this process loaded it: a module edited since
# (between two sweeps of one session, or in a worker that ran an earlier job) is loaded again.
_LOADED: dict[str, bytes] = {}


def _import_current(module_name: str) -> Any:
    module = importlib.import_module(module_name)
    file = getattr(module, "__file__", None)
    if not file or not Path(file).is_file():
        return module
    current = hashlib.sha256(Path(file).read_bytes()).digest()
    if _LOADED.setdefault(module_name, current) != current:
        module = importlib.reload(module)
        _LOADED[module_name] = current
    return module


def load_object(spec: str) -> Any:
    """The object ``spec`` names, imported."""
    module_name, attribute = _split(spec)
    try:
        if module_name.endswith(".py"):
            path = Path(module_name).resolve()
            if not path.is_file():
                raise LearnerSpecError(f"learner {spec!r}: no file {path}")
            module = _import_file(path)
        else:
            module = _import_current(module_name)
    except LearnerSpecError:
        raise
    except Exception as exc:  # the user's module failed to import: say which and why
        raise LearnerSpecError(f"learner {spec!r}: importing {module_name!r} failed "
                               f"({type(exc).__name__}: {exc})") from None
    if not hasattr(module, attribute):
        raise LearnerSpecError(f"learner {spec!r}: module {module_name!r} has no {attribute!r}")
    found = getattr(module, attribute)
    if not callable(found):
        raise LearnerSpecError(f"learner {spec!r}: {attribute!r} is a {type(found).__name__}, not a class or factory")
    return found


def _takes(function: Callable, parameter: str) -> bool:
    try:
        parameters = inspect.signature(function).parameters
    except (TypeError, ValueError):
        return False
    return parameter in parameters or any(p.kind is p.VAR_KEYWORD for p in parameters.values())


def takes_targets(learner: Any) -> bool:
    """Whether ``learner`` can fit expert labels other than its trajectories' actions (DAgger)."""
    if isinstance(learner, ExternalPolicy):
        return _takes(learner.template_.fit, "targets")
    return isinstance(learner, PolicyLearner)


def _build(factory: Callable, seed: int) -> Any:
    return factory(seed=seed) if _takes(factory, "seed") else factory()


def _is_regressor(obj: Any) -> bool:
    return callable(getattr(obj, "fit", None)) and callable(getattr(obj, "predict", None)) \
        and not callable(getattr(obj, "act", None))


def make_learner(spec: str, seed: int = 0, window: int = 1) -> PolicyLearner:
    """A fresh, unfitted learner from ``spec`` (module docstring), seeded by ``seed``."""
    check_seed(seed)
    factory = load_object(spec)
    try:
        made = _build(factory, seed)
    except Exception as exc:
        raise LearnerSpecError(f"learner {spec!r}: calling {learner_label(spec)} failed "
                               f"({type(exc).__name__}: {exc})") from None
    if isinstance(made, PolicyLearner):
        return made
    if _is_regressor(made):
        params = made.get_params() if callable(getattr(made, "get_params", None)) else {}
        # every random_state left unset, a pipeline's steps' too (``step__random_state``)
        unset = {key: seed for key, value in params.items()
                 if (key == "random_state" or key.endswith("__random_state")) and value is None}
        if unset:
            made.set_params(**unset)
        return WindowRegressorPolicy(made, window=window)
    missing = [m for m in POLICY_FACE if not callable(getattr(made, m, None))]
    if missing:
        raise LearnerSpecError(
            f"learner {spec!r} made a {type(made).__name__}, which has no {', '.join(missing)}: a learner needs the "
            f"policy face ({', '.join(POLICY_FACE)}) or a regressor's fit(X, y) and predict(X)")
    return ExternalPolicy(factory, seed=seed)


def _fresh(estimator: Any) -> Any:
    """An unfitted copy of ``estimator`` (scikit-learn's ``clone`` where it applies)."""
    try:
        from sklearn.base import clone
    except ImportError:
        return copy.deepcopy(estimator)
    try:
        return clone(estimator)
    except TypeError:  # not a scikit-learn estimator: a deep copy of the unfitted template
        return copy.deepcopy(estimator)


class WindowRegressorPolicy(_Reactive):
    """A regressor (scikit-learn's face) as a reactive policy: row ``k``'s inputs are
    ``[o_k, ..., o_{k-window+1}, a_{k-1}, ..., a_{k-window}]``, its target ``a_k``; the missing
    past at an episode's start is filled as the lab's reactive learners fill it (the first
    observation, the training mean action). ``regressor`` is a template, never fitted itself:
    each fit fits a fresh copy (``regressor_``)."""

    def __init__(self, regressor: Any, window: int = 1) -> None:
        self.regressor = regressor
        self.window = window

    @property
    def lags(self) -> int:
        return int(self.window) - 1

    use_previous_action = True

    def get_params(self) -> dict[str, Any]:
        return {"regressor": self.regressor, "window": self.window}

    def memory_for(self, params: dict[str, Any]) -> int:
        return int(self.window)  # the window's past observations but one, and as many actions

    def min_length_for(self, params: dict[str, Any]) -> int:
        return int(self.window) + 1

    def _length_reason(self, params: dict[str, Any]) -> str:
        return f"window={self.window}"

    def _check_params(self) -> None:
        check_positive(self.window, "window", integer=True)
        if not _is_regressor(self.regressor):
            raise ValueError(f"regressor must have fit(X, y) and predict(X), got {type(self.regressor).__name__}")

    def _resolve_for_data(self, sequences: list[Segment], params: dict[str, Any]) -> dict[str, Any]:
        return {**params, "lags": self.lags, "use_previous_action": True}

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        X, Y = self._training_rows(sequences, params)
        self.regressor_ = _fresh(self.regressor)
        # One action channel: a 1-D target, as most regressors expect (a column warns in some).
        self.regressor_.fit(X, Y[:, 0] if Y.shape[1] == 1 else Y)

    def _predict_inputs(self, X: np.ndarray) -> np.ndarray:
        return np.asarray(self.regressor_.predict(X), dtype=np.float64).reshape(len(X), -1)


class ExternalPolicy(PolicyLearner):
    """A learner with the policy face (``fit``, ``reset``, ``act``, ``observe``) from outside the
    lab, as a ``PolicyLearner``: ``factory(seed=...)`` (or ``factory()``) makes a fresh one for
    every fit, so ``clone`` and DAgger's rounds work as with the lab's learners."""

    def __init__(self, factory: Callable, seed: int = 0) -> None:
        self.factory = factory
        self.seed = seed
        self.template_ = _build(factory, seed)

    def fit(self, demos: Any, targets: Any = None) -> ExternalPolicy:
        from lab.learners.policy_id.policies import as_sequences

        sequences = as_sequences(demos, targets=targets)  # validated: the usual messages
        trajectories = list(demos.trajectories) if hasattr(demos, "trajectories") else (
            [demos] if hasattr(demos, "observations") else list(demos))
        learner = _build(self.factory, self.seed)
        if targets is None:
            fitted = learner.fit(trajectories)
        elif _takes(learner.fit, "targets"):
            fitted = learner.fit(trajectories, targets=[s.targets for s in sequences])
        else:
            raise ValueError(f"{type(learner).__name__}.fit takes no targets, which DAgger's labels need")
        # fit returns self (the face's contract); anything else (None, a training history) is not the learner
        self.learner_ = fitted if fitted is not None and all(callable(getattr(fitted, m, None)) for m in POLICY_FACE) \
            else learner
        self.observation_dim_ = int(sequences[0].observations.shape[1])
        self.action_dim_ = int(sequences[0].actions.shape[1])
        self.n_samples_ = int(sum(s.T for s in sequences))
        self.chosen_params_, self.cv_scores_ = {}, []
        self.params_ = self.get_params()
        self.learner_.reset()
        return self

    def min_length_for(self, params: dict[str, Any]) -> int:
        need = getattr(self.template_, "min_samples", None)
        return int(need()) if callable(need) else 1

    def _reset(self) -> None:
        self.learner_.reset()

    def _act(self, observation: np.ndarray) -> np.ndarray:
        action = np.asarray(self.learner_.act(observation.copy()), dtype=np.float64).reshape(-1)
        if action.shape != (self.action_dim_,) or not np.all(np.isfinite(action)):
            raise ValueError(f"{type(self.learner_).__name__}.act returned {action!r}; expected {self.action_dim_} "
                             "finite number(s)")
        return action

    def _observe(self, action: np.ndarray) -> None:
        self.learner_.observe(action.copy())

    def __repr__(self) -> str:
        return f"ExternalPolicy({getattr(self.factory, '__qualname__', self.factory)!r}, seed={self.seed})"
