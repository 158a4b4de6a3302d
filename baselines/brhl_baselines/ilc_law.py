"""A learned ILC law: a policy that sets the learning law's parameters once per trial.

The structure (:class:`AdaptiveILC`) is the tuned open-closed ILC (:mod:`brhl_baselines.ilc`, Eq. 2 with
lead m, PD-type learning and the parallel architecture) with its current-cycle feedback G, Gd and lead
fixed, and after each trial k a law chosen for the next one::

    f_{k+1} = clip( Q_c( lam f_k + W * (S_p G' e_k[n + m] + S_d G'd de_k[n + m]) ), -limits, limits )

- S_p, S_d: per-joint factors on the tuned learning gains G', G'd (:data:`GAIN_FACTOR` ** a, a in [-1, 1]);
- Q_c: the zero-phase Butterworth Q-filter at cutoff c = tuned cutoff x :data:`CUTOFF_FACTOR` ** a;
- lam: leakage, 1 - :data:`MAX_LEAKAGE` x max(0, -a): 1 (none) for a >= 0;
- W: anti-windup by conditional learning: the increment is dropped at the steps and joints where the
  trial's applied input sat at its torque limit and the increment pushes further into it; f stays
  within the limits.

The action a (8,) in [-1, 1] (:data:`ACTION_NAMES`) sets them; a = 0 is the tuned preset's law with
anti-windup. Zero error changes f only through the Q-filter and the leakage (none for a[7] >= 0), and
no setting can wind f up beyond the torque limits.

The policy sees a summary of the trial just ended (:data:`SUMMARY_NAMES`, :meth:`AdaptiveILC.observe`):
per-joint log RMS errors, their change from the trial before, the errors' energy above
:data:`HIGH_BAND_HZ`, the fraction of saturated inputs, k / K and the law it chose last. The training
environment is :class:`brhl_baselines.ilc_law_env.ILCLawEnv`, whose step is one trial.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import butter, filtfilt

from brhl_baselines.contract import Controller
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.ilc_config import ILCConfig
from brhl_baselines.presets import tuned_config
from brhl_gym.errors import expect
from brhl_gym.trial import rms_deg

ACTION_NAMES = ("gain_p_hip", "gain_p_knee", "gain_p_ankle", "gain_d_hip", "gain_d_knee", "gain_d_ankle",
                "q_cutoff", "leakage")
"""What each of the 8 action values sets (each in [-1, 1]; 0 is the tuned preset's value)."""
GAIN_FACTOR = 4.0
"""S = GAIN_FACTOR ** a: the learning gains range from a quarter to four times the tuned ones."""
CUTOFF_FACTOR = 2.0
"""c = tuned cutoff x CUTOFF_FACTOR ** a: 10 to 40 Hz around the tuned 20 Hz."""
MAX_LEAKAGE = 0.05
"""lam = 1 - MAX_LEAKAGE x max(0, -a): at most 5 % of f forgotten per trial."""
HIGH_BAND_HZ = 5.0
"""The summary's high band: the error's energy above this frequency (Hz), as a fraction of all of it."""
SUMMARY_NAMES = ("log_rms_hip", "log_rms_knee", "log_rms_ankle", "log_change_hip", "log_change_knee",
                 "log_change_ankle", "high_band_hip", "high_band_knee", "high_band_ankle", "saturated", "progress",
                 *(f"last_{name}" for name in ACTION_NAMES))
"""The policy's observation (19,): ln(E_j / 1 deg) of the trial just ended per bionic joint (RMS over its
steps, a blown-up trial's last error held), ln(E_j,k / E_j,k-1) (0 after trial 1), the fraction of each
joint's error energy above :data:`HIGH_BAND_HZ`, the fraction of inputs at a torque limit, k / K (at most
1) and the last action (0 before the first)."""
LOG_BOUND = 10.0
"""Bound of the summary's logarithms (a blown-up trial's error may be infinite or NaN)."""
TRIALS = 30
"""K of the summary's k / K: the board's iterations and the training environment's trials per experiment."""
SATURATED = 0.999
"""An input counts as saturated at this fraction of its torque limit or beyond."""

SUMMARY_LOW = np.array([-LOG_BOUND] * 6 + [0.0] * 5 + [-1.0] * len(ACTION_NAMES), dtype=np.float32)
SUMMARY_HIGH = np.array([LOG_BOUND] * 6 + [1.0] * 5 + [1.0] * len(ACTION_NAMES), dtype=np.float32)


class AdaptiveILC(OpenClosedILC):
    """The tuned open-closed ILC whose learning law is set once per trial (module docstring).

    Args:
        config: the base law (the tuned open-closed preset by :meth:`for_env`); its ``q_filter_hz`` is the
            cutoff that action 0 keeps, its ``accumulate_feedback`` must be False (the parallel architecture:
            the leakage acts on the learned input f, not on the feedback).
        torque_limits, control_dt, n_steps: as :class:`~brhl_baselines.ilc.OpenClosedILC`.
        policy: a controller of the contract that maps a summary (:data:`SUMMARY_NAMES`) to an action
            (:data:`ACTION_NAMES`), deterministically; None keeps action 0 (the tuned law with anti-windup).
        trials: K of the summary's k / K.
    """

    def __init__(self, config: ILCConfig, torque_limits, control_dt: float = 0.005, n_steps: int = 160,
                 policy: Controller | None = None, trials: int = TRIALS) -> None:
        expect(not config.accumulate_feedback, "config.accumulate_feedback", config.accumulate_feedback,
               "False (the parallel architecture)")
        expect(config.q_filter_hz is not None, "config.q_filter_hz", config.q_filter_hz, "a cutoff in Hz")
        expect(policy is None or isinstance(policy, Controller), "policy", type(policy).__name__,
               "None or a controller with predict(observation, state, episode_start, deterministic)")
        expect(isinstance(trials, int) and trials >= 1, "trials", trials, "a positive integer")
        expect(config.q_filter_hz * CUTOFF_FACTOR < 0.5 / control_dt, "config.q_filter_hz", config.q_filter_hz,
               f"at most Nyquist / {CUTOFF_FACTOR} ({0.5 / control_dt / CUTOFF_FACTOR} Hz)")
        super().__init__(config, torque_limits, control_dt, n_steps)
        self.policy, self.trials = policy, trials

    @classmethod
    def for_env(cls, env, policy: Controller | None = None, config: ILCConfig | None = None,
                trials: int = TRIALS) -> AdaptiveILC:
        """The law sized for a ``BRHL/Track-v0`` environment, on the tuned open-closed preset by default."""
        raw = env.unwrapped
        return cls(config or tuned_config("open_closed"), raw.params.bionic.torque_limits, raw.control_dt,
                   raw.n_steps, policy, trials)

    def forget(self) -> None:
        """A new experiment: the tuned law's f_1 = 0, no trial seen yet, the last action 0."""
        super().forget()
        self.action = np.zeros(len(ACTION_NAMES))
        self.summary: np.ndarray | None = None
        self._last_rms: np.ndarray | None = None

    def observe(self, trial: dict) -> np.ndarray:
        """The summary (19,) float32 of the trial just ended (``info["trial"]``), from what the controller saw."""
        self._complete_errors(trial)
        e = self._e
        log_rms = _bounded_log(rms_deg(e))
        change = np.zeros(3) if self._last_rms is None else np.clip(log_rms - self._last_rms, -LOG_BOUND, LOG_BOUND)
        self._last_rms = log_rms
        spectrum = np.abs(np.fft.rfft(np.nan_to_num(e - e.mean(axis=0)), axis=0)) ** 2
        frequencies = np.fft.rfftfreq(len(e), self.control_dt)
        total = spectrum.sum(axis=0)
        high = np.divide(spectrum[frequencies > HIGH_BAND_HZ].sum(axis=0), total, out=np.zeros(3), where=total > 0)
        saturated = float(np.mean(np.abs(self._u[:trial["steps"]]) >= SATURATED * self.limits)) \
            if trial["steps"] else 0.0
        progress = min((self.iteration + 1) / self.trials, 1.0)
        self.summary = np.concatenate([log_rms, change, high, [saturated, progress], self.action]).astype(np.float32)
        return self.summary

    def learn(self, action) -> None:
        """Set the law from ``action`` (8,) in [-1, 1] (clipped) and learn f_{k+1} from the trial observed."""
        a = np.clip(np.asarray(action, dtype=float).reshape(-1), -1.0, 1.0)
        expect(a.shape == (len(ACTION_NAMES),) and bool(np.all(np.isfinite(a))), "action", np.shape(action),
               f"{len(ACTION_NAMES)} finite values ({', '.join(ACTION_NAMES)})")
        self.action = a
        increment = self._increment(self._gp * GAIN_FACTOR ** a[0:3], self._gpd * GAIN_FACTOR ** a[3:6])
        # anti-windup: no learning where the input sat at its limit and the increment pushes further into it
        u = self._u
        windup = (np.abs(u) >= SATURATED * self.limits) & (np.sign(increment) == np.sign(u))
        increment[windup] = 0.0
        leakage = 1.0 - MAX_LEAKAGE * max(0.0, -a[7])
        nyquist = 0.5 / self.control_dt
        cutoff = self.config.q_filter_hz * CUTOFF_FACTOR ** a[6]
        f = filtfilt(*butter(self.config.q_filter_order, cutoff / nyquist), leakage * self.feedforward + increment,
                     axis=0, padtype="even")
        self.feedforward = np.clip(f, -self.limits, self.limits)
        self.iteration += 1

    def end_trial(self, trial: dict) -> None:
        """Observe the trial, let the policy choose the next law (action 0 without one), learn f_{k+1}."""
        summary = self.observe(trial)
        if self.policy is None:
            action = np.zeros(len(ACTION_NAMES))
        else:
            action, _ = self.policy.predict(summary, deterministic=True)
        self.learn(action)


def _bounded_log(values: np.ndarray) -> np.ndarray:
    """ln(values) within +-LOG_BOUND; NaN (a blown-up trial) as the upper bound."""
    with np.errstate(divide="ignore", invalid="ignore"):
        out = np.log(np.asarray(values, dtype=float))
    return np.clip(np.nan_to_num(out, nan=LOG_BOUND, posinf=LOG_BOUND, neginf=-LOG_BOUND), -LOG_BOUND, LOG_BOUND)


def log_error_reward(error_deg: float) -> float:
    """The per-trial reward -ln(E_k / 1 deg), E_k bounded to [e^-LOG_BOUND, e^LOG_BOUND] deg (NaN as the upper)."""
    return -float(_bounded_log(np.array([error_deg]))[0])


__all__ = ["ACTION_NAMES", "SUMMARY_NAMES", "TRIALS", "AdaptiveILC", "log_error_reward"]
