"""Feature transforms for learners that see images: composable steps, fitted on training
trajectories only, that run the same way over a recorded trajectory and one frame at a time.

A step maps one trajectory's samples (a ``(T, ...)`` array: frames or feature vectors) to a
``(T, d)`` float64 array. Steps with state across time (motion needs the previous frame) are
run as filters: ``reset()``, then ``step(x)`` per sample; ``transform(sequence)`` does exactly
that over a whole trajectory (stateless steps vectorise it). Fitted steps learn from the
training trajectories in ``fit`` and never see another one. ``Pipeline`` chains steps (each
fitted on its predecessors' output over the training trajectories), ``Concat`` runs several
on the same input and stacks their outputs, and ``FeaturePolicy`` puts a fitted pipeline in
front of a policy learner, so the learned policy acts on frames in closed loop.

- ``ColumnLuminance``: grey level per image column over horizontal bands (the column-averaged
  luminance of a view whose structure is vertical).
- ``HorizontalMotion``: horizontal image motion between consecutive frames per column bin
  (Lucas-Kanade's gradient method, horizontal only).
- ``Standardize``, ``PCA``: fitted on the training samples.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lab.policy import Policy


class FeatureStep:
    """One transform. Subclasses implement ``step`` (and ``fit`` if they learn, ``reset`` if
    they keep state); a stateless step may override ``transform`` with a vectorised one."""

    stateful = False

    def fit(self, sequences: Sequence[np.ndarray]) -> FeatureStep:
        return self

    def reset(self) -> None:
        pass

    def step(self, sample: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def transform(self, sequence: np.ndarray) -> np.ndarray:
        self.reset()
        return np.stack([self.step(x) for x in sequence]).astype(np.float64)


def _grey(frames: np.ndarray) -> np.ndarray:
    """``(..., H, W, 3)`` uint8 RGB to ``(..., H, W)`` float grey levels in 0-1 (Rec. 601 weights)."""
    frames = np.asarray(frames)
    if frames.ndim < 3 or frames.shape[-1] != 3:
        raise ValueError(f"frames must be (..., height, width, 3) RGB, got shape {frames.shape}")
    return frames @ np.array([0.299, 0.587, 0.114]) / 255.0


class ColumnLuminance(FeatureStep):
    """Mean grey level of each image column in ``bands`` equal horizontal bands (top first),
    over columns grouped ``columns_per_bin`` at a time: ``bands * width / columns_per_bin`` features."""

    def __init__(self, bands: int = 2, columns_per_bin: int = 4):
        if bands < 1 or columns_per_bin < 1:
            raise ValueError(f"ColumnLuminance: bands and columns_per_bin must be >= 1, got {bands}, {columns_per_bin}")
        self.bands, self.columns_per_bin = int(bands), int(columns_per_bin)

    def transform(self, sequence: np.ndarray) -> np.ndarray:
        grey = _grey(sequence)
        T, H, W = grey.shape
        if H % self.bands or W % self.columns_per_bin:
            raise ValueError(f"ColumnLuminance: a {W}x{H} frame does not split into {self.bands} bands of "
                             f"{self.columns_per_bin}-column bins")
        blocks = grey.reshape(T, self.bands, H // self.bands, W // self.columns_per_bin, self.columns_per_bin)
        return blocks.mean(axis=(2, 4)).reshape(T, -1)

    def step(self, sample: np.ndarray) -> np.ndarray:
        return self.transform(np.asarray(sample)[None])[0]


class HorizontalMotion(FeatureStep):
    """Horizontal image motion (pixels per frame, positive rightward) from the previous frame
    to this one in ``bins`` column bins: the least-squares shift of each bin, Lucas & Kanade's
    gradient method (1981) with the motion held horizontal, ``u = -sum(I_x I_t) / sum(I_x^2)``
    over the bin's pixels of the frames blurred by ``blur_sigma`` pixels (which widens the
    shifts it measures to a few pixels). The first frame of a trajectory has no predecessor:
    zeros.

    Not OpenCV's dense Farneback flow: its two-dimensional solve regularises the flow towards
    zero where the image varies along one direction only (``tests/test_features.py`` measured
    ~1e-7 px for moving vertical stripes), which is what vertical trunks against the sky are.
    """

    stateful = True

    def __init__(self, bins: int = 12, blur_sigma: float = 1.5):
        if bins < 1 or not blur_sigma > 0:
            raise ValueError(f"HorizontalMotion: bins must be >= 1 and blur_sigma > 0, got {bins}, {blur_sigma}")
        self.bins, self.blur_sigma = int(bins), float(blur_sigma)
        self.reset()

    def reset(self) -> None:
        self._previous: np.ndarray | None = None

    def step(self, sample: np.ndarray) -> np.ndarray:
        import cv2

        grey = cv2.GaussianBlur(np.ascontiguousarray(_grey(sample)), (0, 0), self.blur_sigma)
        if grey.shape[1] % self.bins:
            raise ValueError(f"HorizontalMotion: {grey.shape[1]} columns do not split into {self.bins} bins")
        previous, self._previous = self._previous, grey
        if previous is None or previous.shape != grey.shape:
            return np.zeros(self.bins)
        mean = 0.5 * (grey + previous)
        ix = np.gradient(mean, axis=1)
        it = grey - previous
        h = grey.shape[0]
        numerator = (ix * it).reshape(h, self.bins, -1).sum(axis=(0, 2))
        denominator = (ix * ix).reshape(h, self.bins, -1).sum(axis=(0, 2))
        return -numerator / (denominator + _GRADIENT_FLOOR * ix[0].size)


# A bin without texture has no measurable motion: its estimate goes to zero rather than to
# noise over a vanishing gradient (grey levels are 0-1; this is a 0.001 gradient per pixel).
_GRADIENT_FLOOR = 1e-6


class Standardize(FeatureStep):
    """Zero mean, unit variance per feature, from the training samples (constant features: scale 1)."""

    def fit(self, sequences: Sequence[np.ndarray]) -> Standardize:
        data = np.concatenate([np.asarray(s, dtype=np.float64) for s in sequences])
        self.mean_ = data.mean(axis=0)
        scale = data.std(axis=0)
        self.scale_ = np.where(scale > 1e-12, scale, 1.0)
        return self

    def transform(self, sequence: np.ndarray) -> np.ndarray:
        return (np.asarray(sequence, dtype=np.float64) - self.mean_) / self.scale_

    def step(self, sample: np.ndarray) -> np.ndarray:
        return self.transform(np.asarray(sample)[None])[0]


class PCA(FeatureStep):
    """Projection on the training samples' first ``components`` principal directions (centred;
    the signs fixed so that each direction's largest entry is positive, for reproducible features)."""

    def __init__(self, components: int = 10):
        if components < 1:
            raise ValueError(f"PCA: components must be >= 1, got {components}")
        self.components = int(components)

    def fit(self, sequences: Sequence[np.ndarray]) -> PCA:
        data = np.concatenate([np.asarray(s, dtype=np.float64) for s in sequences])
        if self.components > min(data.shape):
            raise ValueError(f"PCA: {self.components} components from {data.shape[0]} samples of "
                             f"{data.shape[1]} features")
        self.mean_ = data.mean(axis=0)
        _, singular, vt = np.linalg.svd(data - self.mean_, full_matrices=False)
        basis = vt[: self.components]
        signs = np.sign(basis[np.arange(self.components), np.abs(basis).argmax(axis=1)])
        self.components_ = basis * signs[:, None]
        self.explained_variance_ratio_ = (singular[: self.components] ** 2) / np.sum(singular ** 2)
        return self

    def transform(self, sequence: np.ndarray) -> np.ndarray:
        return (np.asarray(sequence, dtype=np.float64) - self.mean_) @ self.components_.T

    def step(self, sample: np.ndarray) -> np.ndarray:
        return self.transform(np.asarray(sample)[None])[0]


