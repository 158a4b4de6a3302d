"""Reinforcement-learning baselines: stable-baselines3 PPO, SAC and TD3 on ``BRHL/Track-v0`` (and ``Walk-v0``).

Six variants per algorithm, with the same reward:

- ``torque``: the agent's action is the bionic leg's normalized torque;
- ``residual``: the action, scaled by :data:`RESIDUAL_SCALE`, is added to the PD baseline's;
- ``memory``: the torque, as in ``torque``, and the agent also sees the previous trial through
  :class:`brhl_gym.wrappers.PreviousTrial`, the information of an ILC law;
- ``residual_memory``: the residual action with the memory variant's observation;
- ``increment``: the memory variant's observation; the applied action is the PD baseline's plus a
  feedforward that the agent changes from trial to trial: u_k[n] = a_PD(e_k[n]) + v_k[n] with
  v_k[n] = v_{k-1}[n] + s r_k[n] (s = :data:`INCREMENT_SCALE`, v_0 = 0). That is the structure of the
  open-closed law of the paper's Eq. 2: PD is the current-cycle term, and the agent's r_k takes the place
  of the learning term G' e_{k-1}[n + m].
- ``learned_gain``: as ``increment``, but the agent sets the learning gain, not the change:
  v_k[n] = v_{k-1}[n] + diag(r_k[n] G0) e_{k-1}[n + m], with r_k in [-1, 1] per joint,
  G0 = :data:`GAIN_SCALE_NM_PER_RAD` and m = 3 (the second lead of :data:`MEMORY_LEADS`). Where the last
  trial tracked, the feedforward stays: zero error is a fixed point whatever the agent outputs, as in
  the P-type law (``increment`` has no such fixed point).

The variants that see the previous trial train across experiments of :data:`MEMORY_ITERATIONS`
iterations with randomized plants and noise, so that what they can learn is how to improve from trial
to trial. Hyperparameters come from ``rl_hyperparameters.yaml``; a trained model becomes a controller of
the common contract through :class:`RLController`; :class:`AgentAction` maps the agent's action to the
applied one, in training and in evaluation alike. Needs the ``[rl]`` extra.
"""

from __future__ import annotations

import math
import pickle
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from brhl_baselines.feedback import PDController
from brhl_baselines.numpy_policy import NumpyPolicy
from brhl_gym.errors import ArgumentError
from brhl_gym.noise import InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise
from brhl_gym.wrappers import (
    ExperimentCycle,
    PreviousTrial,
    TrialMemory,
    bionic_error,
    float_list,
    memory_observation_space,
)

ALGORITHMS = ("ppo", "sac", "td3")
VARIANTS = ("torque", "residual", "memory", "residual_memory", "increment", "learned_gain")
RESIDUAL_SCALE = 0.3
"""The residual variant's action is this fraction of the torque limits, added to the PD action."""
INCREMENT_SCALE = 0.1
"""The increment variant's action, times this fraction of the torque limits, is the change of its
feedforward at a step from one trial to the next."""
MEMORY_LEADS = (0, 3)
"""Leads j of the memory variant's :class:`~brhl_gym.wrappers.PreviousTrial` (j = 3: the tuned ILC's lead m)."""
GAIN_SCALE_NM_PER_RAD = (600.0, 300.0, 60.0)
"""G0 of the learned_gain variant (hip, knee, ankle; N m/rad): the PD base gains, twice the tuned ILC's G'."""
FEEDFORWARD_VARIANTS = ("increment", "learned_gain")
MEMORY_ITERATIONS = 30
"""Iterations per training experiment of the memory variant (the leaderboard's K)."""
TRAINING_ENVS = {"track": "BRHL/Track-v0", "walk": "BRHL/Walk-v0"}
"""The environments an agent trains on, by short name (``train_rl --env``)."""
MEMORY_TRAINING_DISTURBANCES = (TorqueNoise(5.0), SensorNoise(math.radians(0.5)), InitialStateError(math.radians(2.0)),
                                ParameterMismatch(0.10, 0.03))
