"""The CTD agent (Doya 2000; 001 §2.1.1): critic, model, value-gradient policy and actor,
learning online from every transition while it acts.

- the value-gradient policy ``u = u_max s((1/c) (∂f/∂u)ᵀ (∂V/∂x)ᵀ)`` with ``s = tanh``
  (:func:`value_gradient_action`), ``∂f/∂u`` from the model (:mod:`lab.learners.ctd.models`:
  learned, or a system's true equations), ``∂V/∂x`` from the critic
  (:mod:`lab.learners.ctd.critics`);
- an actor (:mod:`lab.learners.ctd.actor`) regressed on that action, which acts; exploration
  is low-pass filtered Gaussian noise added inside the sigmoid, as in Doya's
  ``u = u_max s(A(x) + σ n)``.

Choices where the references are silent (ours; each also noted where it is coded): the reward
of the step ``x_{t−Δt} → x_t`` is the trapezoidal mean ``(r(x_{t−Δt}) + r(x_t))/2``
(second-order accurate for the reward integral; on the linear test problem it moves the Euler
fixed point to 0.6 % of the continuous value, against 2 % for either end point); ``∂f/∂u`` of
the model is taken at the last executed action.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from lab.learners.ctd import compiled
from lab.learners.ctd.compiled import (ACTOR_UPDATES, HAS_PREV, K_ACTOR, K_MODEL, MODEL_UPDATES, SPEED_SEEN, STEPS, U_PREV,
                                      V_PREV, X_PREV)
from lab.learners.ctd.actor import LowPassNoise, RFWRActor
from lab.learners.ctd.critics import LinearCritic, PeriodicRBF, RFWRCritic
from lab.learners.ctd.models import DynamicsModel, RFWRModel
from lab.learners.ctd.state import wrap_state
from lab.learners.rfwr import compiled as rfwr_compiled
from lab.policy import Policy

__all__ = ["CTDAgent", "value_gradient_action"]

# What the compiled step is handed for the parts an agent does not have (see _compiled_parts).
_NO_RFWR = (np.zeros((1, 1)), 0, np.zeros(rfwr_compiled.N_INTS, dtype=np.int64), np.zeros(9), np.zeros(1))
_NO_LINEAR_CRITIC = (np.zeros(0), np.zeros(0), np.zeros((0, 2)), np.ones(2))
_NO_GAIN = np.zeros(2)

# Doya (2000) / REFERENCES.md "CTD": tau = 1 s, kappa ~ 0.1 s.
DEFAULT_TAU = 1.0
DEFAULT_KAPPA = 0.1


def value_gradient_action(dV_dx: ArrayLike, df_du: ArrayLike, *, u_max: float, c: float) -> np.ndarray:
    """Doya's model-based greedy policy ``u = u_max tanh((1/c) (∂f/∂u)ᵀ (∂V/∂x)ᵀ)``.

    ``dV_dx`` is ``(n,)``, ``df_du`` is ``(n, m)`` (or ``(n,)`` for one action); returns ``(m,)``.
    """
    g = np.asarray(dV_dx, dtype=np.float64).reshape(-1)
    B = np.asarray(df_du, dtype=np.float64)
    if B.ndim == 1:
        B = B[:, None]
    if B.shape[0] != g.shape[0]:
        raise ValueError(f"df_du has {B.shape[0]} rows but dV_dx has {g.shape[0]} entries")
    return u_max * np.tanh(B.T @ g / c)


def _compiled_rfwr(rfwr, n_in: int, n_out: int) -> bool:
    return rfwr.engine == "compiled" and rfwr.n_in == n_in and rfwr.n_out == n_out


def _cos_reward(x: np.ndarray) -> float:
    return math.cos(x[0])


class _CompiledTrial:
    """The arrays of an agent's compiled steps within a trial (:func:`compiled.agent_step`):
    its memory and counts, its packed parts, and the trial's record of states, rewards and TD
    errors (grown by doubling). Made from the agent's memory of the last step (``x_prev``
    ``None`` if it has none) and its model (whose ``speed_seen_`` the memory holds for an RFWR
    model); the agent packs the parts (:meth:`pack`)."""

    def __init__(self, kinds: tuple[int, int], model, x_prev: np.ndarray | None, u_prev: np.ndarray,
                 v_prev: float) -> None:
        self.kinds, self.model = kinds, model
        self.had_prev = x_prev is not None
        self.x_prev0 = np.array(x_prev if self.had_prev else np.zeros(2), dtype=np.float64)
        model_rfwr = kinds[1] == compiled.MODEL_RFWR
        self.memory = np.zeros(compiled.MEMORY_SIZE)
        self.memory[X_PREV : X_PREV + 2] = self.x_prev0
        self.memory[U_PREV], self.memory[V_PREV] = u_prev[0], v_prev
        self.memory[SPEED_SEEN] = model.speed_seen_ if model_rfwr else 0.0
        self.counts = np.zeros(compiled.COUNTS_SIZE, dtype=np.int64)
        self.counts[HAS_PREV] = self.had_prev
        self.states, self.rewards, self.deltas = np.empty((256, 2)), np.empty(256), np.empty(256)

    def pack(self, pieces: tuple, model_rfwr, actor_rfwr) -> None:
        """The parts' arrays, ``pieces`` as :meth:`CTDAgent._compiled_pieces` makes them (again
        after the model's or the actor's ran out of room), and the RFWRs they hold the state of
        (``model_rfwr`` None for a fixed model)."""
        params, critic, model, model_K, actor, actor_K = pieces
        self.parts = (params, *critic, *model, *actor)
        self.model_rfwr, self.actor_rfwr = model_rfwr, actor_rfwr
        self.model_capacity = model[0].shape[0] if self.model_rfwr is not None else -1
        self.actor_capacity = actor[0].shape[0]
        self.counts[K_MODEL], self.counts[K_ACTOR] = model_K, actor_K
        # The RFWRs' update counts when the counts' own were zero.
        self.model_updates0 = self.model_rfwr.n_updates_ - int(self.counts[MODEL_UPDATES]) if self.model_rfwr else 0
        self.actor_updates0 = self.actor_rfwr.n_updates_ - int(self.counts[ACTOR_UPDATES])

    def sync(self) -> None:
        """The RFWRs' field and update counts, and the model's speed seen, from the counts."""
        counts = self.counts
        if self.model_rfwr is not None:
            self.model_rfwr.record_compiled_updates(counts[K_MODEL], self.model_updates0 + counts[MODEL_UPDATES])
            self.model.speed_seen_ = float(self.memory[SPEED_SEEN])
        self.actor_rfwr.record_compiled_updates(counts[K_ACTOR], self.actor_updates0 + counts[ACTOR_UPDATES])

    def grow_record(self, rows: int | None = None) -> None:
        """``rows`` more rows of record (default: as many as it has)."""
        n = self.states.shape[0] if rows is None else rows
        self.states = np.concatenate([self.states, np.empty((n, 2))])
        self.rewards = np.concatenate([self.rewards, np.empty(n)])
        self.deltas = np.concatenate([self.deltas, np.empty(n)])

    def reserve_record(self, steps: int) -> None:
        """Record rows for ``steps`` more steps."""
        short = int(self.counts[STEPS]) + steps - self.states.shape[0]
        if short > 0:
            self.grow_record(short)


class CTDAgent(Policy):
    """Online CTD for a system with state ``(θ, θ̇)`` (θ an angle) and one bounded action:
    critic, model, value-gradient policy and actor, learning from every transition while it
    acts (run it with ``lab.rollout.rollout``).

    ``act(o)`` at time t: wrap the observation to ``x_t``; if a previous ``(x_{t−Δt}, u_{t−Δt})``
    exists, pass the transition to the critic (returns δ) and, unless ``learn_model`` is off
    (DYNA's mental trials), to the model; compute the value-gradient action ``u*_t`` at ``x_t``
    and train the actor on it where the critic covers ``x_t`` (see below); return the executed
    command ``u_max tanh(s⁻¹(A/u_max) + n)`` with ``A`` the actor's (``control="actor"``) or
    ``u*_t`` (``control="value_gradient"``) and ``n`` low-pass noise. ``observe(a)`` records the
    executed action. ``reset()`` starts a trial: clears traces, queue and noise, keeps V, f and
    the actor, and closes the previous trial's statistics into ``trials_`` (dicts of ``steps``,
    ``mean_abs_td``, ``mean_reward``, ``mental``; ``end_trial()`` closes the last one).

    When the critic learns: :class:`LinearCritic` and ``RFWRCritic(target="td")`` at every
    step; the default ``RFWRCritic(target="lambda_return")`` stores the trial and fits V at
    ``end_trial`` (so V, and with it u*, is fixed within a trial; the model and the actor learn
    at every step). Consequence: a first trial is the same with and without a primed model.

    Actor gate (ours; 001 says only that the actor learns "the optimal action suggested by
    CTD"): where the critic has no trusted field (``critic.covers(x)`` false) its gradient is
    RFWR's 0 by convention, u* = 0, and regressing on it would only erase a primed actor
    within seconds; so the actor learns only where the critic covers x. Where the critic
    covers x but the learned model has no field there, ∂f/∂u = 0 also gives u* = 0; that case
    is not gated (noticed after the full-scale runs had started; left as it was run).

    Args (defaults' sources in brackets; ``dt`` and ``u_max`` are the system's, so they have
    none):
        dt: control period (s).
        u_max: the action's limit, ``|u| <= u_max``.
        critic: a critic (``value``, ``gradient``, ``reset``, ``update``). Default
            :class:`RFWRCritic` (001 §2.1.1: V learned by RFWR).
        model: ``"rfwr"`` (:class:`RFWRModel`, 001 §2.1.1) or an object with ``predict``,
            ``jacobian_u``, ``update`` (:class:`DynamicsModel`; e.g. the system's true
            equations). Default "rfwr".
        actor: an :class:`RFWRActor` (default: a fresh one).
        control: ``"actor"`` (001 §2.1.1: the learned actor acts) or ``"value_gradient"``
            (Doya's model-based policy acts; the actor still learns). Default "actor".
        tau: discount time constant τ [Doya 2000 / REFERENCES: 1 s].
        kappa: trace time constant κ [Doya 2000 / REFERENCES: ≈ 0.1 s].
        c: gain scale of the value-gradient policy [ours, 0.1: REFERENCES gives none; V here
            is O(1) per rad, so 1/c = 10 saturates the torque away from V's flat regions].
        noise_sigma: stationary std of the exploration noise inside the sigmoid [ours, 0.5].
        noise_tau: low-pass time constant of the noise [ours, 0.1 s; Doya 2000 filters the
            noise but REFERENCES gives no value].
        reward_fn: ``x -> r`` [Doya 2000: cos θ].
        seed: seed of the exploration noise's ``np.random.Generator``.
    """

    def __init__(self, *, dt: float, u_max: float, critic: Any = None, model: DynamicsModel | str = "rfwr",
                 actor: RFWRActor | None = None, control: str = "actor", tau: float = DEFAULT_TAU,
                 kappa: float = DEFAULT_KAPPA, c: float = 0.1, noise_sigma: float = 0.5, noise_tau: float = 0.1,
                 reward_fn: Callable[[np.ndarray], float] = _cos_reward, seed: int | None = 0) -> None:
        if control not in ("actor", "value_gradient"):
            raise ValueError(f"control must be 'actor' or 'value_gradient', got {control!r}")
        for name, v in (("tau", tau), ("kappa", kappa), ("dt", dt), ("c", c), ("u_max", u_max), ("noise_tau", noise_tau)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be positive and finite, got {v}")
        if not dt < min(tau, kappa):
            raise ValueError(f"dt ({dt}) must be smaller than tau ({tau}) and kappa ({kappa})")
        if noise_sigma < 0:
            raise ValueError(f"noise_sigma must be >= 0, got {noise_sigma}")
        self.critic = RFWRCritic() if critic is None else critic
        if isinstance(model, str):
            if model != "rfwr":
                raise ValueError(f"model must be 'rfwr' or a model object, got {model!r}")
            model = RFWRModel()
        self.model = model
        self.actor = RFWRActor() if actor is None else actor
        self.control = control
        self.tau, self.kappa, self.dt, self.c, self.u_max = float(tau), float(kappa), float(dt), float(c), float(u_max)
        self.noise_sigma, self.noise_tau = float(noise_sigma), float(noise_tau)
        self.reward_fn = reward_fn
        self.seed = seed
        self.rng_ = np.random.default_rng(seed)
        self._noise = LowPassNoise(self.noise_sigma, self.noise_tau, self.dt, self.rng_)
        self.trials_: list[dict[str, float]] = []
        self.learn_model = True  # off during DYNA's mental trials (lab.learners.ctd.dyna)
        self._open = False
        self.use_compiled_step = True
        self._begin()

    @property
    def use_compiled_step(self) -> bool:
        """Act through :mod:`lab.learners.ctd.compiled` where it applies (the same numbers,
        faster); False forces the Python step (the compiled one's oracle in the tests). Which
        step covers the agent's parts, and their settings, are decided once per trial (at
        ``reset``, or when this is set): swap parts or change settings between trials."""
        return self._use_compiled_step

    @use_compiled_step.setter
    def use_compiled_step(self, value: bool) -> None:
        self._use_compiled_step = bool(value)
        self._trial_kinds: tuple[int, int] | None | bool = False  # False: not decided yet

    def _begin(self) -> None:
        self._x_prev: np.ndarray | None = None
        self._v_prev = 0.0  # V(x_prev), kept by the compiled step
        self._u_prev = np.zeros(1)
        self._deltas: list[float] = []
        self._rewards: list[float] = []
        self._compiled_trial: _CompiledTrial | None = None  # the compiled steps' arrays, while they run
        self._trial_kinds = False

    def end_trial(self, *, mental: bool = False) -> None:
        """Close the running trial: the critic's end-of-trial update (if it has one) and the
        trial's statistics into ``trials_`` (``reset`` does it too); ``mental`` marks a DYNA
        trial in the learned model."""
        self._close_compiled_steps()
        critic_end = getattr(self.critic, "end_trial", None)
        if critic_end is not None:
            critic_end()
        if self._open and self._deltas:
            d = np.abs(np.asarray(self._deltas))
            self.trials_.append({"steps": float(len(d) + 1), "mean_abs_td": float(d.mean()),
                                 "mean_reward": float(np.mean(self._rewards)), "mental": float(mental)})
        self._open = False

    def reset(self) -> None:
        self.end_trial()
        self.critic.reset()
        self._noise.reset()
        self._begin()

    def value_gradient_action(self, x: ArrayLike, u_lin: ArrayLike | None = None) -> np.ndarray:
        """``u*`` at the (wrapped) state ``x`` from the critic's gradient and the model's ∂f/∂u
        (taken at ``u_lin``, default 0)."""
        x = wrap_state(x)
        u_lin = np.zeros(1) if u_lin is None else np.array(np.ravel(u_lin), dtype=np.float64)
        return self._u_star(x, u_lin)

    def _u_star(self, x: np.ndarray, u_lin: np.ndarray) -> np.ndarray:
        """``value_gradient_action`` for a wrapped float64 state and one action (the per-step
        path: no checks; the sum and tanh in the order the compiled step computes them)."""
        B = self.model.jacobian_u(x, u_lin)
        g = self.critic.gradient(x)
        s = 0.0
        for gi, bi in zip(np.ravel(g).tolist(), np.asarray(B)[:, 0].tolist()):
            s += gi * bi
        return np.array([self.u_max * math.tanh(s / self.c)])

    def _compiled_kinds(self) -> tuple[int, int] | None:
        """``(critic kind, model kind)`` of :mod:`lab.learners.ctd.compiled` for this agent's
        parts, or None where the compiled step does not cover them (the Python step runs);
        decided once per trial."""
        if self._trial_kinds is False:
            self._trial_kinds = self._decide_kinds()
            self._step_settings = None
        return self._trial_kinds

    def _decide_kinds(self) -> tuple[int, int] | None:
        # The kernels index the parts' arrays with the sizes of (θ, θ̇) and one action, unchecked:
        # parts of other sizes take the Python step, whose checks name what is wrong.
        critic, model, actor = self.critic, self.model, self.actor
        if not (self.use_compiled_step and type(actor) is RFWRActor and _compiled_rfwr(actor.rfwr_, 2, 1)
                and self.reward_fn is _cos_reward):
            return None
        if (type(critic) is RFWRCritic and critic.target == "lambda_return" and critic.trace_steps == 0
                and _compiled_rfwr(critic.rfwr_, 2, 1)):
            critic_kind = compiled.CRITIC_RFWR
        elif (type(critic) is LinearCritic and type(critic.features) is PeriodicRBF
              and critic.w_.shape == critic.e_.shape == (critic.features.centers.shape[0],)
              and critic.features.centers.shape[1:] == (2,)):
            critic_kind = compiled.CRITIC_RBF
        else:
            return None
        if type(model) is RFWRModel and _compiled_rfwr(model.rfwr_, 3, 2):
            model_kind = compiled.MODEL_RFWR
        elif getattr(model, "constant_jacobian_u", None) is not None and np.shape(model.constant_jacobian_u) == (2, 1):
            model_kind = compiled.MODEL_FIXED
        else:
            return None
        return critic_kind, model_kind

    def compiled_step_applies(self) -> bool:
        """Whether the compiled step covers the agent's parts as they are now (a trial decides
        it at its start)."""
        return self._decide_kinds() is not None

    def _compiled_parts(self, kinds: tuple[int, int], actor_room: int = 1) -> tuple:
        """The arguments of :func:`lab.learners.ctd.compiled.mental_trial` after ``speed_bound``:
        the packed settings, then the critic's, the model's and the actor's state (see
        :meth:`_compiled_pieces`)."""
        params, critic, (Sm, *model_rest), Km, (Sa, *actor_rest), Ka = self._compiled_pieces(kinds, actor_room)
        return (params, *critic, Sm, Km, *model_rest, Sa, Ka, *actor_rest)

    def _compiled_pieces(self, kinds: tuple[int, int], actor_room: int = 1, model_room: int = 1) -> tuple:
        """``(settings, critic, model, model K, actor, actor K)`` for the compiled kernels: the
        packed settings, the critic's state (RFWR and linear, placeholders for the kind it is
        not), the model's ``(S, ints, floats, consts, gain)`` and the actor's ``(S, ints, floats,
        consts)``; the actor with room for ``actor_room`` new fields, a learned model for
        ``model_room``."""
        critic_kind, model_kind = kinds
        actor = self.actor.rfwr_
        actor_S = actor.kernel_state(room=actor_room)
        if critic_kind == compiled.CRITIC_RFWR:
            rfwr = self.critic.rfwr_
            bounds = self.critic.value_bounds or (-np.inf, np.inf)
            critic = (rfwr.kernel_state(), rfwr.n_fields, *rfwr.settings.packed, *_NO_LINEAR_CRITIC)
            eta = 0.0
        else:
            features = self.critic.features
            bounds = (-np.inf, np.inf)
            critic = (*_NO_RFWR, self.critic.w_, self.critic.e_, features.centers, features.widths)
            eta = self.critic.eta
        if model_kind == compiled.MODEL_RFWR:
            rfwr = self.model.rfwr_
            model, model_K = (rfwr.kernel_state(room=model_room), *rfwr.settings.packed, _NO_GAIN), rfwr.n_fields
        else:
            S, K, *packed = _NO_RFWR
            model, model_K = (S, *packed, np.array(self.model.constant_jacobian_u[:, 0], dtype=np.float64)), K
        if self._step_settings is None:  # packed once a trial
            self._step_settings = (self.dt, self.tau, self.u_max, self.c, bounds[0], bounds[1],
                                   self.control == "actor", critic_kind, model_kind, eta, self.kappa)
            self._step_params = np.array(self._step_settings, dtype=np.float64)
        return self._step_params, critic, model, model_K, (actor_S, *actor.settings.packed), actor.n_fields

    def _start_compiled_trial(self, kinds: tuple[int, int]) -> _CompiledTrial:
        """The compiled steps' arrays from the agent's memory, packed (room for one new field)."""
        trial = _CompiledTrial(kinds, self.model, self._x_prev, self._u_prev, self._v_prev)
        self._pack_compiled_trial(trial)
        self._compiled_trial = trial
        return trial

    def _pack_compiled_trial(self, trial: _CompiledTrial, room: int = 1) -> None:
        """(Re)pack ``trial``'s parts with room for ``room`` new fields in the model and the actor
        (after :meth:`_CompiledTrial.sync`, which hands the counts so far to the RFWRs)."""
        pieces = self._compiled_pieces(trial.kinds, actor_room=room, model_room=room)
        model_rfwr = self.model.rfwr_ if trial.kinds[1] == compiled.MODEL_RFWR else None
        trial.pack(pieces, model_rfwr, self.actor.rfwr_)

    def act(self, observation) -> np.ndarray:
        self._open = True
        kinds = self._compiled_kinds()
        if kinds is not None:
            return self._act_compiled(observation, kinds)
        x = wrap_state(observation)
        if self._x_prev is not None:
            # Trapezoidal reward of the step (ours; see the module docstring).
            r = 0.5 * (self.reward_fn(self._x_prev) + self.reward_fn(x))
            delta = self.critic.update(self._x_prev, r, x, dt=self.dt, tau=self.tau, kappa=self.kappa)
            if self.learn_model:
                self.model.update(self._x_prev, self._u_prev, x, dt=self.dt)
            self._deltas.append(delta)
            self._rewards.append(r)
            self.last_delta_ = delta
        u_star = self._u_star(x, self._u_prev)
        # The actor learns CTD's suggestion only where the critic has one: where V is still
        # unrepresented (RFWR: no trusted field) its zero gradient would only erase a primed actor.
        covers = getattr(self.critic, "covers", None)
        if covers is None or covers(x):
            self.actor.update(x, u_star)
        base = self.actor.predict(x) if self.control == "actor" else float(u_star[0])
        # Noise inside the sigmoid (Doya: u = u_max s(A + σ n)); s⁻¹ of the base action, kept
        # off ±1 so a saturated actor can still be perturbed.
        z = math.atanh(min(max(base / self.u_max, -0.995), 0.995)) + self._noise()
        u = np.array([self.u_max * math.tanh(z)])
        self._x_prev = x
        self._u_prev = u  # until observe() reports what was executed
        return u

    def _act_compiled(self, observation, kinds: tuple[int, int]) -> np.ndarray:
        """``act`` by :func:`lab.learners.ctd.compiled.agent_step` (same numbers as below)."""
        trial = self._compiled_trial
        if trial is None:
            trial = self._start_compiled_trial(kinds)
        counts = trial.counts
        if counts[STEPS] == trial.states.shape[0]:
            trial.grow_record()
        if counts[K_MODEL] == trial.model_capacity or counts[K_ACTOR] == trial.actor_capacity:
            trial.sync()
            self._pack_compiled_trial(trial)
        if type(observation) is not np.ndarray or observation.dtype != np.float64 or observation.shape != (2,):
            observation = np.array(observation, dtype=np.float64).reshape(-1)
            if observation.shape != (2,):
                raise ValueError(f"observation must be (θ, θ̇), got shape {observation.shape}")
        u = compiled.agent_step(observation, self._noise(), self.learn_model, trial.memory, counts, *trial.parts,
                                trial.states, trial.rewards, trial.deltas)
        trial.sync()
        return np.array([u])

    def run_native(self, step, plant: np.ndarray, observation: np.ndarray, steps: int) -> int | None:
        """``steps`` rounds of ``act`` and ``observe`` around the C function ``step`` in one
        compiled call (:func:`lab.learners.ctd.compiled.real_trial`; see
        :meth:`lab.policy.Policy.run_native`): the same numbers as the rounds in Python. The
        exploration noise of all the steps is drawn first, as the steps would draw it (all of
        it, even if the plant stops early: reset after an error). ``None`` where the compiled
        step does not cover the agent's parts, or a subclass has its own ``act`` or ``observe``."""
        kinds = self._compiled_kinds()
        own = type(self)
        if kinds is None or own.act is not CTDAgent.act or own.observe is not CTDAgent.observe:
            return None  # a subclass's own act or observe would be skipped
        if type(observation) is not np.ndarray or observation.dtype != np.float64 or observation.shape != (2,):
            raise ValueError(f"observation must be a float64 (θ, θ̇) array the plant writes into, got {observation!r}")
        self._open = True
        trial = self._compiled_trial
        if trial is None:
            trial = self._start_compiled_trial(kinds)
        # Room for the steps without Python in between: record rows, a new field per step in the
        # model and the actor.
        trial.reserve_record(steps)
        trial.sync()
        self._pack_compiled_trial(trial, room=steps)
        noises = self._noise.draws(steps)
        status = compiled.real_trial(step, plant, observation, noises, self.learn_model, trial.memory, trial.counts,
                                     *trial.parts, trial.states, trial.rewards, trial.deltas)
        trial.sync()
        return int(status)

    def _close_compiled_steps(self) -> None:
        """Hand the compiled steps' record to the agent's lists and, for an RFWR critic, its
        transitions to the critic; the memory back to the agent's attributes."""
        trial, self._compiled_trial = self._compiled_trial, None
        if trial is None:
            return
        trial.sync()
        n = int(trial.counts[STEPS])
        first = 0 if trial.had_prev else 1  # the first step without a previous state has no transition
        if n > first:
            X = trial.states[first:n]
            X_prev = trial.states[first - 1 : n - 1] if first else np.vstack([trial.x_prev0, trial.states[: n - 1]])
            rewards, deltas = trial.rewards[first:n], trial.deltas[first:n]
            if trial.kinds[0] == compiled.CRITIC_RFWR:
                self.critic.record(X_prev, rewards, X, dt=self.dt, tau=self.tau, kappa=self.kappa)
            self._deltas.extend(deltas.tolist())
            self._rewards.extend(rewards.tolist())
            self.last_delta_ = float(deltas[-1])
        if trial.counts[HAS_PREV]:
            self._x_prev = trial.memory[X_PREV : X_PREV + 2].copy()
            self._u_prev = trial.memory[U_PREV : U_PREV + 1].copy()
            self._v_prev = float(trial.memory[V_PREV])

    def run_mental_trial(self, x0: np.ndarray, steps: int,
                         speed_bound: float) -> tuple[np.ndarray, np.ndarray] | None:
        """:func:`lab.learners.ctd.dyna.mental_trial`'s loop in one compiled call
        (:func:`lab.learners.ctd.compiled.mental_trial`; the agent must have been reset): the
        same numbers as the loop. Returns the visited states and the actions, and leaves the
        trial open; ``None`` where the compiled step does not cover the agent's parts or its model
        is not a learned RFWR one (the loop in Python then)."""
        kinds = self._compiled_kinds()
        if kinds is None or kinds[1] != compiled.MODEL_RFWR:
            return None
        self._close_compiled_steps()
        noises = self._noise.draws(steps)
        states, seen = np.empty((steps + 1, 2)), np.empty((steps, 2))
        actions = np.empty(steps)
        rewards, deltas = np.empty(steps - 1), np.empty(steps - 1)
        parts = self._compiled_parts(kinds, actor_room=steps)  # the actor may add a field per step
        actor_K, actor_updates = compiled.mental_trial(x0, self._u_prev, noises, float(speed_bound), *parts,
                                                       states, seen, actions, rewards, deltas)
        self._open = True
        actor = self.actor.rfwr_
        actor.record_compiled_updates(actor_K, actor.n_updates_ + actor_updates)  # the model learns nothing
        if kinds[0] == compiled.CRITIC_RFWR and steps > 1:
            self.critic.record(seen[:-1], rewards, seen[1:], dt=self.dt, tau=self.tau, kappa=self.kappa)
        self._deltas.extend(deltas.tolist())
        self._rewards.extend(rewards.tolist())
        if steps > 1:
            self.last_delta_ = float(deltas[-1])
        self._x_prev, self._u_prev = seen[-1].copy(), actions[-1:].copy()
        return states, actions[:, None]

    def observe(self, action) -> None:
        if type(action) is np.ndarray and action.ndim == 1 and action.dtype == np.float64:
            self._u_prev = action[:1].copy()
        else:
            self._u_prev = np.array(np.ravel(action)[:1], dtype=np.float64)
        if self._compiled_trial is not None:
            self._compiled_trial.memory[U_PREV] = self._u_prev[0]

    # Priming from demonstrations (the experiments' conditions b-d of 001 §2.1.1).
    def fit(self, demos, *, actor: bool = True, model: bool = True) -> CTDAgent:
        """Prime the actor and/or the model (001: "initial training") from demonstrations (a
        ``lab.data.Demonstrations``, or a list of ``Trajectory``), one pass over each trajectory
        in time order (the way an incremental learner watching the teacher would see it). Uses
        what was recorded, the observations ``(θ, θ̇)`` and the executed torque (001: "data
        vectors (θ, θ̇, τ)"), not the simulator's state; the model never learns across the seam
        between two trajectories. The critic learns online only. Returns self."""
        trajectories = demos.trajectories if hasattr(demos, "trajectories") else list(demos)
        for i, traj in enumerate(trajectories):
            if traj.observations.shape[1] != 2 or traj.actions.shape[1] != 1:
                raise ValueError(f"demonstration {i} ({traj.name!r}): need observations (T, 2) = (θ, θ̇) and "
                                 f"actions (T, 1) = (τ,), got {traj.observations.shape} and {traj.actions.shape}")
            if actor:
                self.prime_actor(traj.observations, traj.actions)
            if model:
                self.prime_model(traj.observations, traj.actions)
        return self

    def prime_actor(self, states: ArrayLike, actions: ArrayLike) -> CTDAgent:
        self.actor.fit(states, actions)
        return self

    def prime_model(self, states: ArrayLike, actions: ArrayLike) -> CTDAgent:
        if not hasattr(self.model, "fit"):
            raise TypeError(f"{type(self.model).__name__} cannot be primed")
        self.model.fit(states, actions, dt=self.dt)
        return self
