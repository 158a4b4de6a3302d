"""The RL hyperparameters in rl-zoo3's YAML format, written from ``rl_hyperparameters.yaml`` (one source).

rl-zoo3 (https://github.com/DLR-RM/rl-baselines3-zoo) trains on ``BRHL/Track-v0`` as it is registered:

    python -m rl_zoo3.train --algo ppo --env BRHL/Track-v0 --gym-packages brhl_gym
        -conf baselines/brhl_baselines/rl_zoo3/ppo_torque.yml

One file per algorithm and variant (rl-zoo3 keys a file by environment id), for the ``torque`` and
``residual`` variants; the residual one wraps the environment in :class:`~brhl_baselines.rl.
ResidualActionWrapper` through rl-zoo3's ``env_wrapper``. The memory variants train under
disturbance objects, which rl-zoo3's YAML cannot express: train them with
:mod:`brhl_baselines.train_rl`. Budgets (``n_timesteps``): 1 M steps for PPO, 300 k for SAC and TD3.

The table's presets (:data:`ZOO_PRESETS`) are written too, as ``<algo>_<variant>_<preset>.yml``, with
rl-zoo3's own budget of 1 M steps. The training options translate: ``normalize`` is rl-zoo3's own key,
``lin_`` schedules are rl-zoo3's form, and ``early_end_penalty`` becomes an ``env_wrapper`` entry of
:class:`~brhl_baselines.rl.EarlyEndPenalty`.

    python -m brhl_baselines.zoo            # rewrite the files (tests check they are up to date)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from brhl_baselines.rl import ALGORITHMS, hyperparameters

ZOO_DIR = Path(__file__).with_name("rl_zoo3")
"""Where the rl-zoo3 files live."""
ZOO_VARIANTS = ("torque", "residual")
"""The variants rl-zoo3 can train from a YAML file."""
N_TIMESTEPS = {"ppo": 1_000_000, "sac": 300_000, "td3": 300_000}
"""Training budgets in environment steps."""
ZOO_PRESETS = {"zoo": {"sac": 1_000_000, "td3": 1_000_000}}
"""The presets of the table written as rl-zoo3 files: their algorithms and budgets (rl-zoo3's for PyBullet)."""
ENV_ID = "BRHL/Track-v0"


def _python_literal(value) -> str:
    """rl-zoo3 evaluates ``policy_kwargs`` from a string: the dict as Python source."""
    items = ", ".join(f"{k}={v!r}" for k, v in value.items())
    return f"dict({items})"


def zoo_hyperparameters(algo: str, variant: str, preset: str | None = None) -> dict:
    """rl-zoo3's hyperparameters of ``algo`` / ``variant`` (or the table's ``preset``) for ``BRHL/Track-v0``."""
    params = hyperparameters(algo, variant, preset=preset)
    budget = N_TIMESTEPS[algo] if preset is None else ZOO_PRESETS[preset][algo]
    out: dict = {"n_timesteps": budget, "policy": "MlpPolicy"}
    noise = params.pop("action_noise_std", None)
    if noise is not None:
        out |= {"noise_type": "normal", "noise_std": noise}
    if "policy_kwargs" in params:
        params["policy_kwargs"] = _python_literal(params["policy_kwargs"])
    penalty = params.pop("early_end_penalty", None)
    out |= params
    wrappers: list = ["brhl_baselines.rl.ResidualActionWrapper"] if variant == "residual" else []
    if penalty is not None:
        worst = None if penalty == "observed" else penalty
        wrappers.append({"brhl_baselines.rl.EarlyEndPenalty": {"worst_reward": worst}})
    if wrappers:
        out["env_wrapper"] = wrappers[0] if len(wrappers) == 1 and isinstance(wrappers[0], str) else wrappers
    return {ENV_ID: out}


def file_name(algo: str, variant: str, preset: str | None = None) -> str:
    """``<algo>_<variant>.yml``, or ``<algo>_<variant>_<preset>.yml``."""
    return f"{algo}_{variant}.yml" if preset is None else f"{algo}_{variant}_{preset}.yml"


def render(algo: str, variant: str, preset: str | None = None) -> str:
    """The YAML text of one file."""
    import yaml

    what = f"{variant} variant" if preset is None else f"{variant} variant, preset {preset}"
    head = (f"# rl-zoo3 hyperparameters of {algo.upper()} ({what}) on {ENV_ID}, written by\n"
            "# `python -m brhl_baselines.zoo` from rl_hyperparameters.yaml. Train with:\n"
            f"#   python -m rl_zoo3.train --algo {algo} --env {ENV_ID} --gym-packages brhl_gym -conf <this file>\n")
    return head + yaml.safe_dump(zoo_hyperparameters(algo, variant, preset), sort_keys=False)


def files() -> list[tuple[str, str, str | None]]:
    """(algo, variant, preset) of every file: the table's entries, then its presets."""
    out: list[tuple[str, str, str | None]] = [(a, v, None) for a in ALGORITHMS for v in ZOO_VARIANTS]
    return out + [(a, v, p) for p, algos in ZOO_PRESETS.items() for a in algos for v in ZOO_VARIANTS]


def main(argv: list[str] | None = None) -> list[Path]:
    """Write every file; returns their paths."""
    parser = argparse.ArgumentParser(description="write the rl-zoo3 hyperparameter files")
    parser.add_argument("--out", type=Path, default=ZOO_DIR)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    paths = []
    for algo, variant, preset in files():
        path = args.out / file_name(algo, variant, preset)
        path.write_text(render(algo, variant, preset))
        paths.append(path)
    print(f"wrote {len(paths)} files in {args.out}")
    return paths


if __name__ == "__main__":
    main()