"""What the memory variant trains under: the levels of the benchmark's ``combined`` scenario (a new plant
per experiment, new noise per iteration)."""
MEMORY_TRAINING_SEED = 10_000
"""Training experiments of seed s use env seeds 10 000 + 1000 s, ... (apart from the benchmark's seeds)."""
TUNING_CONDITIONS = {
    "nominal": (),
    "white_noise": (TorqueNoise(5.0),),
    "mismatch": (ParameterMismatch(0.10, 0.03),),
    "combined": MEMORY_TRAINING_DISTURBANCES,
}
"""The conditions an RL checkpoint may be chosen on, by the benchmark scenario whose levels they are. Only
scenarios that already chose something are here; the held-out tasks never are."""
WALK_TUNING_CONDITIONS = ("nominal", "white_noise")
"""The conditions of :data:`TUNING_CONDITIONS` that may choose on ``BRHL/Walk-v0``: those whose walking
scenarios (``walk_nominal``, ``walk_white_noise``) tuned the walking ILC presets."""
TUNING_SEEDS = (1000, 1001, 1002)
"""Seeds to choose on (the ILC presets were tuned on these); never the leaderboard's."""
LEADERBOARD_SEEDS = tuple(range(20))
"""The seeds the leaderboard reports: no checkpoint may be chosen on them."""
HYPERPARAMETERS = Path(__file__).with_name("rl_hyperparameters.yaml")
MODELS = Path(__file__).with_name("models")
"""Where the shipped models live (``<algo>_<variant>.zip``, with a ``.json`` record beside each)."""


def check_choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    """ArgumentError naming ``name`` unless ``value`` is one of ``allowed``."""
    if value not in allowed:
        raise ArgumentError(f"{name} must be one of {list(allowed)}; got {value!r}")


def algorithm_class(algo: str):
    """The stable-baselines3 class of ``algo``."""
    check_choice("algo", algo, ALGORITHMS)
    import stable_baselines3 as sb3

    return {"ppo": sb3.PPO, "sac": sb3.SAC, "td3": sb3.TD3}[algo]


def hyperparameters(algo: str, variant: str, path: Path = HYPERPARAMETERS, preset: str | None = None
                    ) -> dict[str, Any]:
    """The settings of ``algo`` / ``variant`` from the YAML table (plain values, not evaluated).

    Without ``preset``, the table's entry for ``algo`` / ``variant`` (the shipped models'); with it, the
    entry ``presets.<preset>.<algo>`` of the same file, which is the same for every variant.
    """
    import yaml

    check_choice("algo", algo, ALGORITHMS)
    check_choice("variant", variant, VARIANTS)
    table = yaml.safe_load(Path(path).read_text())
    if preset is None:
        return dict(table[algo][variant])
    presets = table.get("presets", {})
    check_choice("preset", preset, tuple(presets))
    check_choice(f"algo of preset {preset!r}", algo, tuple(presets[preset]))
    return dict(presets[preset][algo])


