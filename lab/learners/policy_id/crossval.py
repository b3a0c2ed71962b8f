"""Time-blocked cross-validation shared by every policy learner.

Demonstrations are time series, so folds are contiguous blocks of time, not shuffled rows:
the concatenated training time is cut into ``n_folds`` consecutive blocks; each block in turn
is held out, and the rest (minus a ``gap`` of samples on either side of the held-out block,
so that windows of past or future samples cannot straddle it) is cut into contiguous pieces
that are the training trajectories. A held-out block is scored like test data: the policy's
filter is reset at its start and run with teacher forcing (``predict_actions``).

The score is the held-out mean squared error of the expected action (against the targets,
which are the recorded actions unless labels were given), per action channel
divided by that channel's variance in the training data (so channels in different units
weigh alike), averaged over channels and pooled over folds.
"""

from __future__ import annotations

import itertools
from typing import TYPE_CHECKING, Any

import numpy as np

from lab.learners.policy_id.policies import Segment

if TYPE_CHECKING:
    from lab.learners.policy_id.policies import PolicyLearner

DEFAULT_FOLDS = 5

Piece = tuple[int, int, int]  # (trajectory index, start, stop)


def time_blocked_folds(lengths: list[int], n_folds: int = DEFAULT_FOLDS, *, gap: int = 0) -> list[tuple[list[Piece], list[Piece]]]:
    """Contiguous folds over trajectories of the given lengths.

    Returns, per fold, the training pieces and the held-out pieces as
    ``(trajectory, start, stop)`` triples. Fold ``f`` holds out global samples
    ``[N f / n_folds, N (f + 1) / n_folds)`` of the trajectories laid end to end (a block may
    span a trajectory boundary, then it is two pieces); training pieces exclude ``gap``
    samples before and after each held-out piece within its trajectory.
    """
    lengths = [int(n) for n in lengths]
    if any(n < 1 for n in lengths):
        raise ValueError(f"trajectory lengths must be >= 1, got {lengths}")
    if n_folds < 2:
        raise ValueError(f"n_folds must be >= 2, got {n_folds}")
    if gap < 0:
        raise ValueError(f"gap must be >= 0, got {gap}")
    total = sum(lengths)
    if total < n_folds:
        raise ValueError(f"{total} samples cannot make {n_folds} folds")
    offsets = np.concatenate([[0], np.cumsum(lengths)])
    bounds = [round(total * f / n_folds) for f in range(n_folds + 1)]
    folds = []
    for f in range(n_folds):
        lo, hi = bounds[f], bounds[f + 1]
        held: list[Piece] = []
        train: list[Piece] = []
        for i, n in enumerate(lengths):
            start, stop = max(lo - offsets[i], 0), min(hi - offsets[i], n)
            if start < stop:
                held.append((i, int(start), int(stop)))
                before, after = (0, max(start - gap, 0)), (min(stop + gap, n), n)
            else:
                before, after = (0, n), (n, n)
            for a, b in (before, after):
                if a < b:
                    train.append((i, int(a), int(b)))
        folds.append((train, held))
    return folds


def _cut(sequences: list[Segment], pieces: list[Piece]) -> list[Segment]:
    return [sequences[i].slice(a, b) for i, a, b in pieces]


def normalised_mse(predicted: list[np.ndarray], actual: list[np.ndarray], variance: np.ndarray) -> float:
    """Pooled MSE per action channel divided by ``variance``, averaged over channels."""
    err = np.concatenate([p - a for p, a in zip(predicted, actual)], axis=0)
    return float(np.mean(np.mean(err**2, axis=0) / variance))


def _evaluate(learner: PolicyLearner, sequences: list[Segment], points: list[dict[str, Any]],
              n_folds: int, base: dict[str, Any] | None = None) -> list[float]:
    """Time-blocked CV scores of ``learner`` at each grid point (same folds for all).

    The loop runs fold by fold; the candidates of one fold share a cache dict (``fit_resolved``'s ``cache``), so a
    learner can reuse work that does not depend on the hyperparameter being varied (e.g. a
    kernel matrix across penalties).
    """
    actions = np.concatenate([s.targets for s in sequences], axis=0)
    variance = np.maximum(actions.var(axis=0), 1e-12 * max(1.0, float(np.max(np.abs(actions)))) + 1e-300)
    base = learner.get_params() if base is None else base
    params = [{**base, **point} for point in points]
    candidates = [learner.clone(**p) for p in params]
    needs = [c.min_length_for(p) for c, p in zip(candidates, params)]
    gap = max(c.memory_for(p) for c, p in zip(candidates, params))
    predicted: list[list[np.ndarray]] = [[] for _ in points]
    actual: list[np.ndarray] = []
    failed = [False] * len(points)
    for train_pieces, held_pieces in time_blocked_folds([s.T for s in sequences], n_folds, gap=gap):
        train_all, held = _cut(sequences, train_pieces), _cut(sequences, held_pieces)
        actual.extend(piece.targets for piece in held)
        cache: dict[Any, Any] = {}
        for j, candidate in enumerate(candidates):
            train = [piece for piece in train_all if piece.T >= needs[j]]
            if failed[j] or not train:
                failed[j] = True
                continue
            try:
                candidate.fit_resolved(train, params[j], cache=cache)
                predicted[j].extend(candidate.predict_sequence(piece) for piece in held)
            except (ValueError, np.linalg.LinAlgError):
                failed[j] = True
    scores = []
    for j in range(len(points)):
        score = float("inf") if failed[j] else normalised_mse(predicted[j], actual, variance)
        scores.append(score if np.isfinite(score) else float("inf"))
    return scores


def cross_val_score(learner: PolicyLearner, sequences: list[Segment], params: dict[str, Any] | None = None, *,
                    n_folds: int = DEFAULT_FOLDS) -> float:
    """Time-blocked CV score (lower is better) of ``learner`` with ``params`` overriding its
    hyperparameters (which must then all be resolved: no "auto").

    Training pieces too short for the learner are dropped; a fold with no usable training
    piece, or a fit that fails with a ``ValueError`` or ``LinAlgError``, scores ``inf``.
    """
    return _evaluate(learner, sequences, [dict(params or {})], n_folds)[0]


def choose_hyperparameters(learner: PolicyLearner, sequences: list[Segment], grids: dict[str, tuple[Any, ...]], *,
                           n_folds: int = DEFAULT_FOLDS, base: dict[str, Any] | None = None,
                           ) -> tuple[dict[str, Any], list[tuple[dict[str, Any], float]]]:
    """The grid point with the lowest time-blocked CV score, and every point's score.

    ``grids`` maps hyperparameter names to candidates; the other hyperparameters keep the
    learner's values (or ``base``'s). Ties go to the earlier grid point.
    """
    names = list(grids)
    points = [dict(zip(names, values)) for values in itertools.product(*(grids[n] for n in names))]
    scores = list(zip(points, _evaluate(learner, sequences, points, n_folds, base)))
    best_point, best_score = min(scores, key=lambda item: item[1])
    if not np.isfinite(best_score):
        raise ValueError(
            f"{type(learner).__name__}: no candidate of {grids} could be cross-validated on "
            f"trajectories of lengths {[s.T for s in sequences]} (too little data per fold?)"
        )
    return best_point, scores
