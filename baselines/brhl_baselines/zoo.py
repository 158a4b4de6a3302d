"""The RL hyperparameters in rl-zoo3's YAML format, written from ``rl_hyperparameters.yaml`` (one source).

rl-zoo3 (https://github.com/DLR-RM/rl-baselines3-zoo) trains on ``BRHL/Track-v0`` as it is registered:

    python -m rl_zoo3.train --algo ppo --env BRHL/Track-v0 --gym-packages brhl_gym
        -conf baselines/brhl_baselines/rl_zoo3/ppo_torque.yml

One file per algorithm and variant (rl-zoo3 keys a file by environment id), for the ``torque`` and
``residual`` variants; the residual one wraps the environment in :class:`~brhl_baselines.rl.
ResidualActionWrapper` through rl-zoo3's ``env_wrapper``. The memory variants train under
disturbance objects, which rl-zoo3's YAML cannot express: train them with
:mod:`brhl_baselines.train_rl`. Budgets (``n_timesteps``): 1 M steps for PPO, 300 k for SAC and TD3.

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
ENV_ID = "BRHL/Track-v0"


def _python_literal(value) -> str:
    """rl-zoo3 evaluates ``policy_kwargs`` from a string: the dict as Python source."""
    items = ", ".join(f"{k}={v!r}" for k, v in value.items())
    return f"dict({items})"


def zoo_hyperparameters(algo: str, variant: str) -> dict:
    """rl-zoo3's hyperparameters of ``algo`` / ``variant`` for ``BRHL/Track-v0``."""
    params = hyperparameters(algo, variant)
    out: dict = {"n_timesteps": N_TIMESTEPS[algo], "policy": "MlpPolicy"}
    noise = params.pop("action_noise_std", None)
    if noise is not None:
        out |= {"noise_type": "normal", "noise_std": noise}
    if "policy_kwargs" in params:
        params["policy_kwargs"] = _python_literal(params["policy_kwargs"])
    out |= params
    if variant == "residual":
        out["env_wrapper"] = "brhl_baselines.rl.ResidualActionWrapper"
    return {ENV_ID: out}


def render(algo: str, variant: str) -> str:
    """The YAML text of one file."""
    import yaml

    head = (f"# rl-zoo3 hyperparameters of {algo.upper()} ({variant} variant) on {ENV_ID}, written by\n"
            "# `python -m brhl_baselines.zoo` from rl_hyperparameters.yaml. Train with:\n"
            f"#   python -m rl_zoo3.train --algo {algo} --env {ENV_ID} --gym-packages brhl_gym -conf <this file>\n")
    return head + yaml.safe_dump(zoo_hyperparameters(algo, variant), sort_keys=False)


def main(argv: list[str] | None = None) -> list[Path]:
    """Write every file; returns their paths."""
    parser = argparse.ArgumentParser(description="write the rl-zoo3 hyperparameter files")
    parser.add_argument("--out", type=Path, default=ZOO_DIR)
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    paths = []
    for algo in ALGORITHMS:
        for variant in ZOO_VARIANTS:
            path = args.out / f"{algo}_{variant}.yml"
            path.write_text(render(algo, variant))
            paths.append(path)
    print(f"wrote {len(paths)} files in {args.out}")
    return paths


if __name__ == "__main__":
    main()