class ResidualPD:
    """PD action plus a scaled residual: a = clip(a_PD(obs) + RESIDUAL_SCALE * r, -1, 1)."""

    def __init__(self, torque_limits) -> None:
        self.pd = PDController(torque_limits)

    def __call__(self, observation: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """The combined normalized action.

        In plain floats, the same float64 operations as on arrays: this runs every control step.
        """
        base = self.pd.act_list(float_list(observation))
        residual = float_list(residual)
        combined = [min(max(b + RESIDUAL_SCALE * r, -1.0), 1.0) for b, r in zip(base, residual, strict=True)]
        return np.array(combined, dtype=np.float32)



class AgentAction:
    """The applied (normalized) action of ``variant`` from the agent's action ``r``, all in [-1, 1].

    - ``torque``, ``memory``: r itself;
    - ``residual``, ``residual_memory``: clip(a_PD(obs) + RESIDUAL_SCALE r) (:class:`ResidualPD`);
    - ``increment``: clip(a_PD(obs) + v_k[n]), where the feedforward v_k[n] = clip(v_{k-1}[n] +
      INCREMENT_SCALE clip(r)) is kept here from trial to trial (v = 0 in an experiment's first iteration;
      steps a trial did not reach keep v_{k-1}). :meth:`forget` starts an experiment, :meth:`end_trial`
      a trial after the first.
    - ``learned_gain``: the same, with the change clip(r) G0 e_{k-1}[n + m] / torque limits, e_{k-1} read
      from the previous trial's :class:`~brhl_gym.wrappers.TrialMemory` (``memory``).
    """

    def __init__(self, variant: str, torque_limits=None, n_steps: int = 160) -> None:
        check_choice("variant", variant, VARIANTS)
        self.variant = variant
        if is_residual(variant) or variant in FEEDFORWARD_VARIANTS:
            if torque_limits is None:
                raise ArgumentError(f"torque_limits must be given for variant={variant!r}")
            self.residual = ResidualPD(torque_limits)
            self.gain = np.asarray(GAIN_SCALE_NM_PER_RAD) / np.asarray(torque_limits, dtype=float)[:3]
            self._gain = self.gain.tolist()
        self.n_steps = n_steps
        self.forget()

    def forget(self) -> None:
        """A new experiment: no feedforward."""
        self.feedforward = np.zeros((self.n_steps, 3))
        self._next = self.feedforward.copy()
        self.step = 0

    def end_trial(self) -> None:
        """The trial's feedforward becomes the one the next trial changes."""
        self.feedforward = self._next.copy()
        self.step = 0

    def __call__(self, observation: np.ndarray, action: np.ndarray, memory: TrialMemory | None = None) -> np.ndarray:
        """The action to apply at the current step (float32)."""
        if is_residual(self.variant):
            return self.residual(observation, action)
        if self.variant in FEEDFORWARD_VARIANTS:
            # plain floats, the same float64 operations (and NaN propagation) as numpy's clip on arrays
            n = min(self.step, self.n_steps - 1)
            r = [min(max(x, -1.0), 1.0) for x in float_list(action)[:3]]
            if self.variant == "increment":
                change = [INCREMENT_SCALE * x for x in r]
            else:
                error = memory.previous_error(MEMORY_LEADS[1]).tolist()
                change = [x * g * e for x, g, e in zip(r, self._gain, error, strict=True)]
            following = [min(max(f + c, -1.0), 1.0) for f, c in zip(self.feedforward[n].tolist(), change, strict=True)]
            self._next[n] = following
            self.step += 1
            base = self.residual.pd.act_list(float_list(observation))
            return np.array([min(max(b + v, -1.0), 1.0) for b, v in zip(base, following, strict=True)],
                            dtype=np.float32)
        return np.asarray(action, dtype=np.float32)


class AgentActionWrapper(gym.Wrapper):
    """Training wrapper of the variants whose action is not the torque: applies :class:`AgentAction`.

    For the increment variant, a reset in an experiment's first iteration (``info["iteration"] == 1``)
    forgets the feedforward; any other reset keeps the last trial's.
    """

    def __init__(self, env: gym.Env, variant: str = "residual") -> None:
        super().__init__(env)
        raw = env.unwrapped
        self.compose = AgentAction(variant, raw.params.bionic.torque_limits, raw.n_steps)
        self.memory = env.get_wrapper_attr("memory") if uses_memory(variant) else None
        self._obs: np.ndarray | None = None

    def reset(self, **kwargs):
        """Reset and remember the observation the next action is computed from."""
        self._obs, info = self.env.reset(**kwargs)
        if info.get("iteration", 1) == 1:
            self.compose.forget()
        else:
            self.compose.end_trial()
        return self._obs, info

    def step(self, action):
        """Step with the applied action of the variant."""
        obs, reward, terminated, truncated, info = self.env.step(self.compose(self._obs, action, self.memory))
        self._obs = obs
        return obs, reward, terminated, truncated, info


ResidualActionWrapper = AgentActionWrapper
"""The residual variant's training wrapper (its rl-zoo3 ``env_wrapper`` name)."""


def uses_memory(variant: str) -> bool:
    """Whether the agent of ``variant`` sees the previous trial (every variant but ``torque`` and ``residual``)."""
    return variant in ("memory", "residual_memory", *FEEDFORWARD_VARIANTS)


def is_residual(variant: str) -> bool:
    """Whether the action of ``variant`` corrects the PD controller (``residual``, ``residual_memory``)."""
    return variant.startswith("residual")


class EarlyEndPenalty(gym.Wrapper):
    """A blow-up must not pay: at a termination, the worst per-step reward for each step the trial had left.

    Every reward of ``BRHL/Track-v0`` is negative, so a trial that blows up early collects fewer of them
    than one that finishes. This wrapper adds, at the terminating step n of a trial of N steps,

        penalty = r_worst (N - n),

    r_worst being ``worst_reward`` if given, else the lowest finite reward this wrapper has seen so far,
    the terminating step's included (0 before any). With r_worst a lower bound of the per-step reward,
    the terminated trial's return is at most that of the same n steps followed by any N - n more: ending
    early never beats finishing. A non-finite reward at the terminating step is replaced by r_worst. A
    truncation (the trial's end) is left alone: SB3 bootstraps it as a time limit. ``info`` gets
    ``reward_early_end`` (the penalty) at a termination.

    Args:
        env: the training environment (one trial per episode).
        worst_reward: a lower bound of the per-step reward, or None to use the lowest one seen.
    """

    def __init__(self, env: gym.Env, worst_reward: float | None = None) -> None:
        super().__init__(env)
        if worst_reward is not None and not (isinstance(worst_reward, int | float) and math.isfinite(worst_reward)):
            raise ArgumentError(f"worst_reward must be a finite number or None; got {worst_reward!r}")
        self.worst_reward = worst_reward
        self.lowest_seen = 0.0
        self.n_steps = env.unwrapped.n_steps
        self._n = 0

    def reset(self, **kwargs):
        """Reset, counting the trial's steps from zero."""
        self._n = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        """Step; at a termination, add the penalty for the steps left."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self._n += 1
        if math.isfinite(reward):
            self.lowest_seen = min(self.lowest_seen, float(reward))
        if terminated:
            worst = self.lowest_seen if self.worst_reward is None else float(self.worst_reward)
            penalty = worst * max(self.n_steps - self._n, 0)
            reward = (reward if math.isfinite(reward) else worst) + penalty
            info["reward_early_end"] = penalty
        return obs, reward, terminated, truncated, info


def make_training_env(variant: str, *, env: str = "track", early_end_penalty: float | str | None = None,
                       domain_randomization: str | None = None, **env_kwargs) -> gym.Env:
    """The environment ``env`` (a key of :data:`TRAINING_ENVS`, default Track-v0) as the agent of ``variant`` sees it.

    The memory variants train under :data:`MEMORY_TRAINING_DISTURBANCES` unless ``disturbances`` is
    given, in experiments of :data:`MEMORY_ITERATIONS` iterations. ``domain_randomization``, the name of a
    tuning condition (:data:`TUNING_CONDITIONS`), trains any variant under that condition's disturbances,
    in experiments of :data:`MEMORY_ITERATIONS` iterations too, so that a plant mismatch is drawn anew
    every experiment. ``early_end_penalty``, a number (the lower bound r_worst) or ``"observed"`` (the
    lowest reward seen), adds :class:`EarlyEndPenalty` outermost; None (the default) leaves terminations
    unpenalized, as the shipped models trained.
    """
    check_choice("variant", variant, VARIANTS)
    check_choice("env", env, tuple(TRAINING_ENVS))
    if domain_randomization is not None:
        check_choice("domain_randomization", domain_randomization, tuple(TUNING_CONDITIONS))
        env_kwargs.setdefault("disturbances", TUNING_CONDITIONS[domain_randomization])
    elif uses_memory(variant):
        env_kwargs.setdefault("disturbances", MEMORY_TRAINING_DISTURBANCES)
    wrapped = gym.make(TRAINING_ENVS[env], **env_kwargs)
    if uses_memory(variant):
        wrapped = PreviousTrial(ExperimentCycle(wrapped, MEMORY_ITERATIONS), MEMORY_LEADS)
    elif domain_randomization is not None:
        wrapped = ExperimentCycle(wrapped, MEMORY_ITERATIONS)
    if variant not in ("torque", "memory"):
        wrapped = AgentActionWrapper(wrapped, variant)
    if early_end_penalty is None:
        return wrapped
    if early_end_penalty == "observed":
        return EarlyEndPenalty(wrapped)
    if isinstance(early_end_penalty, str):
        raise ArgumentError(f"early_end_penalty must be a number, 'observed' or None; got {early_end_penalty!r}")
    return EarlyEndPenalty(wrapped, early_end_penalty)


class NormalizedPolicy:
    """A model trained on ``VecNormalize``d observations, acting on raw ones (SB3's ``predict`` contract).

    Args:
        model: the SB3 model.
        normalizer: the ``VecNormalize`` (or the object unpickled from its file) whose ``normalize_obs``
            the observation goes through; its statistics are not updated here.
    """

    def __init__(self, model, normalizer) -> None:
        self.model, self.normalizer = model, normalizer

    @classmethod
    def load(cls, model, path: str | Path) -> NormalizedPolicy:
        """``model`` with the statistics that ``VecNormalize.save`` wrote to ``path`` (frozen)."""
        with Path(path).open("rb") as f:
            normalizer = pickle.load(f)  # what VecNormalize.load reads; a file this project wrote
        normalizer.training = False
        return cls(model, normalizer)

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The model's action on the normalized observation."""
        return self.model.predict(self.normalizer.normalize_obs(observation), state=state,
                                  episode_start=episode_start, deterministic=deterministic)


def normalizer_path(model_path: str | Path) -> Path:
    """Where the ``VecNormalize`` statistics of a model are saved: ``<stem>_vecnormalize.pkl`` beside its zip."""
    path = Path(model_path)
    return path.with_name(f"{path.stem}_vecnormalize.pkl")


class RLController:
    """A stable-baselines3 model as a controller of the common contract (deterministic actions).

    Args:
        model: a trained SB3 model.
        variant: one of :data:`VARIANTS`.
        torque_limits: the bionic leg's torque limits (N m), needed by the residual variant.
        n_steps: steps per trial, for the memory variant's record of the previous trial.

    A memory variant keeps the previous trial itself (a :class:`~brhl_gym.wrappers.TrialMemory`, as
    :class:`~brhl_gym.wrappers.PreviousTrial` does in training), so it runs on the plain environment and
    learns across the iterations of the evaluator: ``forget`` / ``end_trial`` as the ILC controllers.
    """

    def __init__(self, model, variant: str, torque_limits=None, n_steps: int = 160) -> None:
        check_choice("variant", variant, VARIANTS)
        self.model, self.variant = model, variant
        self.compose = AgentAction(variant, torque_limits, n_steps)
        self.memory = TrialMemory(n_steps, MEMORY_LEADS) if uses_memory(variant) else None
        self._space: gym.spaces.Box | None = None

    @classmethod
    def load(cls, path: str | Path, variant: str, env: gym.Env | None = None) -> RLController:
        """Load a saved model, from its numpy export where there is one (needs no torch).

        The export is the ``.npz`` beside the ``.zip`` (with the observation statistics, if the model was
        trained on normalized observations); without it, the SB3 ``.zip`` itself is loaded (the algorithm
        read from the file name's prefix), behind :class:`NormalizedPolicy` where :func:`normalizer_path`
        holds statistics.
        """
        path = Path(path)
        if path.with_suffix(".npz").is_file():
            model = NumpyPolicy(path.with_suffix(".npz"))
        else:
            model = algorithm_class(path.stem.split("_")[0]).load(path, device="cpu")
            if normalizer_path(path).is_file():
                model = NormalizedPolicy.load(model, normalizer_path(path))
        limits = env.unwrapped.params.bionic.torque_limits if env is not None else None
        return cls(model, variant, limits, env.unwrapped.n_steps if env is not None else 160)

    def seed_noise(self, seed: int | None) -> None:
        """Seed the sampled actions (``deterministic=False``) of a model with a generator of its own (an export)."""
        seed_noise = getattr(self.model, "seed_noise", None)
        if seed_noise is not None:
            seed_noise(seed)

    def forget(self) -> None:
        """A new experiment: a memory variant forgets the previous trial (the increment variant its feedforward)."""
        self.compose.forget()
        if self.memory is not None:
            self.memory.forget()

    def end_trial(self, trial: dict) -> None:
        """A memory variant completes the trial's errors (the one after the last step) and keeps it."""
        self.compose.end_trial()
        if self.memory is not None:
            n = trial["steps"]
            self.memory.record_error(trial["reference"][-1] - trial["q_measured"][-1, 3:], step=n)
            self.memory.finish()

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: np.ndarray | None = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        """The model's action as :class:`AgentAction` applies it; the memory variants show it the previous trial.

        A memory variant records the error and the applied action as :class:`PreviousTrial` does.
        """
        shown = observation
        if self.memory is not None:
            if self._space is None:
                low = np.full(len(observation), -np.inf, dtype=np.float32)
                self._space = memory_observation_space(gym.spaces.Box(low, -low), MEMORY_LEADS)
            self.memory.record_error(bionic_error(observation))
            shown = self.memory.observe(observation, self._space)
        action, state = self.model.predict(shown, state=state, episode_start=episode_start,
                                           deterministic=deterministic)
        action = self.compose(observation, action, self.memory)
        if self.memory is not None:
            self.memory.record_action(action)
        return action, state
