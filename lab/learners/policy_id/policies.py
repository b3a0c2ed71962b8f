"""The policy face every demonstration learner shares (docs/architecture.md, section 3).

A ``PolicyLearner`` is both an estimator and a policy:

- ``fit(demos) -> self`` learns from a ``lab.data.Demonstrations`` (or a list of
  ``Trajectory``); hyperparameters live in ``__init__`` and a hyperparameter given as
  ``"auto"`` is chosen by time-blocked cross-validation on the training trajectories
  (``lab.learners.policy_id.crossval``);
- ``reset()``, ``act(o)``, ``observe(a)`` run it as a filter: ``act`` returns the expected
  action given all past observations and executed actions plus the current observation,
  ``observe`` conditions on the action actually executed;
- ``predict_actions(trajectory)`` runs that filter over a whole trajectory with teacher
  forcing (reset, then per row ``k``: ``act(o_k)``, ``observe(a_k)``) and returns the
  ``(T, da)`` expected actions.

Row ``k`` of a trajectory pairs the observation ``o_k`` with the action ``a_k`` taken after
seeing it, so "the previous action" of row ``k`` is ``a_{k-1}``.
"""

from __future__ import annotations

import inspect
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import scipy.linalg

from lab.checks import check_number
from lab.data import Demonstrations, Trajectory
from lab.policy import Policy

AUTO = "auto"


@dataclass(frozen=True)
class Segment:
    """One trajectory as plain float64 arrays: ``observations`` (T, do), the executed
    ``actions`` (T, da) a policy conditions on, and the ``targets`` (T, da) it should predict
    (the same array as ``actions`` for demonstrations; DAgger's expert labels otherwise)."""

    observations: np.ndarray
    actions: np.ndarray
    targets: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.targets is None:
            object.__setattr__(self, "targets", self.actions)

    def slice(self, start: int, stop: int) -> Segment:
        return Segment(self.observations[start:stop], self.actions[start:stop], self.targets[start:stop])

    @property
    def T(self) -> int:  # noqa: N802 - the papers' name
        return int(self.observations.shape[0])


# The largest magnitude a learner takes: its squares and Gram-matrix sums (thousands of products)
# stay far inside float64's 1.8e308.
MAX_MAGNITUDE = 1e100


def _as_2d(value: Any, what: str) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64, copy=True)  # a private copy: never alias
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} cannot be converted to a float array: {exc}") from None
    if array.ndim != 2 or array.shape[1] < 1:
        hint = " (use .reshape(-1, 1) for a single channel)" if array.ndim == 1 else ""
        raise ValueError(f"{what} has shape {array.shape}; expected a 2-D array (T, d){hint}")
    bad = ~np.isfinite(array)
    if bad.any():
        row, col = (int(i) for i in np.argwhere(bad)[0])
        raise ValueError(f"{what}[{row}, {col}] is {array[row, col]}; expected finite numbers")
    if array.size and np.abs(array).max() > MAX_MAGNITUDE:
        row, col = (int(i) for i in np.unravel_index(np.argmax(np.abs(array)), array.shape))
        raise ValueError(f"{what}[{row}, {col}] is {array[row, col]:.3g}; the learners square their data (Gram "
                         f"matrices, errors), so values must stay within ±{MAX_MAGNITUDE:g}: rescale the channel")
    return array


