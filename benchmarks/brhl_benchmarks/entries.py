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
- The memory agents ``ppo_memory``, ``ppo_residual_memory``, ``ppo_increment`` and ``ppo_learned_gain``:
  the same fixed policy, but it sees the previous trial (:class:`brhl_gym.wrappers.PreviousTrial`), so
  its trials can improve from one iteration to the next as an ILC law's do (the last two also keep a
  feedforward that their actions change from trial to trial: :mod:`brhl_baselines.rl`).
- The other training seeds of a shipped agent, ``<agent>__seed<k>`` (``models/seeds/``): rows of their
  own, and more runs of their agent in the aggregates across scenarios.

Beyond these, an entry is any ``make(env) -> controller`` callable (the controller of
:mod:`brhl_baselines.contract`: ``predict``, optionally ``begin_trial`` / ``end_trial``), named either

- as ``module:callable`` (``mypkg.mymodule:make_controller``, attributes may be dotted), imported where
  the cell runs, so the module must be importable there (installed, or on ``PYTHONPATH``); or
- by the name under which an installed distribution registers it in the entry-point group
  ``brhl_gym.entries`` (``[project.entry-points."brhl_gym.entries"] my_ilc = "mypkg.mymodule:make"``).

A built-in name wins over an installed entry point of the same name.
"""

from __future__ import annotations

import importlib
import json
from collections.abc import Callable
from importlib.metadata import entry_points
from pathlib import Path

from brhl_baselines.feedback import ComputedTorqueController, PDController
from brhl_baselines.presets import make_ilc, make_norm_optimal
from brhl_baselines.rl import MODELS
from brhl_gym.errors import ArgumentError

ILC_SCHEMES = {"open_closed_ilc": "open_closed", "open_loop_ilc": "open_loop", "closed_loop_ilc": "closed_loop"}
MEMORY_AGENTS = ("ppo_memory", "ppo_residual_memory", "ppo_increment", "ppo_learned_gain")
RL_AGENTS = ("ppo", "sac", "td3", "ppo_residual", "sac_residual", "td3_residual", *MEMORY_AGENTS)
SEED_MARK = "__seed"
"""``<agent>__seed<k>``: the agent trained with training seed k (``models/seeds/``); the shipped one is seed 0."""


def base_entry(name: str) -> str:
    """The entry an ``<agent>__seed<k>`` entry is a training seed of (the name itself otherwise)."""
    return name.partition(SEED_MARK)[0]


def _model_file(name: str) -> Path:
    """The shipped model (``.zip``) of an RL entry: ``ppo`` -> ``ppo_torque.zip``, with ``seeds/`` for seed k."""
    base, _, k = name.partition(SEED_MARK)
    algo, _, variant = base.partition("_")
    stem = f"{algo}_{variant or 'torque'}"
    return MODELS / "seeds" / f"{stem}{SEED_MARK}{k}.zip" if k else MODELS / f"{stem}.zip"


def _seed_agents() -> tuple[str, ...]:
    """Every shipped training seed of an RL agent, as an entry name."""
    names = []
    for path in sorted((MODELS / "seeds").glob(f"*{SEED_MARK}*.npz")):
        stem, _, k = path.stem.partition(SEED_MARK)
        algo, _, variant = stem.partition("_")
        names.append(f"{algo if variant == 'torque' else stem}{SEED_MARK}{k}")
    return tuple(n for n in names if base_entry(n) in RL_AGENTS)


SEED_AGENTS = _seed_agents()
"""The other training seeds of the shipped agents: their own rows, and runs of their agent across scenarios."""
IN_SAMPLE: dict[str, tuple[str, ...]] = {
    **{name: ("nominal", "white_noise") for name in ILC_SCHEMES},  # tune_ilc: nominal 1000, white_noise 1001-1002
    "open_closed_ilc_auto": ("nominal",),  # designed on the identified model of the nominal plant
    "norm_optimal_ilc": ("nominal", "white_noise", "mismatch"),  # tune_norm_optimal: those scenarios, seeds >= 1000
    **{name: ("nominal",) for name in RL_AGENTS if name not in MEMORY_AGENTS},  # trained on the nominal env
    **{name: ("combined",) for name in MEMORY_AGENTS},  # trained under combined's disturbances, seeds >= 10 000
}
"""Entry -> the scenarios whose conditions its preset was selected or its agent trained on (on other seeds,
where the scenario is random). Its rows there are in-sample; ``pd``, ``computed_torque`` and the paper's
gains were not selected on any scenario, and the ``heldout_`` scenarios are out-of-sample for every entry."""


def _ilc(scheme: str, preset: str) -> Callable:
    return lambda env: make_ilc(env, scheme, preset)


def _rl(name: str) -> Callable:
    def make(env):
        from brhl_baselines.rl import RLController

        variant = base_entry(name).partition("_")[2] or "torque"
        return RLController.load(_model_file(name), variant, env)
    return make


ENTRIES: dict[str, Callable] = {
    **{name: _ilc(scheme, "tuned") for name, scheme in ILC_SCHEMES.items()},
    **{f"{name}_paper": _ilc(scheme, "paper") for name, scheme in ILC_SCHEMES.items()},
    "open_closed_ilc_auto": _ilc("open_closed", "auto"),
    "norm_optimal_ilc": make_norm_optimal,
    "pd": PDController.for_env,
    "computed_torque": ComputedTorqueController.for_env,
    **{name: _rl(name) for name in (*RL_AGENTS, *SEED_AGENTS)},
}
"""Entry name -> ``make(env) -> controller``."""
ENTRY_POINT_GROUP = "brhl_gym.entries"
"""The entry-point group in which installed distributions register named entries."""


TRACK_ONLY = (*RL_AGENTS, *SEED_AGENTS, "norm_optimal_ilc")
"""Entries that run on ``BRHL/Track-v0`` only: the shipped RL agents (their networks take Track-v0's 32
observations) and norm-optimal ILC (its lifted model assumes the fixed crotch, on which the artificial
leg does not move the bionic one)."""


def family(entry: str) -> str:
    """The family an entry belongs to, for the figures: ILC, model-based ILC, feedback, RL, RL with memory."""
    base = base_entry(entry)
    if base in ("open_closed_ilc_auto", "norm_optimal_ilc"):
        return "model-based ILC"
    if base.endswith("_ilc") or base.endswith("_ilc_paper"):
        return "ILC"
    if base in ("pd", "computed_torque"):
        return "feedback"
    if base in MEMORY_AGENTS:
        return "RL with memory"
    if base in RL_AGENTS:
        return "RL"
    return "other"


def in_sample(entry: str, scenario: str) -> bool:
    """Whether ``entry``'s result in ``scenario`` is in-sample: its conditions selected or trained the entry."""
    return scenario in IN_SAMPLE.get(base_entry(entry), ())


