"""Learning LQR control from a demonstration (001 §2.2): the demonstrated linear policy and
model by least squares (``linear_fit``), Bradtke's (1993) Q-learning (``lqr_q``) and
model-based V-learning with offline policy iteration (``lqr_v``), and what they share: policy
iteration and the Riccati gain (``policy_iteration``), quadratic features (``quadratic``),
recursive least squares (``rls``) and the least-squares TD estimators (``td_estimators``).
"""