def as_sequences(demos: Any, *, name: str = "demos", targets: Sequence[Any] | None = None) -> list[Segment]:
    """Private float64 copies of the observations and actions of each trajectory.

    Accepts a ``Demonstrations``, a single ``Trajectory`` or a sequence of trajectories (any
    objects with ``observations`` (T, do) and ``actions`` (T, da) arrays), and optionally one
    ``targets`` array per trajectory (shaped like its actions). Raises a ``ValueError``
    naming the trajectory index, the field and the shape.
    """
    if isinstance(demos, Demonstrations):
        items: Sequence[Any] = demos.trajectories
    elif isinstance(demos, Trajectory) or (hasattr(demos, "observations") and hasattr(demos, "actions")):
        items = [demos]
    elif isinstance(demos, Iterable) and not isinstance(demos, (str, bytes, np.ndarray)):
        items = list(demos)
    else:
        raise ValueError(
            f"{name} must be a Demonstrations, a Trajectory or a list of trajectories, "
            f"got {type(demos).__name__}"
        )
    if len(items) == 0:
        raise ValueError(f"{name} holds no trajectories")
    sequences: list[Segment] = []
    for i, item in enumerate(items):
        if not (hasattr(item, "observations") and hasattr(item, "actions")):
            raise ValueError(
                f"{name}: trajectory {i} is a {type(item).__name__}; expected a Trajectory "
                "(an object with observations and actions)"
            )
        obs = _as_2d(item.observations, f"{name}: trajectory {i} observations")
        act = _as_2d(item.actions, f"{name}: trajectory {i} actions")
        if obs.shape[0] != act.shape[0]:
            raise ValueError(
                f"{name}: trajectory {i} has observations of shape {obs.shape} but actions of "
                f"shape {act.shape}; expected the same number of rows"
            )
        if sequences and (obs.shape[1], act.shape[1]) != (
            sequences[0].observations.shape[1], sequences[0].actions.shape[1]
        ):
            raise ValueError(
                f"{name}: trajectory {i} has observations {obs.shape} and actions {act.shape}; "
                f"trajectory 0 has {sequences[0].observations.shape[1]} observation and "
                f"{sequences[0].actions.shape[1]} action columns"
            )
        sequences.append(Segment(obs, act))
    if targets is not None:
        targets = list(targets)
        if len(targets) != len(sequences):
            raise ValueError(f"targets has {len(targets)} arrays; {name} has {len(sequences)} trajectories")
        labelled = []
        for i, (seq, y) in enumerate(zip(sequences, targets)):
            y = _as_2d(y, f"targets[{i}]")
            if y.shape != seq.actions.shape:
                raise ValueError(f"targets[{i}] has shape {y.shape}; expected {seq.actions.shape}, like the "
                                 f"actions of trajectory {i}")
            labelled.append(Segment(seq.observations, seq.actions, y))
        sequences = labelled
    return sequences


def _demand(value: Any) -> Any:
    """Sort key putting the least data-hungry candidate first (numbers: the smallest)."""
    return (0, value) if isinstance(value, (int, float, np.integer, np.floating)) else (1, 0)


def check_vector(value: Any, size: int, what: str) -> np.ndarray:
    """``value`` as a finite float64 vector of length ``size`` (a ValueError otherwise)."""
    try:
        vector = np.array(value, dtype=np.float64, copy=True).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{what} cannot be converted to a float vector: {exc}") from None
    if vector.shape != (size,):
        raise ValueError(f"{what} has shape {np.shape(value)}; expected ({size},)")
    if not np.all(np.isfinite(vector)):
        raise ValueError(f"{what} is {vector}; expected finite numbers")
    return vector


class NotFittedError(ValueError):
    """A learner was used as a policy before ``fit``."""


