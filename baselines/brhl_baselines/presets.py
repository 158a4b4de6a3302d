"""Named controller presets: the paper's gains and the tuned ones found by the tuning scripts.

``paper``: Gamma = 1 N m/deg and Gamma' = 25 N m/deg (the paper's Section 4), every robust option off;
open-loop and closed-loop ILC take the paper's Gamma' and Gamma alone. ``tuned``: read from
``ilc_tuned.json`` beside this file, written by the tuning script ``python benchmarks/studies/tuning/tune_ilc.py``
(the procedure and grid are in that script's docstring and in the file). On ``BRHL/Walk-v0`` the ``tuned``
preset is read from ``ilc_tuned_walk.json`` instead, selected on walking tuning runs by
``python benchmarks/studies/tuning/tune_ilc.py --env walk``. ``damping_knee_tuned.json`` holds the finite-state
damping knee's schedule, chosen by ``python benchmarks/studies/walk/damping_knee.py``. Every preset file is
written through :func:`write_preset`, which checks that the readers of this module accept it.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import replace
from pathlib import Path

from brhl_baselines.damping_knee import DampingKnee, DampingSchedule
from brhl_baselines.ilc import ClosedLoopILC, OpenClosedILC, OpenLoopILC
from brhl_baselines.ilc_config import PAPER, ILCConfig
from brhl_baselines.norm_optimal import NormOptimalConfig, NormOptimalILC
from brhl_gym.envs.walk import BRHLWalkEnv
from brhl_gym.errors import ArgumentError, expect

TUNED_PATH = Path(__file__).with_name("ilc_tuned.json")
"""Where the tuning script writes the tuned presets (from u_0 = 0)."""
TUNED_WALK_PATH = Path(__file__).with_name("ilc_tuned_walk.json")
"""The tuned presets of ``BRHL/Walk-v0`` (from u_0 = 0), selected on walking tuning runs."""
TUNED_MODEL_INPUT_PATH = Path(__file__).with_name("ilc_tuned_model_input.json")
"""The tuned presets when every trial-1 input is the nominal model's (``initial_input="model"``)."""
NORM_OPTIMAL_TUNED_PATH = Path(__file__).with_name("norm_optimal_tuned.json")
"""The selected Q-filter and input weight of the leaderboard's norm-optimal ILC
(``python benchmarks/studies/tuning/tune_norm_optimal.py``)."""
PAPER_READINGS = ("deg", "rad")
"""The units the paper's unitless Gamma = 1, Gamma' = 25 may be read in: N m per degree or per radian."""
AUTO_PATH = Path(__file__).with_name("ilc_auto.json")
"""Where ``benchmarks/brhl_benchmarks/design_ilc.py`` writes the model-designed open-closed configuration."""
PRESETS = ("tuned", "paper", "auto")
"""Allowed presets of :func:`make_ilc` (``auto`` only for the open-closed scheme)."""

SCHEMES = {"open_closed": OpenClosedILC, "open_loop": OpenLoopILC, "closed_loop": ClosedLoopILC}
"""Scheme name -> controller class."""
DAMPING_KNEE_TUNED_PATH = Path(__file__).with_name("damping_knee_tuned.json")
"""The finite-state damping knee's schedule (:func:`damping_knee_schedule`), chosen on walking tuning seeds."""
PRESET_FILES = {"tuned": TUNED_PATH, "tuned_model_input": TUNED_MODEL_INPUT_PATH, "tuned_walk": TUNED_WALK_PATH,
                "auto": AUTO_PATH, "norm_optimal": NORM_OPTIMAL_TUNED_PATH, "damping_knee": DAMPING_KNEE_TUNED_PATH}
"""Kind of preset file -> where :func:`write_preset` writes it by default and this module reads it."""


def tuned_path(initial_input: str = "zero", ground: bool = False) -> Path:
    """The tuned presets' file for ``initial_input`` (``"zero"`` or ``"model"``); ``ground``: Walk-v0's."""
    if initial_input not in ("zero", "model"):
        raise ArgumentError(f"initial_input must be one of ['zero', 'model']; got {initial_input!r}")
    expect(isinstance(ground, bool), "ground", ground, "True or False")
    if ground:
        expect(initial_input == "zero", "initial_input", initial_input, "'zero' (the only walking tuned preset)")
        return TUNED_WALK_PATH
    return TUNED_PATH if initial_input == "zero" else TUNED_MODEL_INPUT_PATH


def walks(env) -> bool:
    """Whether ``env`` (wrapped or not) is ``BRHL/Walk-v0``, the robot on the ground."""
    return isinstance(env.unwrapped, BRHLWalkEnv)


def tuned_config(scheme: str, initial_input: str = "zero", ground: bool = False) -> ILCConfig:
    """The tuned configuration of ``scheme``.

    From ``ilc_tuned.json``, for ``initial_input="model"`` from ``ilc_tuned_model_input.json`` (tuned by
    the same procedure from the model's first input), for ``ground=True`` from ``ilc_tuned_walk.json``
    (tuned on Walk-v0).
    """
    if scheme not in SCHEMES:
        raise ArgumentError(f"scheme must be one of {sorted(SCHEMES)}; got {scheme!r}")
    path = tuned_path(initial_input, ground)
    if not path.is_file():
        flag = " --env walk" if ground else "" if initial_input == "zero" else f" --initial-input {initial_input}"
        raise FileNotFoundError(f"{path} is missing: run `python benchmarks/studies/tuning/tune_ilc.py{flag}` "
                                "to create it")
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
        raise FileNotFoundError(f"{AUTO_PATH} is missing: run `python benchmarks/studies/tuning/design_ilc.py` "
                                "to create it")
    return ILCConfig.from_dict(json.loads(AUTO_PATH.read_text())["best"]["config"])


