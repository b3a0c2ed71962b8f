"""RFWR's fixed numbers: the thresholds and bounds both update engines and the prediction
share, each with its source or the reason for our choice."""

from __future__ import annotations

# Only fields with w > 0.001 are updated (REFERENCES step 1). We use the same cut for
# prediction: it bounds how far a local linear model is extrapolated (~3.7 σ of a Gaussian).
W_ACTIVE = 1e-3
# Initial RLS covariance (REFERENCES step 3): a negligible ridge, 1e-10 per unit weight.
P_INIT = 1e10
# A field's LOO statistics (E, H, R) start once its weight before the sample reaches
# 2 (n_in + 1), and its metric is learned once those statistics hold a weight of 4 (n_in + 1).
# Before that the local fit is barely determined, h is close to 1 and e_cv is the error of a
# fit to a handful of points; with λ near 1 such early errors stay in E, H and R for thousands
# of updates and bias later metric steps toward wider fields. And J = E/W is a mean: over a
# weight of 0.01 its gradient is 100 times too large, so early steps only trip the step guard
# and halve the rate for good. Starting both at n_in + 1 let ridge fields of the cross function
# widen without bound; on the cross test (tests/test_rfwr.py) these thresholds give nMSE 0.036,
# 3 and 8 (n_in + 1) gave 0.035-0.037, metric learning from 2 (n_in + 1) gave 0.042-0.053.
# Our choices; the references are silent.
STATS_FACTOR = 2.0
LEARN_FACTOR = 4.0
# Trustworthy (REFERENCES step 7, "enough data, bounded diag(P)·var_x"): the LOO statistics
# have started (so there is a confidence) and every variance inflation factor P_ii · S_ii
# (diag(P) times the centred weighted scatter, i.e. diag(P)·var_x·W) is at most 1e3. Inputs
# that vary only together (along a line, say) leave P_ii near its 1e10 prior across that line
# and the slope there would be noise; an input that does not vary at all has S_ii = 0 and does
# not count. The bound is our choice.
VIF_MAX = 1e3
# Samples with leverage h > 0.99 are left out of the LOO statistics and the metric step:
# 1/(1 − h)² amplifies rounding there and one such point would dominate J. Our choice.
MAX_LEVERAGE = 0.99
# The step guard of REFERENCES step 4: a step changing M by more than 10 % of max|M| is
# rejected and the rate halved. Rejecting (rather than shrinking the step until it fits) means
# one outlier costs one halving, not a collapse of the rate.
STEP_GUARD = 0.1
# Meta-learning keeps log α within these bounds so exp() can neither overflow nor reach 0.
LOG_ALPHA_BOUNDS = (-30.0, 30.0)
PREDICT_CHUNK = 1 << 16  # points × fields evaluated at once in predict (memory bound)
KERNELS = ("gaussian", "bisquare")
ENGINES = ("compiled", "vectorized", "reference")  # RFWR.engine: numba, NumPy over the active fields, per field
# Samples (inputs and targets) an RFWR learns must lie within ±1e30: its sufficient statistics
# hold squares and products of a few of them, which then stay far below float64's 1.8e308 (an
# update with y = 1e160 made 80 state entries inf). Queries to predict are not bounded. Ours.
SAMPLE_BOUND = 1e30
