"""Image feature steps (lab.learners.features): each measures what its name says, a pipeline
learns from its training trajectories only, and one frame at a time gives what a whole
trajectory gives (a learned policy acts in closed loop on the features it was fitted on)."""

from __future__ import annotations

import numpy as np
import pytest

from lab.learners.features import PCA, ColumnLuminance, Concat, FeaturePolicy, HorizontalMotion, Pipeline, Standardize
from lab.policy import Policy


def _stripes(offset: int, n: int = 10, height: int = 32, width: int = 96) -> np.ndarray:
    """``n`` frames of smooth vertical stripes (16 px period) moving ``offset`` px right per frame."""
    x = np.arange(width)
    frames = [np.broadcast_to((127.5 + 120 * np.sin(2 * np.pi * (x - k * offset) / 16))[None, :, None],
                              (height, width, 3)) for k in range(n)]
    return np.asarray(frames, dtype=np.uint8)


def test_column_luminance_finds_a_dark_column_in_its_band():
    frame = np.full((1, 32, 96, 3), 200, np.uint8)
    frame[0, :16, 40:44] = 0  # a dark bar in the top band, bin 10
    features = ColumnLuminance(bands=2, columns_per_bin=4).transform(frame)
    assert features.shape == (1, 48)
    assert features[0, 10] == pytest.approx(0.0) and np.allclose(np.delete(features[0], 10), 200 / 255)
    with pytest.raises(ValueError, match="does not split into 5 bands"):
        ColumnLuminance(bands=5).transform(frame)
    with pytest.raises(ValueError, match=r"frames must be \(\.\.\., height, width, 3\) RGB"):
        ColumnLuminance().transform(np.zeros((1, 32, 96)))


@pytest.mark.parametrize("offset", [1, -1, 2])
def test_horizontal_motion_has_the_sign_and_size_of_the_shift(offset):
    motion = HorizontalMotion(bins=12).transform(_stripes(offset))
    assert motion.shape == (10, 12) and np.all(motion[0] == 0)  # no predecessor for the first frame
    middle = motion[2:, 2:-2]  # away from the borders, where the flow has support on both sides
    assert np.all(np.sign(middle) == np.sign(offset))
    assert np.median(middle) == pytest.approx(offset, rel=0.35)


def _trajectories(seed: int, n: int = 3) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    return [np.clip(_stripes(int(rng.integers(1, 3)), n=20).astype(int) + rng.integers(-40, 40, (20, 32, 96, 3)), 0, 255)
            .astype(np.uint8) for _ in range(n)]


def _pipeline() -> Pipeline:
    return Pipeline(Concat(ColumnLuminance(), HorizontalMotion()), Standardize(), PCA(5))


def test_a_pipeline_run_frame_by_frame_gives_its_batch_transform():
    train, test = _trajectories(0, 2), _trajectories(1, 1)[0]
    pipeline = _pipeline().fit(train)
    batch = pipeline.transform(test)
    pipeline.reset()
    online = np.stack([pipeline.step(frame) for frame in test])
    assert batch.shape == (20, 5) and np.allclose(online, batch, rtol=0, atol=1e-12)


def test_a_pipeline_learns_from_its_training_trajectories_only():
    train = _trajectories(0, 2)
    a = _pipeline().fit(train)
    a.transform(_trajectories(5, 1)[0])  # transforming new data learns nothing from it
    b = _pipeline().fit(train)
    pca_a, pca_b = a.steps[-1], b.steps[-1]
    assert np.array_equal(pca_a.components_, pca_b.components_) and np.array_equal(a.steps[1].mean_, b.steps[1].mean_)
    standardised = np.concatenate([Pipeline(*a.steps[:2]).transform(t) for t in train])
    assert np.allclose(standardised.mean(axis=0), 0, atol=1e-9)  # centred on the training samples
    assert 0 < pca_a.explained_variance_ratio_.sum() <= 1 + 1e-12
    with pytest.raises(ValueError, match="PCA: 500 components from 40 samples"):
        Pipeline(ColumnLuminance(), PCA(500)).fit(train)


class _Echo(Policy):
    """Acts with its input's first entry; remembers what it was told."""

    def __init__(self):
        self.seen, self.told = [], []

    def act(self, observation):
        self.seen.append(np.asarray(observation))
        return np.asarray(observation[:1])

    def observe(self, action):
        self.told.append(action)


def test_a_feature_policy_acts_on_the_features_of_each_frame_it_is_shown():
    train, test = _trajectories(0, 2), _trajectories(1, 1)[0]
    pipeline, echo = _pipeline().fit(train), _Echo()
    policy = FeaturePolicy(pipeline, echo, camera="eye")
    policy.reset()
    for frame in test:
        policy.observe(policy.act({"eye": frame}))
    assert np.allclose(np.stack(echo.seen), pipeline.transform(test), atol=1e-12) and len(echo.told) == 20


def test_farneback_flow_misses_moving_vertical_stripes_that_horizontal_motion_measures():
    # Why HorizontalMotion is not OpenCV's Farneback flow (its docstring): vertical structure
    # alone, as trunks against the sky, leaves Farneback's 2-D solve without a vertical gradient.
    import cv2

    frames = _stripes(1, n=2)
    grey = [np.ascontiguousarray(f[:, :, 0]) for f in frames]
    flow = cv2.calcOpticalFlowFarneback(grey[0], grey[1], None, 0.5, 2, 9, 3, 5, 1.1, 0)
    assert abs(np.median(flow[:, 16:-16, 0])) < 0.01
    assert np.median(HorizontalMotion().transform(frames)[1, 2:-2]) == pytest.approx(1.0, rel=0.35)