class _Composite(FeatureStep):
    """Steps composed into one: they are reset together, and the composite keeps state if any does."""

    def __init__(self, *steps: FeatureStep):
        if not steps:
            raise ValueError(f"{type(self).__name__} needs at least one step")
        self.steps = steps
        self.stateful = any(s.stateful for s in steps)

    def reset(self) -> None:
        for s in self.steps:
            s.reset()


class Concat(_Composite):
    """Several steps on the same input, their outputs side by side."""

    def fit(self, sequences: Sequence[np.ndarray]) -> Concat:
        for s in self.steps:
            s.fit(sequences)
        return self

    def step(self, sample: np.ndarray) -> np.ndarray:
        return np.concatenate([s.step(sample) for s in self.steps])

    def transform(self, sequence: np.ndarray) -> np.ndarray:
        return np.concatenate([s.transform(sequence) for s in self.steps], axis=1)


class Pipeline(_Composite):
    """Steps in order, each fitted on the previous steps' output over the training trajectories."""

    def fit(self, sequences: Sequence[np.ndarray]) -> Pipeline:
        if not sequences:
            raise ValueError("Pipeline.fit needs at least one training trajectory")
        current = list(sequences)
        for s in self.steps:
            s.fit(current)
            current = [s.transform(x) for x in current]
        return self

    def step(self, sample: np.ndarray) -> np.ndarray:
        for s in self.steps:
            sample = s.step(sample)
        return sample

    def transform(self, sequence: np.ndarray) -> np.ndarray:
        for s in self.steps:
            sequence = s.transform(sequence)
        return sequence


class FeaturePolicy(Policy):
    """A fitted feature pipeline in front of a policy: ``act`` takes the env's observation
    (a ``Dict``'s ``camera`` frame, or the frame itself), turns it into features one frame at
    a time, and asks ``policy`` for the action; ``observe`` passes the executed action on."""

    def __init__(self, features: FeatureStep, policy: Policy, *, camera: str | None = None):
        self.features, self.policy, self.camera = features, policy, camera

    def reset(self) -> None:
        self.features.reset()
        self.policy.reset()

    def act(self, observation) -> np.ndarray:
        frame = observation[self.camera] if isinstance(observation, dict) else observation
        return self.policy.act(self.features.step(np.asarray(frame)))

    def observe(self, action: np.ndarray) -> None:
        self.policy.observe(action)
