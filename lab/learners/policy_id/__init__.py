"""Policies learned from demonstrations (000): the shared estimator and policy face
(``policies``); reactive baselines, mean, ridge and kernel regression (``reactive``); dynamic
policies by subspace identification (``subspace`` algorithms, ``n4sid`` policy) and HSE-PSR
(``hsepsr``); DAgger (``dagger``); scoring against the expert's actions and in closed loop
(``evaluation``) and time-blocked cross-validation (``crossval``).
"""
