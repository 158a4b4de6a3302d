"""Named leaderboard entries: every controller of ``baselines/``, built for a given environment.

- ``open_closed_ilc``, ``open_loop_ilc``, ``closed_loop_ilc``: the tuned presets, and their ``_paper``
  variants.
- ``open_closed_ilc_auto``: the paper's law with gains designed on the identified model.
- ``norm_optimal_ilc``: the learning gain computed from that model.
- ``pd`` and ``computed_torque``.
- The shipped RL agents ``ppo``, ``sac``, ``td3`` (torque variant) and ``ppo_residual``,
  ``sac_residual``, ``td3_residual``. They do not learn during the benchmark: each iteration is the
  same policy. Their learning curve on the episode axis comes from the training record shipped with
  the model.
"""

from __future__ import annotations

import json
from collections.abc import Callable

from brhl_baselines.feedback import ComputedTorqueController, PDController
from brhl_baselines.presets import make_ilc, make_norm_optimal
from brhl_baselines.rl import MODELS

ILC_SCHEMES = {"open_closed_ilc": "open_closed", "open_loop_ilc": "open_loop", "closed_loop_ilc": "closed_loop"}
RL_AGENTS = ("ppo", "sac", "td3", "ppo_residual", "sac_residual", "td3_residual")


def _ilc(scheme: str, preset: str) -> Callable:
    return lambda env: make_ilc(env, scheme, preset)


def _rl(name: str) -> Callable:
    def make(env):
        from brhl_baselines.rl import RLController

        algo, _, variant = name.partition("_")
        variant = variant or "torque"
        return RLController.load(MODELS / f"{algo}_{variant}.zip", variant, env)
    return make


ENTRIES: dict[str, Callable] = {
    **{name: _ilc(scheme, "tuned") for name, scheme in ILC_SCHEMES.items()},
    **{f"{name}_paper": _ilc(scheme, "paper") for name, scheme in ILC_SCHEMES.items()},
    "open_closed_ilc_auto": _ilc("open_closed", "auto"),
    "norm_optimal_ilc": make_norm_optimal,
    "pd": PDController.for_env,
    "computed_torque": ComputedTorqueController.for_env,
    **{name: _rl(name) for name in RL_AGENTS},
}
"""Entry name -> ``make(env) -> controller``."""


def rl_training_curve(name: str) -> list[dict] | None:
    """The training curve (episode, E_RMS) of an RL entry from its shipped record, or None."""
    if name not in RL_AGENTS:
        return None
    algo, _, variant = name.partition("_")
    path = MODELS / f"{algo}_{variant or 'torque'}.json"
    return json.loads(path.read_text())["curve"] if path.is_file() else None
