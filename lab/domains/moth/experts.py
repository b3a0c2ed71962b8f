"""The demonstrator: a modelled hawkmoth that steers by what it sees, and only by that.

000 recorded a real *Manduca sexta*; we have none, so the moth is a visual steering model built
from what is known of insect flight control, and then measured (``experiments/moth.py``). It
reads only the rendered frames of its eye (``MothFlight``'s ``eye`` channel) and is, as 000 says
of the real moth's policy, nonlinear, non-Gaussian and stateful:

1. **Optics and photoreceptors.** The frame's luminance over its upper half (where trunks stand
   against the bright, fogged distance), column by column: a horizontal ring of ``EYE_FRAME[0]``
   ommatidia 1.25 degrees apart, blurred by a Gaussian acceptance angle, then light-adapted by a
   first-order high-pass (insect photoreceptors signal contrast, not luminance).
2. **Motion detectors.** Hassenstein-Reichardt correlators between neighbouring columns
   (Hassenstein & Reichardt 1956, Z. Naturforsch. 11b:513; Borst & Egelhaaf 1989, Trends
   Neurosci. 12:297): each column's signal, delayed by a first-order low-pass, times its
   neighbour's present one, minus the mirror term. A correlator's output grows with contrast
   squared, so near, unfogged trunks dominate it: the fog is the moth's depth cue as well as
   the arena's visibility range.
3. **Looming-triggered saccades.** Ahead, where translation makes little image motion, the
   moth watches for looming: the dark fraction of each frontal half-field (within
   ``front_degrees`` of the heading), dark relative to the view's brightest column, i.e. a
   trunk near enough to stand out of the fog and wide enough to fill the window (looming
   detectors respond to an object's growing angular size: Gabbiani, Krapp & Laurent 1999,
   J. Neurosci. 19:1122). Each side's signal is integrated by a leaky integrator; when their
   sum crosses a threshold the moth makes a saccade, a fast turn away from the more covered
   side for a fixed duration, then a refractory period in which the integrators are reset and
   no saccade starts (Tammero & Dickinson 2002, J. Exp. Biol. 205:327 and 205:2785, Fig. 11:
   collision avoidance by saccades away from the expanding side, integrated to a threshold).
   The threshold is drawn again after each saccade from a log-normal, so inter-saccade
   intervals are heavy-tailed, and rare spontaneous saccades come at Pareto-distributed
   intervals (free-flight saccade timing is scale-free: Reynolds & Frye 2007, PLoS ONE
   2:e354). When the two sides are close, the saccade repeats the last one's direction (a
   committed turn persists).
4. **Optic-flow balancing.** Between saccades the moth turns away from the side whose motion
   (the correlators' summed magnitude over each half of the view) is stronger (the centring response of flying insects: Srinivasan et al. 1991, Vis. Neurosci.
   6:519), the imbalance passed through a leaky integrator and a saturating ``tanh``.
5. **Motor noise.** Heavy-tailed (Student's t, 3 degrees of freedom) and correlated in time (a
   first-order autoregression), added to the commanded rotation, which saturates at the
   arena's ``TOP_YAW_RATE``.

The numbers are ours (``HawkmothParameters``), sized to the arena's 20 Hz frames and 1 m/s
flight and checked for what the issue asks of the moth (it flies 30 s through the forest
without hitting a trunk in most trials: ``tests/domains/test_moth.py``); they were not tuned
toward any learner's score.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from lab.domains.moth import constants
from lab.policy import Policy


@dataclass(frozen=True)
class HawkmothParameters:
    """The steering model's constants (times in seconds, rotations in rad/s)."""

    acceptance_columns: float = 1.5  # Gaussian sigma of each ommatidium's acceptance, in columns
    adaptation_tau: float = 0.5  # photoreceptor high-pass
    delay_tau: float = 0.1  # the correlator's delay low-pass
    front_degrees: float = 12.0  # the frontal half-fields' width, from the heading
    looming_tau: float = 0.15  # leaky integration of each frontal half-field's dark fraction
    threshold_median: float = 0.25  # the integrals' sum that triggers a saccade (log-normal median)
    threshold_log_sd: float = 0.3
    saccade_rate: float = 2.8  # rad/s, the saccade's turn
    saccade_seconds: float = 0.3
    refractory_seconds: float = 0.25
    ambiguity: float = 0.25  # |R - L| / (R + L) below which the last direction repeats
    spontaneous_scale: float = 2.0  # Pareto scale (s) of the spontaneous saccades' intervals
    spontaneous_shape: float = 1.5  # Pareto shape (a heavy tail: infinite variance)
    balance_gain: float = 3.0  # per unit of integrated flow imbalance (inside the tanh)
    balance_tau: float = 0.2  # leaky integration of the imbalance
    balance_limit: float = 1.0  # rad/s, the saturating tanh's height
    noise_std: float = 0.15  # rad/s, the motor noise's scale
    noise_tau: float = 0.2  # its correlation time
    noise_df: float = 3.0


