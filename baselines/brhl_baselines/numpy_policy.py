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
``MlpPolicy`` layers (``Linear``, ``Tanh``, ``ReLU``, and the ``Hardtanh`` that clips SAC's mean under
gSDE) are supported; anything else is refused.

A model trained on a ``VecNormalize`` environment acts on normalized observations. Its export carries the
statistics (``obs_mean``, ``obs_var``, ``obs_epsilon``, ``clip_obs``), and :class:`NumpyPolicy` first
applies what ``VecNormalize.normalize_obs`` does, in float64 and then rounded to float32:

    obs' = clip((obs - mean) / sqrt(var + epsilon), -clip_obs, clip_obs)

An export without them (every model trained before this option) acts on the raw observation as before.

A PPO export also carries the Gaussian's state-independent ``log_std`` (SB3's ``policy.log_std``, without
gSDE), so that :meth:`NumpyPolicy.predict` can sample as the policy acted in training
(``deterministic=False``): ``clip(mean + exp(log_std) * z, low, high)``, z standard normal from the policy's
own generator (:meth:`NumpyPolicy.seed_noise`). The samples follow SB3's distribution, not its torch random
stream. SAC's state-dependent and TD3's external noise are not exported: they act deterministically only.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from brhl_gym.errors import ArgumentError

ACTIVATIONS = {"Tanh": np.tanh, "ReLU": lambda x: np.maximum(x, 0.0)}
"""The activations an exported policy may hold, by their torch class name."""
CLIPS = ("Hardtanh",)
"""Layers that clip to bounds stored beside them (``lo<i>``, ``hi<i>``): SAC's ``clip_mean`` under gSDE."""
NORMALIZATION = ("obs_mean", "obs_var", "obs_epsilon", "clip_obs")
"""The arrays of an export trained on normalized observations (``VecNormalize``'s statistics)."""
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
        elif name in CLIPS:
            out.append((name, float(layer.min_val), float(layer.max_val)))
        else:
            raise ArgumentError(f"cannot export a {name} layer: only Linear, {', '.join(ACTIVATIONS)} are supported")
    return out


def normalization_arrays(normalizer) -> dict[str, np.ndarray]:
    """The observation statistics of a ``VecNormalize`` (none if it does not normalize observations)."""
    if normalizer is None or not normalizer.norm_obs:
        return {}
    rms = normalizer.obs_rms
    if isinstance(rms, dict):
        raise ArgumentError("only flat Box observations can be exported; got a dict of observation statistics")
    return {"obs_mean": np.asarray(rms.mean, dtype=np.float64), "obs_var": np.asarray(rms.var, dtype=np.float64),
            "obs_epsilon": np.array(float(normalizer.epsilon)), "clip_obs": np.array(float(normalizer.clip_obs))}


def export(model, path: str | Path, normalizer=None) -> Path:
    """Write ``model``'s (PPO, SAC or TD3, MlpPolicy) deterministic actor to ``path`` (``.npz``); returns it.

    Args:
        model: the SB3 model.
        path: the ``.npz`` to write.
        normalizer: the ``VecNormalize`` whose observation statistics the policy acts on; by default the
            model's own (``model.get_vec_normalize_env()``), none for a model trained without one.
    """
    from stable_baselines3 import PPO, SAC, TD3

    policy = model.policy
    noise = {}
    if isinstance(model, PPO):
        layers, squash, algo = _layers(policy.mlp_extractor.policy_net) + _layers(policy.action_net), "clip", "ppo"
        if not policy.use_sde:
            noise = {"log_std": policy.log_std.detach().cpu().numpy().astype(np.float64)}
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
        elif layer[0] in CLIPS:
            arrays[f"lo{i}"], arrays[f"hi{i}"] = np.array(layer[1]), np.array(layer[2])
    arrays |= noise | normalization_arrays(normalizer if normalizer is not None else model.get_vec_normalize_env())
    path = Path(path)
    np.savez(path, **arrays)
    return path


