"""Controllers for ``BRHL/Track-v0``: the paper's ILC schemes, feedback baselines and their analysis.

Every controller satisfies one contract (:mod:`brhl_baselines.contract`), so one evaluator scores ILC,
feedback and RL alike. Imports ``brhl_gym`` only.
"""