class Hawkmoth(Policy):
    """The modelled moth (module docstring). ``act`` takes the env's observation (a ``Dict``
    with the ``eye`` frame, or the frame itself) and returns the commanded rotation (rad/s)."""

    def __init__(self, *, dt: float, parameters: HawkmothParameters = HawkmothParameters(), seed: int = 0,
                 camera: str = constants.EYE_CAMERA, top_rate: float = constants.TOP_YAW_RATE):
        self.dt, self.p, self.camera, self.top_rate = float(dt), parameters, camera, float(top_rate)
        self.rng = np.random.default_rng([seed, 0x307])
        self._blur: np.ndarray | None = None
        self._front: tuple[np.ndarray, np.ndarray] | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the flight: filters empty, no saccade under way, the last turn undecided."""
        self._adapted = self._delayed = self._previous = None
        self.looming = np.zeros(2)  # the frontal half-fields' leaky integrals, (left, right)
        self.balance = 0.0
        self.noise = 0.0
        self.saccade_left = 0.0  # seconds of the current saccade still to fly
        self.refractory_left = 0.0
        self.direction = 1.0 if self.rng.random() < 0.5 else -1.0  # +1: a left turn
        self.threshold = self._draw_threshold()
        self.until_spontaneous = self._draw_spontaneous()

    def _draw_threshold(self) -> float:
        return self.p.threshold_median * math.exp(self.p.threshold_log_sd * self.rng.standard_normal())

    def _draw_spontaneous(self) -> float:
        return self.p.spontaneous_scale * (1.0 - self.rng.random()) ** (-1.0 / self.p.spontaneous_shape)

    # ---------------------------------------------------------------- vision
    def photoreceptors(self, frame: np.ndarray) -> np.ndarray:
        """The ring of columns' luminance (0-1) over the frame's upper half, after the optics' blur."""
        frame = np.asarray(frame)
        if frame.ndim != 3 or frame.shape[2] != 3:
            raise ValueError(f"Hawkmoth: the eye's frame must be (height, width, 3) RGB, got shape {frame.shape}")
        upper = frame[: frame.shape[0] // 2].astype(np.float64)
        profile = upper.mean(axis=(0, 2)) / 255.0
        if self._blur is None or self._blur.shape[0] != profile.size:
            self._blur = _gaussian_matrix(profile.size, self.p.acceptance_columns)
        self._profile = self._blur @ profile
        return self._profile

    def motion(self, frame: np.ndarray) -> np.ndarray:
        """The correlators' outputs between neighbouring columns (positive: rightward motion)
        after this frame; updates the photoreceptors' and delays' state."""
        p = self.photoreceptors(frame)
        a = self.dt / self.p.adaptation_tau
        if self._adapted is None:  # the first frame: adapted to it, nothing moving yet
            self._adapted, self._delayed = p.copy(), np.zeros_like(p)
        contrast = p - self._adapted
        self._adapted += min(a, 1.0) * contrast
        delayed = self._delayed
        correlation = delayed[:-1] * contrast[1:] - contrast[:-1] * delayed[1:]
        self._delayed = delayed + min(self.dt / self.p.delay_tau, 1.0) * (contrast - delayed)
        return correlation

    # --------------------------------------------------------------- policy
    def act(self, observation) -> np.ndarray:
        frame = observation[self.camera] if isinstance(observation, dict) else observation
        correlation = self.motion(frame)
        dark = 1.0 - self._profile / max(float(self._profile.max()), 1e-9)
        if self._front is None or self._front[0].size != dark.size:
            self._front = _frontal_windows(dark.size, self.p.front_degrees)
        covered = np.array([dark[self._front[0]].mean(), dark[self._front[1]].mean()])
        self.looming += min(self.dt / self.p.looming_tau, 1.0) * (covered - self.looming)
        half = correlation.size // 2
        flow_left, flow_right = np.abs(correlation[:half]).sum(), np.abs(correlation[half:]).sum()
        self.balance += min(self.dt / self.p.balance_tau, 1.0) * ((flow_left - flow_right) - self.balance)
        phi = self.dt / self.p.noise_tau
        shock = self.rng.standard_t(self.p.noise_df) * math.sqrt((self.p.noise_df - 2) / self.p.noise_df)
        self.noise = (1 - phi) * self.noise + math.sqrt(1 - (1 - phi) ** 2) * self.p.noise_std * shock

        if self.saccade_left > 0:
            self.saccade_left -= self.dt
            if self.saccade_left <= 0:
                self.refractory_left = self.p.refractory_seconds
            command = self.direction * self.p.saccade_rate
        else:
            if self.refractory_left > 0:
                self.refractory_left -= self.dt
                self.looming[:] = 0.0
            else:
                self.until_spontaneous -= self.dt
                triggered = self.looming.sum() > self.threshold
                if triggered or self.until_spontaneous <= 0:
                    self._start_saccade(triggered)
            # Flow balancing: more motion on the left (balance > 0) turns the moth right.
            command = -self.p.balance_limit * math.tanh(self.p.balance_gain * self.balance)
            if self.saccade_left > 0:
                command = self.direction * self.p.saccade_rate
        command += self.noise
        return np.array([min(max(command, -self.top_rate), self.top_rate)])

    def _start_saccade(self, triggered: bool) -> None:
        left, right = self.looming
        if triggered and abs(right - left) > self.p.ambiguity * (left + right):
            self.direction = 1.0 if right > left else -1.0  # away from the more covered side
        self.saccade_left = self.p.saccade_seconds
        self.threshold = self._draw_threshold()
        self.until_spontaneous = self._draw_spontaneous()


def _frontal_windows(columns: int, degrees: float) -> tuple[np.ndarray, np.ndarray]:
    """The columns within ``degrees`` left and right of the view's centre (a pinhole's columns
    spread in tan(azimuth) across the eye's ``EYE_FOVY`` at the frame's aspect)."""
    half_width = math.tan(math.radians(constants.EYE_FOVY / 2)) * constants.EYE_FRAME[0] / constants.EYE_FRAME[1]
    azimuth = np.degrees(np.arctan((np.arange(columns) + 0.5 - columns / 2) / (columns / 2) * half_width))
    # Image x runs to the moth's right: the left half-field has negative azimuth here.
    return (azimuth < 0) & (azimuth > -degrees), (azimuth > 0) & (azimuth < degrees)


def _gaussian_matrix(n: int, sigma: float) -> np.ndarray:
    """Rows of Gaussian weights (sigma in columns), each row summing to one (edges renormalised)."""
    offsets = np.arange(n)[:, None] - np.arange(n)[None, :]
    weights = np.exp(-0.5 * (offsets / sigma) ** 2)
    return weights / weights.sum(axis=1, keepdims=True)


def hawkmoth(env, *, seed: int = 0, parameters: HawkmothParameters | None = None, **changes) -> Hawkmoth:
    """The modelled moth for ``env`` (its control period); ``changes`` replace parameters."""
    params = replace(parameters or HawkmothParameters(), **changes)
    return Hawkmoth(dt=env.unwrapped.dt, parameters=params, seed=seed)
