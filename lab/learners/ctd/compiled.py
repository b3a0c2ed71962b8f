"""The CTD agent's step compiled by numba, for the learner of 001 §2.1.1 as the lab builds it:
an :class:`~lab.learners.ctd.critics.RFWRCritic` fitted to λ-returns at the end of each trial
(so V is fixed within a trial), an :class:`~lab.learners.ctd.models.RFWRModel` and an
:class:`~lab.learners.ctd.actor.RFWRActor`, with the default reward cos θ.

One call does what :meth:`CTDAgent.act <lab.learners.ctd.agent.CTDAgent.act>` does in Python
for those parts (V and ∂V/∂x at x, the TD error, the model's update on the last transition and
∂f/∂u at (x, u_prev), u*, the gated actor update, the actor's action, the noisy command), with
the same RFWR kernels (:mod:`lab.learners.rfwr.compiled`) and the same arithmetic, so both give
the same numbers (``tests/test_ctd.py`` compares them); the agent uses it where it applies
(:func:`applies`) and its Python step everywhere else. What stays in Python: the state's wrap,
the exploration noise's draw and the trial's bookkeeping.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from lab.learners.rfwr.compiled import evaluate_point, step_then_point

# agent_params: dt, tau, u_max, c, V's lower and upper bound, whether the actor acts (1.0) or u* (0.0).
(_DT, _TAU, _U_MAX, _C, _V_LOW, _V_HIGH, _ACTOR_ACTS) = range(7)
# out: u, r, δ, V(x), K of the model, K of the actor, whether the model and the actor learned.
OUT_SIZE = 8


@njit(cache=True)
def agent_step(x, has_prev, x_prev, u_prev, v_prev, noise, learn_model, params,  # noqa: PLR0913
               Sc, Kc, ic, fc, cc, Sm, Km, im, fm, cm, Sa, Ka, ia, fa, ca, out):
    """One agent step at the wrapped state ``x`` (see the module docstring); ``S*``, ``K*`` and
    the packed ``i*, f*, c*`` are the critic's, model's and actor's RFWR states (the model and
    the actor must have room for one more field). Writes :data:`OUT_SIZE` values into ``out``."""
    dt, u_max = params[_DT], params[_U_MAX]
    # V, ∂V/∂x and coverage at x (the critic does not change within a trial).
    critic_out = np.empty(4)
    evaluate_point(Sc, Kc, x, ic, fc, cc, critic_out, True)
    v = min(max(critic_out[0], params[_V_LOW]), params[_V_HIGH])
    covers = critic_out[3] > 0.0
    r = 0.0
    delta = 0.0
    model_learned = 0.0
    query = np.empty(3)
    query[0], query[1], query[2] = x[0], x[1], u_prev[0]
    model_out = np.empty(2 + 6 + 1)
    if has_prev:
        r = 0.5 * (math.cos(x_prev[0]) + math.cos(x[0]))  # the trapezoidal reward (agent.py)
        delta = r + ((1.0 - dt / params[_TAU]) * v - v_prev) / dt
    if has_prev and learn_model:
        norm = cm[3 * 9:]
        xn = np.empty(3)
        xn[0], xn[1], xn[2] = x_prev[0] / norm[0], x_prev[1] / norm[1], u_prev[0] / norm[2]
        target = np.empty(2)
        d0 = x[0] - x_prev[0]
        target[0] = ((d0 + math.pi) % (2.0 * math.pi) - math.pi) / dt  # the wrapped angle increment
        target[1] = (x[1] - x_prev[1]) / dt
        Km = step_then_point(Sm, Km, xn, target, im, fm, cm, np.empty(2), query, model_out, True)
        model_learned = 1.0
    else:
        evaluate_point(Sm, Km, query, im, fm, cm, model_out, True)
    # u* = u_max tanh((∂f/∂u)ᵀ (∂V/∂x)ᵀ / c); ∂f/∂u is the Jacobian's last column.
    u_star = u_max * math.tanh((critic_out[1] * model_out[2 + 2] + critic_out[2] * model_out[2 + 5]) / params[_C])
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
