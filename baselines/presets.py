"""Named controller presets: the paper's gains and the tuned ones found by ``benchmarks/tune_ilc.py``.

``paper``: Gamma = 1 N m/deg and Gamma' = 25 N m/deg (the paper's Section 4), every robust option off;
open-loop and closed-loop ILC take the paper's Gamma' and Gamma alone. ``tuned``: read from
``ilc_tuned.json`` beside this file, written by the tuning script (the procedure and grid are in that
script's docstring and in the file).
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from baselines.ilc import PAPER, ClosedLoopILC, ILCConfig, OpenClosedILC, OpenLoopILC
from brhl_gym.errors import ArgumentError

TUNED_PATH = Path(__file__).with_name("ilc_tuned.json")
"""Where the tuning script writes the tuned presets."""

SCHEMES = {"open_closed": OpenClosedILC, "open_loop": OpenLoopILC, "closed_loop": ClosedLoopILC}
"""Scheme name -> controller class."""


def tuned_config(scheme: str) -> ILCConfig:
    """The tuned configuration of ``scheme`` from ``ilc_tuned.json``."""
    if scheme not in SCHEMES:
        raise ArgumentError(f"scheme must be one of {sorted(SCHEMES)}; got {scheme!r}")
    if not TUNED_PATH.is_file():
        raise FileNotFoundError(f"{TUNED_PATH} is missing: run `python -m benchmarks.tune_ilc` to create it")
    data = json.loads(TUNED_PATH.read_text())["schemes"][scheme]["best"]
    return ILCConfig.from_dict(data)


def paper_config(scheme: str) -> ILCConfig:
    """The paper's gains for ``scheme`` (the special cases zero the other gain)."""
    if scheme not in SCHEMES:
        raise ArgumentError(f"scheme must be one of {sorted(SCHEMES)}; got {scheme!r}")
    if scheme == "open_loop":
        return replace(PAPER, gamma=0.0)
    if scheme == "closed_loop":
        return replace(PAPER, gamma_prime=0.0)
    return PAPER


def make_ilc(env, scheme: str, preset: str = "tuned") -> OpenClosedILC:
    """An ILC controller of ``scheme`` (open_closed, open_loop, closed_loop) with ``preset`` (tuned, paper)."""
    if preset not in ("tuned", "paper"):
        raise ArgumentError(f"preset must be 'tuned' or 'paper'; got {preset!r}")
    config = tuned_config(scheme) if preset == "tuned" else paper_config(scheme)
    return SCHEMES[scheme].for_env(env, config)
