"""Hand-written mutants: realistic mistakes a change could make, each of which some test must
catch (``make mutants`` applies them one at a time; ``tools/mutants/run.py``).

Each mutant replaces one exact snippet of one file (it must occur exactly once) and names the
tests expected to kill it: the quick-scale golden test of every experiment whose numbers it
moves, and the unit tests of the part it breaks. A mutant no test kills is a hole in the tests.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Mutant:
    name: str
    file: str
    find: str
    replace: str
    tests: tuple[str, ...]  # pytest node ids or files, run together with -x
    why: str  # the mistake it stands for


def golden(*experiments: str) -> tuple[str, ...]:
    return tuple(f"tests/test_golden.py::test_quick_curves_match_golden[{e}]" for e in experiments)


MUTANTS = (
    Mutant("slotcar-scores-the-training-half", "experiments/slotcar.py",
           'metrics[f"rmse_{name}"] = expected_action_rmse(learner, test)',
           'metrics[f"rmse_{name}"] = expected_action_rmse(learner, train)',
           golden("slotcar"), "000's learners scored on the half they were fitted on (issue 41's first example)"),
    Mutant("arm-pole-learns-from-the-commanded-u", "lab/learners/lqr/predictive.py",
           'if self.command_source == "observed":', 'if self.command_source != "observed":',
           (*golden("arm-pole"), "tests/test_predictive_lqr.py"),
           "001's u = x_dd observed swapped for the commanded u (issue 41's second example)"),
    Mutant("moth-tests-on-a-training-flight", "experiments/moth.py",
           "train_flights, test_flight = flights[:2], flights[2]",
           "train_flights, test_flight = flights[:2], flights[1]", golden("moth"),
           "the held-out trial is one the learners were trained on"),
    Mutant("arm-pole-vision-one-frame-late", "lab/domains/arm_pole/tasks.py",
           "self.delay_frames = round(cfg.vision_delay * cfg.control_rate_hz)",
           "self.delay_frames = round(cfg.vision_delay * cfg.control_rate_hz) + 1",
           (*golden("arm-pole"), "tests/domains/test_arm_pole.py"), "an off-by-one in the vision delay line"),
    Mutant("predictor-centre-off-by-one", "lab/learners/lqr/predictive.py",
           "centre = self._steps - self.delay - self.window // 2",
           "centre = self._steps - self.delay - self.window // 2 - 1",
           (*golden("arm-pole"), "tests/test_predictive_lqr.py"),
           "the commanded u aligned one step off the smoothed measurement"),
    Mutant("arm-command-noise-dropped", "lab/domains/arm_pole/tasks.py",
           "command = command + self._command_noise * rng.standard_normal(2)",
           "command = command + 0.0 * rng.standard_normal(2)",
           ("tests/domains/test_arm_pole.py",), "a noise term dropped (the draw kept, so the stream is unchanged)"),
    Mutant("servo-mass-error-ignored", "lab/domains/arm_pole/servo.py",
           "scale = rng.uniform(1 - mass_error, 1 + mass_error)", "scale = 1.0 + 0.0 * rng.uniform(1 - mass_error, 1 + mass_error)",
           (*golden("arm-pole"), "tests/domains/test_arm_pole.py"), "the servo's deliberate model error lost"),
    Mutant("cartpole-fails-on-the-wrong-angle", "lab/domains/cartpole/tasks.py",
           "return bool(abs(state[2]) > self.config.fail_angle", "return bool(abs(state[3]) > self.config.fail_angle",
           (*golden("cartpole-lqr"), "tests/domains/test_cartpole.py"), "a state index off by one"),
    Mutant("pendulum-reward-sign", "lab/domains/pendulum/tasks.py",
           "return float(np.cos(state[0]))", "return float(-np.cos(state[0]))",
           (*golden("swingup-ctd"), "tests/domains/test_pendulum.py"), "a sign: the swing-up rewarded for hanging down"),
    Mutant("lqr-expert-positive-feedback", "lab/experts/lqr.py",
           "return np.clip(self.u_ref - self.K @ error, self.action_low, self.action_high)",
           "return np.clip(self.u_ref + self.K @ error, self.action_low, self.action_high)",
           (*golden("cartpole-lqr"), "tests/test_lqr.py"), "a sign in the expert's feedback"),
    Mutant("td-error-discount-sign", "lab/learners/ctd/critics.py",
           "return float(r + ((1.0 - dt / tau) * v - v_prev) / dt)", "return float(r + ((1.0 + dt / tau) * v - v_prev) / dt)",
           (*golden("swingup-rbf-learner"), "tests/test_ctd.py"), "a sign in Doya's discounting"),
    Mutant("ridge-penalty-ignored", "lab/learners/policy_id/policies.py",
           "lam = float(alpha) * (np.trace(gram) / max(d, 1) if relative else 1.0)",
           "lam = 0.0 * float(alpha) * (np.trace(gram) / max(d, 1) if relative else 1.0)",
           (*golden("slotcar"), "tests/test_policy_learners.py"), "the ridge penalty dropped"),
    Mutant("slotcar-replay-same-noise-seed", "experiments/slotcar.py",
           "seed=seed + 20_000, options={\"state\": demo.states[0]}", "seed=seed, options={\"state\": demo.states[0]}",
           golden("slotcar"), "a wrong seed stream: the replay repeats the demonstration's noise"),
    Mutant("hsepsr-regulariser-scaled", "lab/learners/policy_id/hsepsr.py",
           "lam = kbr_reg * np.trace(second) / len(second)", "lam = 10.0 * kbr_reg * np.trace(second) / len(second)",
           (*golden("slotcar"), "tests/test_hsepsr.py"), "the kernel Bayes rule's regulariser scaled by 10"),
    Mutant("moth-collision-at-the-frame-start-only", "lab/domains/moth/forest.py",
           "t = np.clip(offset @ step / length2, 0.0, 1.0)", "t = np.clip(offset @ step / length2, 0.0, 0.0)",
           (*golden("moth"), "tests/domains/test_moth.py"), "the swept collision test reduced to a point"),
    Mutant("rate-interval-at-twice-the-level", "lab/harness/stats.py",
           'interval = proportion_interval(successes, trials, 1.0 - level, method="exact")',
           'interval = proportion_interval(successes, trials, 1.0 - 2 * level, method="exact")',
           ("tests/test_stats.py",), "a rate's claim read off a 90 % interval: each side tested at 5 %, not 2.5 %"),
    Mutant("median-difference-without-bonferroni", "lab/harness/stats.py",
           "each = 1.0 - (1.0 - level) / 2", "each = level", ("tests/test_stats.py",),
           "two medians' intervals each at the joint level: the difference's interval covers less than stated"),
    Mutant("t-interval-population-std", "lab/harness/stats.py",
           "np.std(x, ddof=1)", "np.std(x, ddof=0)", ("tests/test_harness.py",),
           "the sample standard deviation without Bessel's correction"),
    Mutant("n4sid-horizon-off-by-one", "lab/learners/policy_id/subspace.py",
           "i = int(horizon)", "i = int(horizon) + 1", (*golden("n4sid-optimum"), "tests/test_n4sid.py"),
           "the block Hankel matrices one block row taller than asked for"),
    Mutant("dagger-beta-inverted", "lab/learners/policy_id/dagger.py",
           "schedule = cls.ross(float(beta), rounds)", "schedule = cls.ross(1.0 - float(beta), rounds)",
           ("tests/test_dagger.py", *golden("slotcar")),
           "the probability that the expert acts inverted: DAgger's rollouts driven by the expert"),
    Mutant("servo-safety-stop-inverted", "lab/domains/arm_pole/servo.py",
           "if dx * dx + dy * dy > radius * radius:", "if dx * dx + dy * dy < radius * radius:",
           ("tests/domains/test_arm_pole.py",), "the safety stop active inside its radius instead of beyond it"),
    Mutant("q-noise-process-force-dropped", "experiments/cartpole_q_noise.py",
           '"process": ((0.02, 0.05, 0.1, 0.2, 0.4), lambda v: {"process_noise": v}),',
           '"process": ((0.02, 0.05, 0.1, 0.2, 0.4), lambda v: {"process_noise": 0.0 * v}),',
           golden("cartpole-q-noise"), "a sweep's varied noise never reaching the trial"),
    Mutant("pole-tilt-rate-sign", "lab/domains/arm_pole/physics.py",
           "dx, dy, dz = wy * nz - wz * ny, wz * nx - wx * nz, wx * ny - wy * nx",
           "dx, dy, dz = wz * ny - wy * nz, wz * nx - wx * nz, wx * ny - wy * nx",
           (*golden("arm-pole"), "tests/domains/test_arm_pole.py"), "a sign in the pole's tilt rate (a cross product)"),
    Mutant("angle-wrap-half-circle", "lab/angles.py",
           "    return (theta + math.pi) % _TWO_PI - math.pi", "    return (theta + math.pi) % math.pi - math.pi",
           ("tests/test_sim.py", "tests/domains/test_pendulum.py", *golden("swingup-ctd")),
           "angles wrapped modulo pi instead of 2 pi"),
    Mutant("user-learner-failures-undecide-the-claims", "lab/harness/experiment.py",
           'failed = [r for r in getattr(records, "failed", []) if r.get("condition") not in added]',
           'failed = list(getattr(records, "failed", []))', ("tests/test_external_learners.py",),
           "a user's failing learner (lab run --learner) leaves the paper's claims undecided"),
    Mutant("user-learner-code-not-fingerprinted", "lab/harness/fingerprint.py",
           'external = {f"{LEARNER_PART} {learner}": _digest(learner_code(learner))} if _is_spec(learner) else {}',
           "external = {}", ("tests/test_external_learners.py",),
           "an edited user learner's records kept as fresh: stamped with code they were not computed by"),
    Mutant("window-regressor-sees-no-previous-action", "lab/learners/policy_id/external.py",
           'return {**params, "lags": self.lags, "use_previous_action": True}',
           'return {**params, "lags": self.lags, "use_previous_action": False}', ("tests/test_external_learners.py",),
           "a regressor's window without the previous actions it is documented to see"),
    Mutant("replayed-targets-not-recomputed", "lab/learners/ctd/critics.py",
           "        for _ in range(self.replay_passes):\n"
           "            fits = [self._lambda_returns(X, rewards, X_next) for X, rewards, X_next in self._replay]\n",
           "        fits = [self._lambda_returns(X, rewards, X_next) for X, rewards, X_next in self._replay]\n"
           "        for _ in range(self.replay_passes):\n",
           ("tests/test_ctd.py::test_replayed_lambda_returns_bring_the_rfwr_critic_nearer_the_value_it_follows",
            *golden("swingup-ctd")),
           "replayed λ-returns fitted again with the targets of the first pass (issue 38: the target must follow V)"),
    Mutant("swingup-learner-critic-without-replay", "experiments/_swingup.py",
           "return RFWRCritic(seed=seed, **{**RFWR_CRITIC, **options})", "return RFWRCritic(seed=seed, **options)",
           ("tests/test_dyna.py::test_swingup_agent_swaps_components_and_refuses_unknown_ones", *golden("swingup-ctd")),
           "001's learner silently back on the critic before issue 38"),
)
