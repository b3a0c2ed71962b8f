"""Two policy learners from outside the lab, scored beside 000's five by

    lab run slotcar --quick --out results --learner examples/my_learners.py:LeastSquaresPolicy
    lab run slotcar --quick --out results --learner examples/my_learners.py:nearest_neighbours --learner-window 3

(and the same for ``moth`` and ``arm-pole-dual``). The lab fits each on the same demonstration
and seeds as its own learners and scores it the same way: held-out RMSE of the expected action,
normalised by the mean baseline's, closed loop, and DAgger where the experiment runs it.

- ``LeastSquaresPolicy`` has the lab's policy face, written with numpy alone: ``fit(demos)``
  (a list of trajectories with ``observations`` (T, do) and ``actions`` (T, da)), ``reset()``,
  ``act(o)`` and ``observe(a)``. Its ``fit`` takes ``targets`` too (the expert's labels of
  DAgger's rollouts), so DAgger runs for it.
- ``nearest_neighbours`` returns a scikit-learn regressor; the lab wraps it as a policy over
  the ``--learner-window`` latest observations and as many previous actions.
"""

from __future__ import annotations

import numpy as np


class LeastSquaresPolicy:
    """``a_k = W [o_k, a_{k-1}, 1]``, fitted by least squares: 000's reactive inputs."""

    def fit(self, demos, targets=None):
        self.first_action = np.vstack([np.asarray(t.actions) for t in demos]).mean(axis=0)  # before any action
        inputs, outputs = [], []
        for i, trajectory in enumerate(demos):
            observations, actions = np.asarray(trajectory.observations), np.asarray(trajectory.actions)
            labels = actions if targets is None else np.asarray(targets[i])
            previous = np.vstack([self.first_action, actions[:-1]])  # as act() sees it after reset()
            inputs.append(np.hstack([observations, previous, np.ones((len(actions), 1))]))
            outputs.append(labels)
        self.weights, *_ = np.linalg.lstsq(np.vstack(inputs), np.vstack(outputs), rcond=None)
        self.reset()
        return self

    def reset(self):
        self.previous = self.first_action.copy()

    def act(self, observation):
        return np.concatenate([observation, self.previous, [1.0]]) @ self.weights

    def observe(self, action):
        self.previous = np.asarray(action, dtype=float)


def nearest_neighbours():
    """k-nearest neighbours on standardised inputs (scikit-learn)."""
    from sklearn.neighbors import KNeighborsRegressor
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    return make_pipeline(StandardScaler(), KNeighborsRegressor(n_neighbors=10, weights="distance"))