def applies(entry: str, scenario: str) -> bool:
    """Whether ``entry`` runs in ``scenario``: every entry does, but those of :data:`TRACK_ONLY` only there."""
    from brhl_benchmarks.scenarios import env_id

    return entry not in TRACK_ONLY or env_id(scenario) == "BRHL/Track-v0"


def installed_entries() -> dict[str, str]:
    """Named entries registered by installed distributions: name -> ``module:callable`` (not imported)."""
    return {ep.name: ep.value for ep in entry_points(group=ENTRY_POINT_GROUP) if ep.name not in ENTRIES}


def entry_names() -> list[str]:
    """Every entry that runs by name: the built-in ones, then the installed ones."""
    return [*ENTRIES, *installed_entries()]


def resolve(name: str) -> Callable:
    """The ``make(env) -> controller`` callable of an entry: built-in, installed, or ``module:callable``.

    Raises:
        ArgumentError: the name is none of these, or its module or attribute cannot be imported, or it
            is not callable.
    """
    if name in ENTRIES:
        return ENTRIES[name]
    target = installed_entries().get(name, name)
    module_name, colon, attribute = target.partition(":")
    if not colon or not module_name or not attribute:
        raise ArgumentError(f"entry {name!r} is neither a known entry ({', '.join(entry_names())}) nor a "
                            "'module:callable' reference such as 'mypkg.mymodule:make_controller'")
    try:
        obj = importlib.import_module(module_name)
    except ImportError as exc:
        raise ArgumentError(f"entry {name!r}: cannot import module {module_name!r} ({exc}); it must be "
                            "installed or on PYTHONPATH") from exc
    for part in attribute.split("."):
        if not hasattr(obj, part):
            raise ArgumentError(f"entry {name!r}: module {module_name!r} has no attribute {attribute!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ArgumentError(f"entry {name!r}: {target!r} is a {type(obj).__name__}, not a callable "
                            "make(env) -> controller")
    return obj


def rl_training_curve(name: str) -> list[dict] | None:
    """The training curve (episode, E_RMS) of an RL entry from its shipped record, or None."""
    if base_entry(name) not in RL_AGENTS:
        return None
    path = _model_file(name).with_suffix(".json")
    return json.loads(path.read_text())["curve"] if path.is_file() else None
