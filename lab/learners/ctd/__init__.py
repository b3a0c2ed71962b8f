"""Continuous-time TD learning (CTD; Doya 2000) for continuous states and actions, with the
value-gradient policy and an RFWR actor, as Schaal (001 §2.1) uses it for the swing-up, and
DYNA-CTD's mental trials in a learned model (001 §2.1.2). Equations in
``../shared/REFERENCES.md``, "CTD"; each module's docstring gives its part.

- ``state``: the wrapped state ``(θ, θ̇)`` every part sees;
- ``critics``: the TD error and the value functions (linear on periodic RBFs, RFWR);
- ``models``: what a dynamics model offers, and the one RFWR learns;
- ``actor``: the RFWR actor and the low-pass exploration noise;
- ``agent``: :class:`~lab.learners.ctd.agent.CTDAgent`, which puts them together and learns
  online while it acts, and the value-gradient action;
- ``dyna``: the learning loop, real trials and DYNA's mental trials.

The learner knows no domain: the control period, the action limit, the start of the mental
trials and what a trial is measured by are its caller's.
"""
