"""The training environment of a learned ILC law: one step is one trial of an experiment.

:class:`ILCLawEnv` runs ``BRHL/Experiment-v0`` (:class:`brhl_gym.envs.experiment.BRHLExperimentEnv`: K
trials on one plant and one gait drawn per experiment from a training distribution) with an
:class:`~brhl_baselines.ilc_law.AdaptiveILC` acting inside every trial. The agent acts once per trial:
its action sets the law that learns the next trial's input from the trial just ended.

- ``reset(seed=s)`` draws the experiment (``options={"task": task}`` runs a given one), runs trial 1 with
  the law's initial input (f_1 = 0 and the tuned feedback) and returns its summary
  (:data:`~brhl_baselines.ilc_law.SUMMARY_NAMES`).
- ``step(action)`` learns f_{k+1} with the law ``action`` sets, runs trial k + 1, and returns its summary
  and the reward -ln(E_{k+1} / 1 deg) (:func:`~brhl_baselines.ilc_law.log_error_reward`; E the bionic
  knee's E_RMS, a blown-up trial's last error held to its end, as the board scores it). The return over an
  experiment is -sum_{k=2..K} ln E_k: trial 1 is the same for every law.
- The episode terminates after trial K (K - 1 steps); a trial that blows up is scored as held and the
  experiment goes on, so ending early never pays.

Info: ``trial_rms_deg`` (E_k, deg), ``trial_index`` (k) and, at reset, ``task``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np

from brhl_baselines.ilc_config import ILCConfig
from brhl_baselines.ilc_law import ACTION_NAMES, SUMMARY_HIGH, SUMMARY_LOW, TRIALS, AdaptiveILC, log_error_reward
from brhl_gym.envs.experiment import BRHLExperimentEnv
from brhl_gym.errors import TrialOverError, expect
from brhl_gym.experiment_distribution import TRAINING_DISTRIBUTION, ExperimentDistribution


class ILCLawEnv(gym.Env):
    """K trials of one experiment, one step per trial; the action sets the ILC law (module docstring).

    Args:
        trials: K, trials per experiment (at least 2).
        distribution: where experiments are drawn from.
        config: the law's base configuration (default: the tuned open-closed preset).
        period: trial length (s), as ``BRHL/Track-v0``.
    """

    metadata = {"render_modes": []}

    def __init__(self, trials: int = TRIALS, distribution: ExperimentDistribution = TRAINING_DISTRIBUTION,
                 config: ILCConfig | None = None, period: float = 0.8) -> None:
        expect(isinstance(trials, int) and not isinstance(trials, bool) and trials >= 2, "trials", trials,
               "an integer >= 2 (trials per experiment, K)")
        self.trials, self.config = trials, config
        self.experiment = BRHLExperimentEnv(trials=trials, distribution=distribution, leads=(0,), period=period)
        self.observation_space = gym.spaces.Box(SUMMARY_LOW, SUMMARY_HIGH, dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (len(ACTION_NAMES),), dtype=np.float32)
        self.law: AdaptiveILC | None = None
        """The law of the experiment under way."""
        self._obs: np.ndarray | None = None
        self._k = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Draw an experiment, run its first trial; the first trial's summary and info."""
        super().reset(seed=seed)
        # the experiment's generator follows this env's: reset(seed=s) draws the same experiment every time
        obs, info = self.experiment.reset(seed=None if seed is None else int(self.np_random.integers(2**31)),
                                          options=options)
        self.law = AdaptiveILC.for_env(self.experiment.track, config=self.config, trials=self.trials)
        self.law.forget()
        self._obs, self._k = obs, 0
        summary, rms = self._trial()
        return summary, {"trial_index": 1, "trial_rms_deg": rms, "task": info["task"]}

    def step(self, action):
        """Learn with the law ``action`` sets, run the next trial; its summary, -ln E, terminated at trial K."""
        if self.law is None or self._k >= self.trials:
            raise TrialOverError(f"the experiment's {self.trials} trials are done (or it never started); "
                                 "call reset()")
        self.law.learn(action)
        summary, rms = self._trial()
        return summary, log_error_reward(rms), self._k == self.trials, False, {"trial_index": self._k,
                                                                                "trial_rms_deg": rms}

    def _trial(self) -> tuple[np.ndarray, float]:
        """Run one trial with the law; its summary and E_RMS (deg, held)."""
        law, experiment, obs = self.law, self.experiment, self._obs
        law.begin_trial()
        while True:
            action, _ = law.predict(obs)
            obs, _, _, _, info = experiment.step(action)
            if "trial" in info:
                break
        self._obs, self._k = obs, self._k + 1
        return law.observe(info["trial"]), float(info["trial_rms_deg"])

    def close(self):
        """Close the experiment's environment."""
        self.experiment.close()


__all__ = ["ILCLawEnv"]