class PolicyLearner(Policy):
    """Base of the demonstration learners: estimator face plus policy face.

    Subclasses implement ``_fit(segments, params)`` (every hyperparameter resolved, no
    ``"auto"`` left), ``_reset``, ``_act`` and ``_observe``. They may override
    ``predict_sequence`` with a vectorised equivalent of the filter loop; ``min_length_for``
    and ``memory_for`` when they need a history (length checks, cross-validation gap);
    ``_resolve_for_data`` for choices that depend on the data size; ``_cv_grids`` for
    cross-validated choices other than ``"auto"``. ``auto_grids`` maps a hyperparameter to the
    candidates tried when it is ``"auto"``.
    """

    auto_grids: ClassVar[dict[str, tuple[Any, ...]]] = {}

    # ------------------------------------------------------------------ parameters
    @classmethod
    def _param_names(cls) -> list[str]:
        signature = inspect.signature(cls.__init__)
        return [p.name for p in signature.parameters.values()
                if p.name != "self" and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)]

    def get_params(self) -> dict[str, Any]:
        """The hyperparameters given to ``__init__``."""
        return {name: getattr(self, name) for name in self._param_names()}

    def clone(self, **overrides: Any) -> PolicyLearner:
        """An unfitted copy with the same hyperparameters (``overrides`` replace some)."""
        unknown = sorted(set(overrides) - set(self._param_names()))
        if unknown:
            raise ValueError(f"{type(self).__name__} has no hyperparameters {unknown}")
        return type(self)(**{**self.get_params(), **overrides})

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def min_length_for(self, params: dict[str, Any]) -> int:
        """Shortest trajectory a fit with resolved ``params`` accepts (history learners need more)."""
        return 1

    def memory_for(self, params: dict[str, Any]) -> int:
        """How many samples of past or future a training sample's features reach (the CV gap)."""
        return 0

    def _length_reason(self, params: dict[str, Any]) -> str:
        return "these hyperparameters"

    def _check_params(self) -> None:
        """Validate hyperparameters (called by ``fit``; ``__init__`` does no work)."""

    def _resolve_for_data(self, sequences: list[Segment], params: dict[str, Any]) -> dict[str, Any]:
        """Settle data-dependent choices once, from the whole training set, so that the
        cross-validation folds evaluate the same estimator the final fit builds."""
        return params

    def _cv_grids(self) -> dict[str, tuple[Any, ...]]:
        """Hyperparameters to choose by cross-validation, with their candidates."""
        return {k: self.auto_grids[k] for k, v in self.get_params().items()
                if isinstance(v, str) and v == AUTO and k in self.auto_grids}

    # ------------------------------------------------------------------ estimator face
    def fit(self, demos: Any, targets: Sequence[Any] | None = None) -> PolicyLearner:
        """Learn from ``demos`` (``Demonstrations`` or a list of ``Trajectory``); returns self.

        ``targets`` (optional, one ``(T, da)`` array per trajectory) are the actions to predict
        when they differ from the executed actions the policy conditions on, e.g. DAgger's
        expert labels along a learner's rollout; by default the trajectory's actions.
        Hyperparameters set to ``"auto"`` are chosen by time-blocked cross-validation on
        ``demos`` first (``chosen_params_`` and ``cv_scores_`` record the choice, ``params_``
        every resolved value). The caller's arrays are copied, never modified.
        """
        from lab.learners.policy_id.crossval import choose_hyperparameters

        self._check_params()
        sequences = as_sequences(demos, targets=targets)
        grids = self._cv_grids()
        # Before cross-validating, the data must suit at least the least demanding candidate.
        self._check_lengths(sequences, self._lenient_params(grids))
        base = self._resolve_for_data(sequences, self.get_params())
        if grids:
            chosen, scores = choose_hyperparameters(self, sequences, grids, base=base)
        else:
            chosen, scores = {}, []
        self.fit_resolved(sequences, {**base, **chosen})
        self.chosen_params_ = dict(chosen)
        self.cv_scores_ = scores
        return self

    def _lenient_params(self, grids: dict[str, Any] | None = None) -> dict[str, Any]:
        """The parameters with each cross-validated one at its least data-hungry candidate."""
        grids = self._cv_grids() if grids is None else grids
        return {**self.get_params(), **{k: min(v, key=_demand) for k, v in grids.items()}}

    def min_samples(self) -> int:
        """The fewest samples a trajectory needs for ``fit`` to accept it (with cross-validated
        hyperparameters, for their least demanding candidate)."""
        self._check_params()
        return self.min_length_for(self._lenient_params())

    def _check_lengths(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        need = self.min_length_for(params)
        for i, seq in enumerate(sequences):
            if seq.T < need:
                raise ValueError(
                    f"demos: trajectory {i} has {seq.T} samples; {type(self).__name__} with "
                    f"{self._length_reason(params)} needs at least {need}"
                )

    def _fit(self, sequences: list[Segment], params: dict[str, Any]) -> None:
        raise NotImplementedError

    def fit_resolved(self, sequences: list[Segment], params: dict[str, Any],
                     cache: dict[Any, Any] | None = None) -> PolicyLearner:
        """Fit with every hyperparameter already resolved (``fit`` and cross-validation).
        ``cache``: a dict the candidates of one cross-validation fold share, so that ``_fit``
        can reuse work that does not depend on the hyperparameter being varied (``_fit`` reads
        it as ``self._fit_cache``; None outside cross-validation)."""
        self._fit_cache = cache
        try:
            return self._fit_checked(sequences, params)
        finally:
            self._fit_cache = None

    def _fit_checked(self, sequences: list[Segment], params: dict[str, Any]) -> PolicyLearner:
        self._check_lengths(sequences, params)
        if hasattr(self, "params_"):  # a failed refit leaves the learner unfitted, not half-updated
            del self.params_
        self.chosen_params_, self.cv_scores_ = {}, []
        self.observation_dim_ = int(sequences[0].observations.shape[1])
        self.action_dim_ = int(sequences[0].actions.shape[1])
        self.n_samples_ = int(sum(s.T for s in sequences))
        self._fit(sequences, dict(params))
        self.params_ = dict(params)
        self._reset()
        return self

    def _require_fitted(self) -> None:
        if not hasattr(self, "params_"):
            raise NotFittedError(f"{type(self).__name__} is not fitted; call fit(demos) first")

    # ------------------------------------------------------------------ policy face
    def reset(self) -> None:
        if hasattr(self, "params_"):
            self._reset()

    def act(self, observation: np.ndarray) -> np.ndarray:
        self._require_fitted()
        o = check_vector(observation, self.observation_dim_, "observation")
        return self._act(o)

    def observe(self, action: np.ndarray) -> None:
        self._require_fitted()
        a = check_vector(action, self.action_dim_, "action")
        self._observe(a)

    def _reset(self) -> None:
        pass

    def _act(self, observation: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def _observe(self, action: np.ndarray) -> None:
        pass

    def predict_actions(self, trajectory: Any) -> np.ndarray:
        """Expected actions ``(T, da)`` from filtering ``trajectory`` with teacher forcing.

        Row ``k`` is ``E[a_k | o_0, a_0, ..., o_{k-1}, a_{k-1}, o_k]``: the policy is reset,
        then for each row ``act(o_k)`` is recorded and ``observe(a_k)`` conditions on the
        action in the data. The policy's filter is left at the end of the trajectory.
        """
        self._require_fitted()
        (seq,) = as_sequences([trajectory], name="trajectory")
        if seq.observations.shape[1] != self.observation_dim_ or seq.actions.shape[1] != self.action_dim_:
            raise ValueError(
                f"trajectory has observations {seq.observations.shape} and actions "
                f"{seq.actions.shape}; this policy was fitted on {self.observation_dim_} "
                f"observation and {self.action_dim_} action columns"
            )
        return self.predict_sequence(seq)

    def predict_sequence(self, seq: Segment) -> np.ndarray:
        """The filter loop itself; subclasses may vectorise it (same numbers)."""
        self._reset()
        out = np.empty_like(seq.actions)
        for k in range(seq.T):
            out[k] = self._act(seq.observations[k])
            self._observe(seq.actions[k])
        return out


class Standardizer:
    """Per-column centring and scaling learned from data (constant columns keep scale 1)."""

    def __init__(self, data: np.ndarray):
        self.mean = data.mean(axis=0)
        std = data.std(axis=0)
        self.scale = np.where(std > 1e-12 * max(1.0, float(np.max(np.abs(self.mean), initial=0.0))), std, 1.0)

    def __call__(self, data: np.ndarray) -> np.ndarray:
        return (data - self.mean) / self.scale

    def inverse(self, data: np.ndarray) -> np.ndarray:
        return data * self.scale + self.mean


def ridge_solve(X: np.ndarray, Y: np.ndarray, alpha: float, *, relative: bool = True) -> np.ndarray:
    """``W`` minimising ``||X W - Y||^2 + lam ||W||^2``.

    With ``relative`` the penalty is ``lam = alpha * trace(X^T X) / d`` (scale-free: alpha is
    a fraction of the average feature energy). Solved by Cholesky of the normal equations,
    falling back to an eigen-decomposition when they are numerically singular.
    """
    gram = X.T @ X
    d = gram.shape[0]
    lam = float(alpha) * (np.trace(gram) / max(d, 1) if relative else 1.0)
    lam = max(lam, 1e-12 * (np.trace(gram) / max(d, 1) + 1e-300))
    rhs = X.T @ Y
    try:
        factor = np.linalg.cholesky(gram + lam * np.eye(d))
        return _cho_solve(factor, rhs)
    except np.linalg.LinAlgError:
        w, V = np.linalg.eigh((gram + gram.T) / 2)
        return V @ ((V.T @ rhs) / np.maximum(w + lam, lam)[:, None])


def _cho_solve(L: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    z = scipy.linalg.solve_triangular(L, rhs, lower=True, check_finite=False)
    return scipy.linalg.solve_triangular(L.T, z, lower=False, check_finite=False)


def generator(seed: int, stream: int = 0) -> np.random.Generator:
    """An independent ``np.random.Generator`` per (seed, stream): one stream per purpose, so
    one kind of draw (e.g. a cached bandwidth subsample) never shifts another."""
    return np.random.default_rng([int(seed), int(stream)])


def check_seed(seed: Any) -> None:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")


def check_choice(value: Any, name: str, options: Sequence[Any]) -> None:
    if value not in options:
        raise ValueError(f"{name} must be one of {list(options)}, got {value!r}")


def check_positive(value: Any, name: str, *, integer: bool = False, allow_zero: bool = False,
                   allow_auto: bool = False, within: tuple[float, float] | None = None) -> None:
    """``value`` is a (finite) number > 0 (>= 0 with ``allow_zero``), or "auto" with
    ``allow_auto``; with ``within``, also inside that closed range."""
    if allow_auto and isinstance(value, str) and value == AUTO:
        return
    alternative = '"auto"' if allow_auto else ""
    if within is not None:
        check_number(value, name, integer=integer, lower=within[0], upper=within[1], alternative=alternative)
    else:
        check_number(value, name, integer=integer, lower=0, lower_open=not allow_zero, alternative=alternative)


# Bandwidth scales multiply a median-heuristic bandwidth of standardised data (about 1):
# beyond this range every kernel value is 0 or 1 (or its squares overflow). Ours.
BANDWIDTH_SCALE_RANGE = (1e-6, 1e6)