def make_ilc(env, scheme: str, preset: str = "tuned", initial_policy=None) -> OpenClosedILC:
    """An ILC controller of ``scheme`` (open_closed, open_loop, closed_loop) with ``preset`` (tuned, paper, auto).

    ``tuned`` on ``BRHL/Walk-v0`` is the walking preset (:func:`tuned_config` with ``ground=True``).
    ``auto`` is the open-closed law with the gains designed on the identified model, see
    :mod:`brhl_baselines.gain_design`. ``initial_policy`` (a controller, e.g. a trained RL policy) runs
    each experiment's first trial and so warm-starts the law (:class:`~brhl_baselines.ilc.OpenClosedILC`).
    """
    if preset not in PRESETS:
        raise ArgumentError(f"preset must be one of {list(PRESETS)}; got {preset!r}")
    if preset == "auto":
        if scheme != "open_closed":
            raise ArgumentError(f"preset 'auto' exists for scheme 'open_closed' only; got scheme {scheme!r}")
        config = auto_config()
    else:
        config = tuned_config(scheme, ground=walks(env)) if preset == "tuned" else paper_config(scheme)
    return SCHEMES[scheme].for_env(env, config, initial_policy=initial_policy)


def norm_optimal_config() -> NormOptimalConfig:
    """The leaderboard's ``norm_optimal_ilc``: unit joint weights, the Q-filter and Rw of ``norm_optimal_tuned.json``.

    Those two were selected on tuning seeds by ``python benchmarks/studies/tuning/tune_norm_optimal.py``. Its feedback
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


def damping_knee_schedule() -> DampingSchedule:
    """The damping schedule of ``damping_knee_tuned.json`` (the leaderboard's ``damping_knee``)."""
    if not DAMPING_KNEE_TUNED_PATH.is_file():
        raise FileNotFoundError(f"{DAMPING_KNEE_TUNED_PATH} is missing: run "
                                "`python benchmarks/studies/walk/damping_knee.py` to create it")
    return _schedule(json.loads(DAMPING_KNEE_TUNED_PATH.read_text())["best"])


def _schedule(best: dict) -> DampingSchedule:
    return DampingSchedule(**{k: tuple(v) if isinstance(v, list) else v for k, v in best.items()})


def make_damping_knee(env) -> DampingKnee:
    """The bionic knee by :func:`damping_knee_schedule`'s finite-state damping, hip and ankle by the tuned ILC."""
    return DampingKnee.for_env(env, make_ilc(env, "open_closed", "tuned"), damping_knee_schedule())


def _check_preset(kind: str, payload: dict) -> None:
    """Raise ArgumentError unless this module's readers accept ``payload`` as the ``kind`` file."""
    if kind in ("tuned", "tuned_model_input", "tuned_walk"):
        initial_input = "model" if kind == "tuned_model_input" else "zero"
        for scheme in SCHEMES:
            config = ILCConfig.from_dict(payload["schemes"][scheme]["best"])
            expect(config.initial_input == initial_input, f"{kind} preset's {scheme} initial_input",
                   config.initial_input, f"{initial_input!r}, the first input of the {kind} presets")
    elif kind == "auto":
        ILCConfig.from_dict(payload["best"]["config"])
    elif kind == "damping_knee":
        _schedule(payload["best"])
    else:
        best = payload["best"]
        NormOptimalConfig(q_filter_hz=best["q_filter_hz"], r_weight=best["r_weight"])


def write_preset(kind: str, payload: dict, path: str | Path | None = None) -> Path:
    """Write a tuning script's preset file, after checking that this module can read it back.

    The file is JSON indented by two spaces with a final newline, written atomically (a temporary file
    beside it, then renamed), so that a reader never sees it half written.

    Args:
        kind: which preset file: ``"tuned"`` (:func:`tuned_config` from u_0 = 0), ``"tuned_model_input"``
            (the same from the model's first input), ``"tuned_walk"`` (the same on Walk-v0), ``"auto"``
            (:func:`auto_config`), ``"norm_optimal"`` (:func:`norm_optimal_config`) or ``"damping_knee"``
            (:func:`damping_knee_schedule`); see :data:`PRESET_FILES`.
        payload: the file's contents. ``tuned*``: ``payload["schemes"][scheme]["best"]`` an
            :class:`~brhl_baselines.ilc_config.ILCConfig` dict for every scheme of :data:`SCHEMES`;
            ``auto``: ``payload["best"]["config"]`` one; ``norm_optimal``: ``payload["best"]`` with the
            ``q_filter_hz`` (Hz or None) and ``r_weight`` (1/(N m)^2) of the leaderboard's norm-optimal ILC;
            ``damping_knee``: ``payload["best"]`` a :class:`~brhl_baselines.damping_knee.DampingSchedule` dict.
        path: where to write instead of the preset's own file (e.g. a tuning script's ``--out``).

    Returns:
        The path written.

    Raises:
        ArgumentError: an unknown ``kind``, or a ``payload`` that the readers would refuse (nothing is
            written then).
    """
    if kind not in PRESET_FILES:
        raise ArgumentError(f"kind must be one of {sorted(PRESET_FILES)}; got {kind!r}")
    try:
        _check_preset(kind, payload)
        text = json.dumps(payload, indent=2) + "\n"
    except (KeyError, TypeError, ValueError) as exc:
        raise ArgumentError(f"the {kind} preset cannot be read back: {type(exc).__name__}: {exc}") from exc
    path = Path(path) if path is not None else PRESET_FILES[kind]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        tmp.write_text(text)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path
