"""Controllers the domains' demonstrators are built from, knowing no domain: discrete and
continuous LQR (Riccati) and the saturated linear-feedback policy ``LQRPolicy``. Each domain's
experts are in ``lab/domains/<name>/experts.py``; ``lab.domains.make_expert`` builds one.
"""

from lab.experts.lqr import LQRPolicy, LQRSolution, continuous_from_discrete, discrete_from_continuous, lqr

__all__ = ["LQRPolicy", "LQRSolution", "continuous_from_discrete", "discrete_from_continuous", "lqr"]
