"""A trained stable-baselines3 policy's deterministic action in numpy, so that the benchmark needs no torch.

:func:`export` writes the actor's layers (weights, biases, activations) and its action bounds to an
``.npz`` file beside the model's ``.zip``; :class:`NumpyPolicy` loads that file and computes
``predict(obs, deterministic=True)`` as SB3 does, to float rounding (``tests/test_numpy_policy.py``):

| algorithm | SB3's deterministic action |
|-----------|----------------------------|
| PPO | ``clip(action_net(policy_net(obs)), low, high)`` (the Gaussian's mean) |
| SAC | ``unscale(tanh(mu(latent_pi(obs))))`` (the squashed Gaussian's mode) |
| TD3 | ``unscale(mu(obs))`` (``mu`` ends with ``tanh``) |

with ``unscale(a) = low + (a + 1) (high - low) / 2``. Only flat ``Box`` observations and the
``MlpPolicy`` layers (``Linear``, ``Tanh``, ``ReLU``) are supported; anything else is refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from brhl_gym.errors import ArgumentError

ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0)}
"""The activations an exported policy may hold, by their torch class name."""
SQUASH = ("clip", "tanh_unscale", "unscale")
"""How the last layer's output becomes the action: PPO's clip, SAC's tanh then unscale, TD3's unscale."""


def _layers(module) -> list[tuple]:
    """The torch modules of ``module`` (a ``Sequential`` or one layer) as ("linear", W, b) / (activation,)."""
    import torch.nn as nn

    children = list(module) if isinstance(module, nn.Sequential) else [module]
    out = []
    for layer in children:
        name = type(layer).__name__
        if isinstance(layer, nn.Linear):
            out.append(("linear", layer.weight.detach().cpu().numpy().astype(np.float64),
                        layer.bias.detach().cpu().numpy().astype(np.float64)))
        elif name in ACTIVATIONS:
            out.append((name,))
        else:
            raise ArgumentError(f"cannot export a {name} layer: only Linear, {', '.join(ACTIVATIONS)} are supported")
    return out


def export(model, path: str | Path) -> Path:
    """Write ``model``'s (PPO, SAC or TD3, MlpPolicy) deterministic actor to ``path`` (``.npz``); returns it."""
    from stable_baselines3 import PPO, SAC, TD3

    policy = model.policy
    if isinstance(model, PPO):
        layers, squash, algo = _layers(policy.mlp_extractor.policy_net) + _layers(policy.action_net), "clip", "ppo"
    elif isinstance(model, SAC):
        layers, squash, algo = _layers(policy.actor.latent_pi) + _layers(policy.actor.mu), "tanh_unscale", "sac"
    elif isinstance(model, TD3):
        layers, squash, algo = _layers(policy.actor.mu), "unscale", "td3"
    else:
        raise ArgumentError(f"model must be a stable-baselines3 PPO, SAC or TD3; got {type(model).__name__}")
    space = model.action_space
    arrays: dict[str, Any] = {"kinds": np.array([layer[0] for layer in layers]), "low": space.low.astype(np.float64),
                              "high": space.high.astype(np.float64), "squash": np.array(squash),
                              "algo": np.array(algo), "obs_dim": np.array(model.observation_space.shape[0])}
    for i, layer in enumerate(layers):
        if layer[0] == "linear":
            arrays[f"w{i}"], arrays[f"b{i}"] = layer[1], layer[2]
    path = Path(path)
    np.savez(path, **arrays)
    return path


class NumpyPolicy:
    """An exported policy with SB3's ``predict`` (deterministic only; no recurrent state).

    Args:
        path: the ``.npz`` written by :func:`export`.
    """

    def __init__(self, path: str | Path) -> None:
        with np.load(Path(path), allow_pickle=False) as data:
            kinds = [str(k) for k in data["kinds"]]
            self.layers = [(k, data[f"w{i}"], data[f"b{i}"]) if k == "linear" else (k,) for i, k in enumerate(kinds)]
            self.low, self.high = data["low"], data["high"]
            self.squash, self.algo = str(data["squash"]), str(data["algo"])
            self.obs_dim = int(data["obs_dim"])
        if self.squash not in SQUASH or any(k != "linear" and k not in ACTIVATIONS for k in kinds):
            raise ArgumentError(f"{path} is not a policy exported by brhl_baselines.numpy_policy.export")
        # per layer, what predict applies: (W^T, b) of a linear layer (a view: the same product as W.T), or the
        # activation's function
        self._ops = [(layer[1].T, layer[2]) if layer[0] == "linear" else ACTIVATIONS[layer[0]]
                     for layer in self.layers]

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The deterministic action for one observation (or a batch), and no state."""
        if not deterministic:
            raise ArgumentError("deterministic must be True: an exported policy has no exploration noise")
        x = np.asarray(observation, dtype=np.float64)
        if x.shape[-1] != self.obs_dim:
            raise ArgumentError(f"observation must have {self.obs_dim} values; got shape {x.shape}")
        for op in self._ops:
            x = x @ op[0] + op[1] if type(op) is tuple else op(x)
        if self.squash == "tanh_unscale":
            x = np.tanh(x)
        if self.squash == "clip":
            x = x.clip(self.low, self.high)
        else:
            x = self.low + 0.5 * (x + 1.0) * (self.high - self.low)
        return x.astype(np.float32), None


__all__ = ["NumpyPolicy", "export"]
