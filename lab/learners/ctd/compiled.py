"""The CTD agent's step, and a whole DYNA mental trial, compiled by numba: the learner of
001 §2.1.1 as the lab builds it and the ablation's swaps of its parts.

What it covers (:meth:`CTDAgent._compiled_kinds <lab.learners.ctd.agent.CTDAgent>` decides):

- critic: an :class:`~lab.learners.ctd.critics.RFWRCritic` fitted to λ-returns at the end of
  each trial (so V is fixed within a trial; :data:`CRITIC_RFWR`), or Doya's
  :class:`~lab.learners.ctd.critics.LinearCritic` on
  :class:`~lab.learners.ctd.critics.PeriodicRBF` features, learning every step with its
  eligibility trace (:data:`CRITIC_RBF`);
- model: an :class:`~lab.learners.ctd.models.RFWRModel` (:data:`MODEL_RFWR`) or a model that
  learns nothing and has a constant ∂f/∂u, such as the pendulum's equations
  (:data:`MODEL_FIXED`);
- an :class:`~lab.learners.ctd.actor.RFWRActor`, acting or not, and the reward cos θ.

One call does what :meth:`CTDAgent.act <lab.learners.ctd.agent.CTDAgent.act>` does in Python
(V and ∂V/∂x, the TD error, the critic's and the model's updates, ∂f/∂u, u*, the gated actor
update, the actor's action, the noisy command), with the same RFWR kernels
(:mod:`lab.learners.rfwr.compiled`) and the same order of arithmetic. The RFWR parts give the
Python step's numbers bit for bit; the RBF features' ``exp`` is libm's, NumPy's is its own, so
the RBF critic agrees with its Python form to rounding (``tests/test_ctd.py`` checks both). The
agent's memory between steps, its counts and the trial's record live in arrays the kernel
updates, so a step is one call with little Python around it; what stays in Python is the
exploration noise's draw and growing the arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from lab.angles import wrap_float
from lab.learners.rfwr.compiled import evaluate_point, step_then_point

CRITIC_RFWR, CRITIC_RBF = 0, 1
MODEL_RFWR, MODEL_FIXED = 0, 1

# params: dt, tau, u_max, c, V's lower and upper bound, whether the actor acts (1.0) or u* (0.0),
# the critic's and the model's kind, the linear critic's eta and kappa.
(_DT, _TAU, _U_MAX, _C, _V_LOW, _V_HIGH, _ACTOR_ACTS, _CRITIC_KIND, _MODEL_KIND, _ETA, _KAPPA) = range(11)
N_PARAMS = 11
# out: u, r, δ, V(x), K of the model, K of the actor, whether the model and the actor learned.
OUT_SIZE = 8

# ``theta`` wrapped to [-pi, pi): the lab's one wrap (lab.angles.wrap_float), compiled here.
_wrap = njit(cache=True, inline="always")(wrap_float)


@njit(cache=True)
def rbf_features(x, centers, widths, phi, dphi):
    """:class:`~lab.learners.ctd.critics.PeriodicRBF`'s ``(φ, ∂φ/∂x)`` at ``x`` into ``phi``
    ``(p,)`` and ``dphi`` ``(p, 2)``, with its equations (the exponents shifted by their
    largest, so a state far off the grid keeps its nearest centre's weight 1)."""
    p = centers.shape[0]
    w0, w1 = widths[0], widths[1]
    q_min = np.inf
    for i in range(p):
        z0 = _wrap(x[0] - centers[i, 0]) / w0
        z1 = (x[1] - centers[i, 1]) / w1
        q = 0.5 * (z0 * z0 + z1 * z1)
        phi[i] = q
        dphi[i, 0] = z0
        dphi[i, 1] = z1
        q_min = min(q_min, q)
    s = 0.0
    for i in range(p):
        phi[i] = math.exp(q_min - phi[i])  # a_i
        s += phi[i]
    sum0 = 0.0
    sum1 = 0.0
    for i in range(p):
        a = phi[i]
        dphi[i, 0] = -a * dphi[i, 0] / w0  # ∂a_i/∂x
        dphi[i, 1] = -a * dphi[i, 1] / w1
        sum0 += dphi[i, 0]
        sum1 += dphi[i, 1]
    for i in range(p):
        phi[i] = phi[i] / s
        dphi[i, 0] = (dphi[i, 0] - phi[i] * sum0) / s
        dphi[i, 1] = (dphi[i, 1] - phi[i] * sum1) / s


@njit(cache=True)
def _dot(w, phi):
    acc = 0.0
    for i in range(w.shape[0]):
        acc += w[i] * phi[i]
    return acc


@njit(cache=True)
def _step(x, has_prev, x_prev, u_prev, v_prev, noise, learn_model, params,  # noqa: PLR0913
          Sc, Kc, ic, fc, cc, w, e, centers, widths, Sm, Km, im, fm, cm, gain, Sa, Ka, ia, fa, ca, out):
    """One agent step (see :func:`agent_step`)."""
    dt, u_max = params[_DT], params[_U_MAX]
    critic_kind, model_kind = int(params[_CRITIC_KIND]), int(params[_MODEL_KIND])
    r = 0.0
    delta = 0.0
    if has_prev:
        r = 0.5 * (math.cos(x_prev[0]) + math.cos(x[0]))  # the trapezoidal reward (agent.py)
    # V, ∂V/∂x and coverage at x.
    grad0 = 0.0
    grad1 = 0.0
    if critic_kind == CRITIC_RFWR:  # fixed within the trial
        critic_out = np.empty(4)
        evaluate_point(Sc, Kc, x, ic, fc, cc, critic_out, True)
        v = min(max(critic_out[0], params[_V_LOW]), params[_V_HIGH])
        covers = critic_out[3] > 0.0
        if has_prev:
            delta = r + ((1.0 - dt / params[_TAU]) * v - v_prev) / dt
        grad0, grad1 = critic_out[1], critic_out[2]
    else:  # LinearCritic.update, then its gradient at x with the new weights
        p = w.shape[0]
        phi = np.empty(p)
        dphi = np.empty((p, 2))
        rbf_features(x, centers, widths, phi, dphi)
        if has_prev:
            phi_prev = np.empty(p)
            dphi_prev = np.empty((p, 2))
            rbf_features(x_prev, centers, widths, phi_prev, dphi_prev)
            delta = r + ((1.0 - dt / params[_TAU]) * _dot(w, phi) - _dot(w, phi_prev)) / dt
            kappa = params[_KAPPA]
            for i in range(p):
                e[i] += dt * (-e[i] / kappa + phi_prev[i])
            rate = dt * params[_ETA] * delta
            for i in range(p):
                w[i] += rate * e[i]
        v = _dot(w, phi)
        for i in range(p):
            grad0 += w[i] * dphi[i, 0]
        for i in range(p):
            grad1 += w[i] * dphi[i, 1]
        covers = True  # a linear critic represents V everywhere
    model_learned = 0.0
    if model_kind == MODEL_RFWR:
        query = np.empty(3)
        query[0], query[1], query[2] = x[0], x[1], u_prev[0]
        model_out = np.empty(2 + 6 + 1)
        if has_prev and learn_model:
            norm = cm[3 * 9:]
            xn = np.empty(3)
            xn[0], xn[1], xn[2] = x_prev[0] / norm[0], x_prev[1] / norm[1], u_prev[0] / norm[2]
            target = np.empty(2)
            d0 = x[0] - x_prev[0]
            target[0] = _wrap(d0) / dt  # the wrapped angle increment
            target[1] = (x[1] - x_prev[1]) / dt
            Km = step_then_point(Sm, Km, xn, target, im, fm, cm, np.empty(2), query, model_out, True)
            model_learned = 1.0
        else:
            evaluate_point(Sm, Km, query, im, fm, cm, model_out, True)
        b0, b1 = model_out[2 + 2], model_out[2 + 5]  # ∂f/∂u: the Jacobian's last column
    else:
        b0, b1 = gain[0], gain[1]
    # u* = u_max tanh((∂f/∂u)ᵀ (∂V/∂x)ᵀ / c)
    s = 0.0
    s += grad0 * b0
    s += grad1 * b1
    u_star = u_max * math.tanh(s / params[_C])
    actor_out = np.empty(1 + 2 + 1)
    actor_learned = 0.0
    if covers:  # the actor gate (agent.py)
        norm = ca[3 * 4:]
        xn = np.empty(2)
        xn[0], xn[1] = x[0] / norm[0], x[1] / norm[1]
        target = np.empty(1)
        target[0] = u_star
        Ka = step_then_point(Sa, Ka, xn, target, ia, fa, ca, np.empty(1), x, actor_out, False)
        actor_learned = 1.0
    else:
        evaluate_point(Sa, Ka, x, ia, fa, ca, actor_out, False)
    base = actor_out[0] if params[_ACTOR_ACTS] > 0.0 else u_star
    z = math.atanh(min(max(base / u_max, -0.995), 0.995)) + noise
    out[0] = u_max * math.tanh(z)
    out[1] = r
    out[2] = delta
    out[3] = v
    out[4] = Km
    out[5] = Ka
    out[6] = model_learned
    out[7] = actor_learned


# memory: the agent's x_{t−Δt} (θ, θ̇), u_{t−Δt}, V(x_{t−Δt}) and the model's largest |θ̇| seen
# (offsets public: the agent reads and writes them between steps).
(X_PREV, U_PREV, V_PREV, SPEED_SEEN) = (0, 2, 3, 4)
MEMORY_SIZE = 5
# counts: whether x_{t−Δt} exists, K of the model and of the actor, how many updates each made
# in the trial, the trial's steps so far.
(HAS_PREV, K_MODEL, K_ACTOR, MODEL_UPDATES, ACTOR_UPDATES, STEPS) = range(6)
COUNTS_SIZE = 6


@njit(cache=True)
def agent_step(observation, noise, learn_model, memory, counts, params,  # noqa: PLR0913
               Sc, Kc, ic, fc, cc, w, e, centers, widths, Sm, im, fm, cm, gain, Sa, ia, fa, ca,
               states, rewards, deltas):
    """One agent step at ``observation`` ``(θ, θ̇)`` (see the module docstring); returns the
    command. The agent's memory between steps and its counts are updated in place (see
    :data:`MEMORY_SIZE`, :data:`COUNTS_SIZE`); the step's wrapped state, reward and TD error
    go into row ``counts[steps]`` of ``states``, ``rewards`` and ``deltas`` (reward and TD
    error meaningless on a step without a previous state). ``S*`` and the packed ``i*, f*,
    c*`` are the RFWR states of the critic, the model and the actor (the model and the actor
    must have room for one more field); ``w, e, centers, widths`` the linear critic's weights,
    trace and features (updated in place); ``gain`` a fixed model's ∂f/∂u; the parts a kind
    does not use are placeholders."""
    x = np.empty(2)
    x[0] = _wrap(observation[0])
    x[1] = observation[1]
    x_prev = memory[X_PREV:X_PREV + 2]
    has_prev = counts[HAS_PREV] != 0
    out = np.empty(OUT_SIZE)
    _step(x, has_prev, x_prev, memory[U_PREV:U_PREV + 1], memory[V_PREV], noise, learn_model, params,
          Sc, Kc, ic, fc, cc, w, e, centers, widths, Sm, counts[K_MODEL], im, fm, cm, gain,
          Sa, counts[K_ACTOR], ia, fa, ca, out)
    if out[6] > 0.0:
        memory[SPEED_SEEN] = max(memory[SPEED_SEEN], abs(x_prev[1]), abs(x[1]))
    counts[K_MODEL] = int(out[4])
    counts[K_ACTOR] = int(out[5])
    counts[MODEL_UPDATES] += int(out[6])
    counts[ACTOR_UPDATES] += int(out[7])
    k = counts[STEPS]
    states[k, 0], states[k, 1] = x[0], x[1]
    rewards[k] = out[1]
    deltas[k] = out[2]
    counts[STEPS] = k + 1
    counts[HAS_PREV] = 1
    memory[X_PREV], memory[X_PREV + 1] = x[0], x[1]
    memory[U_PREV] = out[0]  # until the agent observes what was executed
    memory[V_PREV] = out[3]
    return out[0]


@njit(cache=True)
def mental_trial(x0, u0, noises, speed_bound, params,  # noqa: PLR0913
                 Sc, Kc, ic, fc, cc, w, e, centers, widths, Sm, Km, im, fm, cm, gain, Sa, Ka, ia, fa, ca,
                 states, seen, actions, rewards, deltas):
    """A DYNA mental trial in the agent's RFWR model (:func:`lab.learners.ctd.dyna.mental_trial`'s
    loop): from the wrapped state ``x0`` with last action ``u0``, one agent step per entry of
    ``noises`` (the exploration noise of each step), then an Euler step of the model's
    prediction, θ̇ clipped to ``±speed_bound`` and θ wrapped. The model does not learn. Writes
    the visited states ``(steps + 1, 2)``, the states as the agent saw them (wrapped once more,
    as :meth:`CTDAgent.act <lab.learners.ctd.agent.CTDAgent.act>` does) ``(steps, 2)``, the
    actions ``(steps,)`` and, per transition, the reward and TD error ``(steps − 1,)``; returns
    the actor's new K and how many times the actor learned."""
    steps = noises.shape[0]
    dt = params[_DT]
    out = np.empty(OUT_SIZE)
    x = np.empty(2)
    x_prev = np.empty(2)
    u_prev = np.empty(1)
    x[0], x[1] = x0[0], x0[1]
    u_prev[0] = u0[0]
    states[0, 0], states[0, 1] = x[0], x[1]
    v_prev = 0.0
    query = np.empty(3)
    f = np.empty(2 + 6 + 1)
    x_agent = np.empty(2)
    actor_updates = 0
    for k in range(steps):
        # The agent wraps what it is given (CTDAgent.act), the trial integrates its own state.
        x_agent[0], x_agent[1] = _wrap(x[0]), x[1]
        _step(x_agent, k > 0, x_prev, u_prev, v_prev, noises[k], False, params,
              Sc, Kc, ic, fc, cc, w, e, centers, widths, Sm, Km, im, fm, cm, gain, Sa, Ka, ia, fa, ca, out)
        u = out[0]
        Ka = int(out[5])
        actor_updates += int(out[7])
        seen[k, 0], seen[k, 1] = x_agent[0], x_agent[1]
        if k > 0:
            rewards[k - 1] = out[1]
            deltas[k - 1] = out[2]
        v_prev = out[3]
        actions[k] = u
        x_prev[0], x_prev[1] = x_agent[0], x_agent[1]
        u_prev[0] = u
        query[0], query[1], query[2] = x[0], x[1], u
        evaluate_point(Sm, Km, query, im, fm, cm, f, False)
        theta = x[0] + dt * f[0]
        omega = min(max(x[1] + dt * f[1], -speed_bound), speed_bound)
        x[0] = _wrap(theta)
        x[1] = omega
        states[k + 1, 0], states[k + 1, 1] = x[0], x[1]
    return Ka, actor_updates


@njit(cache=True)
def real_trial(plant_step, plant, observation, noises, learn_model, memory, counts, params,  # noqa: PLR0913
               Sc, Kc, ic, fc, cc, w, e, centers, widths, Sm, im, fm, cm, gain, Sa, ia, fa, ca,
               states, rewards, deltas):
    """:meth:`CTDAgent.run_native <lab.learners.ctd.agent.CTDAgent.run_native>`'s loop: per
    entry of ``noises`` (the exploration noise of each step) one :func:`agent_step` at
    ``observation``, then ``status = plant_step(plant, command, executed, observation)``, a C
    function of the world the agent acts in that executes the command, writes what was
    executed and the next observation; the agent observes the executed command. Stops at the
    first nonzero status and returns it (0 when every step was taken). The model and the actor
    must have room for a new field per step, the record for a row per step."""
    command = np.empty(1)
    executed = np.empty(1)
    for k in range(noises.shape[0]):
        command[0] = agent_step(observation, noises[k], learn_model, memory, counts, params,
                                Sc, Kc, ic, fc, cc, w, e, centers, widths, Sm, im, fm, cm, gain, Sa, ia, fa, ca,
                                states, rewards, deltas)
        status = plant_step(plant.ctypes, command.ctypes, executed.ctypes, observation.ctypes)
        if status != 0:
            return status
        memory[U_PREV] = executed[0]  # CTDAgent.observe
    return 0
