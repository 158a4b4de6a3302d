"""Named controller presets: the paper's gains and the tuned ones found by ``benchmarks/brhl_benchmarks/tune_ilc.py``.

``paper``: Gamma = 1 N m/deg and Gamma' = 25 N m/deg (the paper's Section 4), every robust option off;
open-loop and closed-loop ILC take the paper's Gamma' and Gamma alone. ``tuned``: read from
``ilc_tuned.json`` beside this file, written by the tuning script (the procedure and grid are in that
script's docstring and in the file).
"""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

from brhl_baselines.ilc import ClosedLoopILC, OpenClosedILC, OpenLoopILC
from brhl_baselines.ilc_config import PAPER, ILCConfig
from brhl_baselines.norm_optimal import NormOptimalConfig, NormOptimalILC
from brhl_gym.errors import ArgumentError

TUNED_PATH = Path(__file__).with_name("ilc_tuned.json")
"""Where the tuning script writes the tuned presets (from u_0 = 0)."""
TUNED_MODEL_INPUT_PATH = Path(__file__).with_name("ilc_tuned_model_input.json")
"""The tuned presets when every trial-1 input is the nominal model's (``initial_input="model"``)."""
NORM_OPTIMAL_TUNED_PATH = Path(__file__).with_name("norm_optimal_tuned.json")
"""The selected Q-filter and input weight of the leaderboard's norm-optimal ILC
(``python -m brhl_benchmarks.tune_norm_optimal``)."""
PAPER_READINGS = ("deg", "rad")
"""The units the paper's unitless Gamma = 1, Gamma' = 25 may be read in: N m per degree or per radian."""
AUTO_PATH = Path(__file__).with_name("ilc_auto.json")
"""Where ``benchmarks/brhl_benchmarks/design_ilc.py`` writes the model-designed open-closed configuration."""
PRESETS = ("tuned", "paper", "auto")
"""Allowed presets of :func:`make_ilc` (``auto`` only for the open-closed scheme)."""

SCHEMES = {"open_closed": OpenClosedILC, "open_loop": OpenLoopILC, "closed_loop": ClosedLoopILC}
"""Scheme name -> controller class."""


def tuned_path(initial_input: str = "zero") -> Path:
    """The tuned presets' file for ``initial_input`` (``"zero"`` or ``"model"``)."""
    if initial_input not in ("zero", "model"):
        raise ArgumentError(f"initial_input must be one of ['zero', 'model']; got {initial_input!r}")
    return TUNED_PATH if initial_input == "zero" else TUNED_MODEL_INPUT_PATH


def tuned_config(scheme: str, initial_input: str = "zero") -> ILCConfig:
    """The tuned configuration of ``scheme``.

    From ``ilc_tuned.json``, or for ``initial_input="model"`` from ``ilc_tuned_model_input.json`` (tuned
    by the same procedure from the model's first input).
    """
    if scheme not in SCHEMES:
        raise ArgumentError(f"scheme must be one of {sorted(SCHEMES)}; got {scheme!r}")
    path = tuned_path(initial_input)
    if not path.is_file():
        flag = "" if initial_input == "zero" else f" --initial-input {initial_input}"
        raise FileNotFoundError(f"{path} is missing: run `python -m brhl_benchmarks.tune_ilc{flag}` to create it")
    data = json.loads(path.read_text())["schemes"][scheme]["best"]
    return ILCConfig.from_dict(data)


def paper_config(scheme: str, reading: str = "deg") -> ILCConfig:
    """The paper's gains for ``scheme`` (the special cases zero the other gain).

    ``reading``: the paper gives Gamma = 1 and Gamma' = 25 without units; ``"deg"`` reads them in N m per
    degree (the ``paper`` preset), ``"rad"`` in N m per radian (57.3 times smaller per degree).
    """
    if scheme not in SCHEMES:
        raise ArgumentError(f"scheme must be one of {sorted(SCHEMES)}; got {scheme!r}")
    if reading not in PAPER_READINGS:
        raise ArgumentError(f"reading must be one of {list(PAPER_READINGS)}; got {reading!r}")
    scale = 1.0 if reading == "deg" else math.pi / 180.0
    config = replace(PAPER, gamma=PAPER.gamma * scale, gamma_prime=PAPER.gamma_prime * scale)
    if scheme == "open_loop":
        return replace(config, gamma=0.0)
    if scheme == "closed_loop":
        return replace(config, gamma_prime=0.0)
    return config


def auto_config() -> ILCConfig:
    """The open-closed configuration designed on the lifted model (``ilc_auto.json``)."""
    if not AUTO_PATH.is_file():
        raise FileNotFoundError(f"{AUTO_PATH} is missing: run `python -m brhl_benchmarks.design_ilc` to create it")
    return ILCConfig.from_dict(json.loads(AUTO_PATH.read_text())["best"]["config"])


def make_ilc(env, scheme: str, preset: str = "tuned") -> OpenClosedILC:
    """An ILC controller of ``scheme`` (open_closed, open_loop, closed_loop) with ``preset`` (tuned, paper, auto).

    ``auto`` is the open-closed law with the gains designed on the identified model, see
    :mod:`brhl_baselines.gain_design`.
    """
    if preset not in PRESETS:
        raise ArgumentError(f"preset must be one of {list(PRESETS)}; got {preset!r}")
    if preset == "auto":
        if scheme != "open_closed":
            raise ArgumentError(f"preset 'auto' exists for scheme 'open_closed' only; got scheme {scheme!r}")
        config = auto_config()
    else:
        config = tuned_config(scheme) if preset == "tuned" else paper_config(scheme)
    return SCHEMES[scheme].for_env(env, config)


def norm_optimal_config() -> NormOptimalConfig:
    """The leaderboard's ``norm_optimal_ilc``: unit joint weights, the Q-filter and Rw of ``norm_optimal_tuned.json``.

    Those two were selected on tuning seeds by ``python -m brhl_benchmarks.tune_norm_optimal``. Its feedback
    gains are the tuned open-closed ILC's, so both start from the same first trial and differ only in how
    they learn.
    """
    if not NORM_OPTIMAL_TUNED_PATH.is_file():
        raise FileNotFoundError(f"{NORM_OPTIMAL_TUNED_PATH} is missing: run `python -m "
                                "brhl_benchmarks.tune_norm_optimal` to create it")
    best = json.loads(NORM_OPTIMAL_TUNED_PATH.read_text())["best"]
    tuned = tuned_config("open_closed")
    return NormOptimalConfig(gamma=tuned.gamma, gamma_d=tuned.gamma_d, q_filter_hz=best["q_filter_hz"],
                             r_weight=best["r_weight"])


def make_norm_optimal(env) -> NormOptimalILC:
    """Norm-optimal ILC with :func:`norm_optimal_config` on ``env``'s cached nominal model."""
    return NormOptimalILC.for_env(env, norm_optimal_config())