class NumpyPolicy:
    """An exported policy with SB3's ``predict`` (no recurrent state; sampled actions where the export has a Gaussian).

    Args:
        path: the ``.npz`` written by :func:`export`.

    Attributes:
        normalization: (mean, var, epsilon, clip_obs) of the observations the policy was trained on, or
            None: it acts on the raw observation.
        log_std: the Gaussian's log standard deviation per action (PPO), or None: deterministic only.
    """

    def __init__(self, path: str | Path) -> None:
        with np.load(Path(path), allow_pickle=False) as data:
            kinds = [str(k) for k in data["kinds"]]
            if any(k != "linear" and k not in ACTIVATIONS and k not in CLIPS for k in kinds):
                raise ArgumentError(f"{path} is not a policy exported by brhl_baselines.numpy_policy.export")
            self.layers = [(k, data[f"w{i}"], data[f"b{i}"]) if k == "linear"
                           else (k, float(data[f"lo{i}"]), float(data[f"hi{i}"])) if k in CLIPS else (k,)
                           for i, k in enumerate(kinds)]
            self.low, self.high = data["low"], data["high"]
            self.squash, self.algo = str(data["squash"]), str(data["algo"])
            self.obs_dim = int(data["obs_dim"])
            stats = [data[k] for k in NORMALIZATION if k in data]
            self.log_std = np.array(data["log_std"], dtype=np.float64) if "log_std" in data else None
        if self.squash not in SQUASH:
            raise ArgumentError(f"{path} is not a policy exported by brhl_baselines.numpy_policy.export")
        if stats and len(stats) != len(NORMALIZATION):
            raise ArgumentError(f"{path} must hold all of {list(NORMALIZATION)} or none; got {len(stats)} of them")
        self.normalization = (stats[0], stats[1], float(stats[2]), float(stats[3])) if stats else None
        # per layer, what predict applies: (W^T, b) of a linear layer (a view: the same product as W.T), or the
        # activation's function
        self._ops = [(layer[1].T, layer[2]) if layer[0] == "linear"
                     else _clip(layer[1], layer[2]) if layer[0] in CLIPS else ACTIVATIONS[layer[0]]
                     for layer in self.layers]
        self._rng = np.random.default_rng()

    def seed_noise(self, seed: int | None) -> None:
        """Seed the generator of sampled actions (``deterministic=False``); None: fresh entropy."""
        self._rng = np.random.default_rng(seed)

    def normalize(self, observation: np.ndarray) -> np.ndarray:
        """The observation as the policy sees it: ``VecNormalize.normalize_obs`` with the exported statistics."""
        x = np.asarray(observation)
        if self.normalization is None:
            return x
        mean, var, epsilon, clip_obs = self.normalization
        return np.clip((x - mean) / np.sqrt(var + epsilon), -clip_obs, clip_obs).astype(np.float32)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The action for one observation (or a batch), and no state: the mean, or a sample of the Gaussian."""
        if not deterministic and self.log_std is None:
            raise ArgumentError(f"deterministic must be True: this {self.algo} export has no Gaussian to sample "
                                "(only PPO exports carry log_std)")
        x = np.asarray(observation, dtype=np.float64)
        if x.shape[-1] != self.obs_dim:
            raise ArgumentError(f"observation must have {self.obs_dim} values; got shape {x.shape}")
        if self.normalization is not None:
            x = self.normalize(observation).astype(np.float64)
        for op in self._ops:
            x = x @ op[0] + op[1] if type(op) is tuple else op(x)
        if not deterministic:
            x = x + np.exp(self.log_std) * self._rng.standard_normal(x.shape)
        if self.squash == "tanh_unscale":
            x = np.tanh(x)
        if self.squash == "clip":
            x = x.clip(self.low, self.high)
        else:
            x = self.low + 0.5 * (x + 1.0) * (self.high - self.low)
        return x.astype(np.float32), None


def _clip(low: float, high: float):
    """A ``Hardtanh(low, high)`` layer."""
    return lambda x: x.clip(low, high)


__all__ = ["NumpyPolicy", "export"]
