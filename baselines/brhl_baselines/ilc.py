"""The paper's P-type open-closed-loop ILC (Eq. 2), its open-loop and closed-loop special cases.

With the robust options ILC practitioners expect. The law, per bionic joint vector, at control step n of iteration k::

    u_k[n] = f_k[n] + G e_k[n] + Gd de_k[n]                       (current cycle: the closed-loop part)
    f_k    = Q( b_{k-1} + G' e_{k-1}[n + m] + G'd de_{k-1}[n + m] )  (previous cycle: the open-loop part)

with e = theta_ref - theta the measured tracking error (rad) and de its rate, b_{k-1} = u_{k-1} (the whole
input applied in the previous trial: ``accumulate_feedback=True``) or f_{k-1} (``False``, the parallel
architecture), m the lead (steps), Q a zero-phase low-pass (``q_filter_hz``) and f clipped to
``saturation`` times the torque limits. With the options off (m = 0, Gd = G'd = 0, no Q, accumulate)
this is exactly the paper's Eq. 2: u_k = u_{k-1} + G e_k + G' e_{k-1}. G = 0 gives open-loop ILC, G' = 0
closed-loop ILC.

Units: G and G' in N m per degree of error (the paper's Gamma = 1 and Gamma' = 25 read in these units),
Gd and G'd in N m s per degree. Each gain is a scalar, three diagonal values (hip, knee, ankle) or a
symmetric positive definite 3 x 3 matrix; a zero gain switches its term off. The gains and options
(:class:`~brhl_baselines.ilc_config.ILCConfig`) and the paper's gains (``PAPER``) are in
:mod:`brhl_baselines.ilc_config`, which imports no environment.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import numpy as np
from scipy.signal import butter, filtfilt

from brhl_baselines.contract import Controller, TrialController
from brhl_baselines.feedback import TRACKING_SLICES, model_feedforward
from brhl_baselines.ilc_config import DEG_PER_RAD, ILCConfig, gain_matrix
from brhl_baselines.lifted import paper_condition
from brhl_gym.envs.track import OBS_INDEX
from brhl_gym.errors import ArgumentError, expect

_Q, _QD, _REF, _REF_D = TRACKING_SLICES


class OpenClosedILC(TrialController):
    """P-type open-closed-loop ILC (the paper's Eq. 2).

    With optional lead, PD learning, Q-filter, feedback architecture and saturation.

    Args:
        config: gains and options.
        torque_limits: the bionic leg's torque limits (N m), which also normalize the action.
        control_dt: control period (s), for the Q-filter.
        n_steps: steps per trial.
        feedthrough: optional 3 x 3 direct feedthrough D (deg per N m) for the paper's convergence
            condition; when given, a configuration that violates it warns.
        initial_feedforward: (n_steps, 3) N m, the first trial's feed-forward when
            ``config.initial_input == "model"`` (:meth:`for_env` computes it).
        initial_policy: a controller of the contract (:mod:`brhl_baselines.contract`, e.g. a trained RL
            policy) that acts alone in the first trial of each experiment, deterministically, in place of
            f_1 + G e_1: its commanded torques are u_1, from which the law learns f_2 as from any trial
            (with ``initial_input="zero"`` only). The policy warm-starts the ILC; from the second trial on
            the law acts alone.
    """

    def __init__(self, config: ILCConfig, torque_limits, control_dt: float = 0.005, n_steps: int = 160,
                 feedthrough: np.ndarray | None = None, initial_feedforward: np.ndarray | None = None,
                 initial_policy: Controller | None = None) -> None:
        self.config = config
        self.limits = np.asarray(torque_limits, dtype=float)
        self._limit_list = self.limits.tolist()
        expect(self.limits.shape == (3,) and bool(np.all(self.limits > 0)), "torque_limits", torque_limits,
               "three positive torques in N m")
        self.n_steps, self.control_dt = n_steps, control_dt
        self._g = gain_matrix("gamma", config.gamma) * DEG_PER_RAD
        self._gd = gain_matrix("gamma_d", config.gamma_d) * DEG_PER_RAD
        self._gp = gain_matrix("gamma_prime", config.gamma_prime) * DEG_PER_RAD
        self._gpd = gain_matrix("gamma_prime_d", config.gamma_prime_d) * DEG_PER_RAD
        diagonal = all(np.array_equal(m, np.diag(np.diag(m))) for m in (self._g, self._gd))
        self._diagonal = (np.diag(self._g).tolist(), np.diag(self._gd).tolist()) if diagonal else None
        """G's and Gd's diagonals where both are diagonal: :meth:`act` then works in plain floats."""
        if config.q_filter_hz is not None:
            nyquist = 0.5 / control_dt
            expect(config.q_filter_hz < nyquist, "q_filter_hz", config.q_filter_hz, f"below Nyquist ({nyquist} Hz)")
            self._q = butter(config.q_filter_order, config.q_filter_hz / nyquist)
        else:
            self._q = None
        if feedthrough is not None:
            rho = paper_condition(gain_matrix("gamma", config.gamma), gain_matrix("gamma_prime", config.gamma_prime),
                                  np.asarray(feedthrough, dtype=float))
            if rho >= 1.0:
                warnings.warn(f"the paper's sufficient condition fails: rho[(I + G D)^-1 (I - G' D)] = {rho:.3f} >= 1",
                              stacklevel=2)
        if config.initial_input == "model":
            expect(initial_feedforward is not None and np.shape(initial_feedforward) == (n_steps, 3),
                   "initial_feedforward", None if initial_feedforward is None else np.shape(initial_feedforward),
                   f"an ({n_steps}, 3) array of torques in N m for initial_input='model' (OpenClosedILC.for_env "
                   "computes it)")
        if initial_policy is not None:
            expect(isinstance(initial_policy, Controller), "initial_policy", type(initial_policy).__name__,
                   "a controller with predict(observation, state, episode_start, deterministic) -> (action, state)")
            expect(config.initial_input == "zero", "initial_input", config.initial_input,
                   "'zero' when an initial_policy runs the first trial")
        self.initial_policy = initial_policy
        self.initial = (np.zeros((n_steps, 3)) if config.initial_input == "zero"
                        else np.asarray(initial_feedforward, dtype=float).copy())
        self.forget()

    @classmethod
    def for_env(cls, env, config: ILCConfig, feedthrough: np.ndarray | None = None,
                initial_policy: Controller | None = None) -> OpenClosedILC:
        """The controller sized for a ``BRHL/Track-v0`` environment (wrapped or not)."""
        raw = env.unwrapped
        initial = model_feedforward(env) if config.initial_input == "model" else None
        return cls(config, raw.params.bionic.torque_limits, raw.control_dt, raw.n_steps, feedthrough, initial,
                   initial_policy)

    def _tell_policy(self, hook: str, *args) -> None:
        """Call the initial policy's ``hook`` (forget, begin_trial, end_trial) where it has one."""
        method = getattr(self.initial_policy, hook, None)
        if method is not None:
            method(*args)

    def forget(self) -> None:
        """Start a new experiment: the initial feed-forward f_1 (zero, or the model's), e_0 = 0."""
        self.feedforward = self.initial.copy()
        self.iteration = 0
        self._tell_policy("forget")
        self.begin_trial()

    def begin_trial(self) -> None:
        """Prepare the arrays of the coming trial."""
        super().begin_trial()
        # the initial policy runs the experiment's first trial (iteration counts the trials learned from)
        self._policy_trial = self.initial_policy is not None and self.iteration == 0
        if self._policy_trial:
            self._tell_policy("begin_trial")
        self._u = np.zeros((self.n_steps, 3))
        self._e = np.zeros((self.n_steps + 1, 3))
        self._de = np.zeros((self.n_steps + 1, 3))

    def act(self, observation: np.ndarray, step: int) -> np.ndarray:
        """u_k[n] = f_k[n] + G e_k[n] + Gd de_k[n], clipped to the torque limits, normalized.

        In a warm-started experiment's first trial, the initial policy's torque instead.
        """
        if step >= self.n_steps:
            raise ArgumentError(f"step {step} is past this controller's {self.n_steps} steps per trial: build it "
                                "with OpenClosedILC.for_env(env, config) for the env's trial length, and call "
                                "begin_trial() before each trial")
        fast = self.act_floats(observation.tolist(), step)
        if fast is not None:
            return np.array(fast)
        e = observation[OBS_INDEX["reference_q"]] - observation[OBS_INDEX["bionic_q"]]
        de = observation[OBS_INDEX["reference_qd"]] - observation[OBS_INDEX["bionic_qd"]]
        if self._policy_trial:
            action, _ = self.initial_policy.predict(observation, state=None, episode_start=np.array([step == 0]),
                                                    deterministic=True)
            u = np.asarray(action, dtype=float) * self.limits
        else:
            u = self.feedforward[step] + self._g @ e + self._gd @ de
        u = u.clip(-self.limits, self.limits)
        if self._policy_trial:
            self.feedforward[step] = u  # u_1 is the first trial's whole input, the base of f_2 either way
        self._u[step], self._e[step], self._de[step] = u, e, de
        return u / self.limits

    def act_floats(self, o: list[float], step: int) -> list[float] | None:
        """:meth:`act` with diagonal G and Gd in plain floats (the per-step form); None where :meth:`act` decides.

        None with G or Gd not diagonal, in a warm-started first trial, past the trial's end, and for a
        non-finite error. The same float64 operations as the matrix form: each row of G e adds exact zeros
        to g_ii e_i, which a non-finite e would turn into NaN, so that case goes the matrix way.
        """
        if self._diagonal is None or self._policy_trial or step >= self.n_steps:
            return None
        (g0, g1, g2), (d0, d1, d2) = self._diagonal
        (r0, r1, r2), (q0, q1, q2) = o[_REF], o[_Q]
        (w0, w1, w2), (s0, s1, s2) = o[_REF_D], o[_QD]
        e0, e1, e2 = r0 - q0, r1 - q1, r2 - q2
        v0, v1, v2 = w0 - s0, w1 - s1, w2 - s2
        if not math.isfinite(e0 + e1 + e2 + v0 + v1 + v2):
            return None
        f0, f1, f2 = self.feedforward[step].tolist()
        l0, l1, l2 = self._limit_list
        u = [min(max(f0 + g0 * e0 + d0 * v0, -l0), l0), min(max(f1 + g1 * e1 + d1 * v1, -l1), l1),
             min(max(f2 + g2 * e2 + d2 * v2, -l2), l2)]
        self._u[step], self._e[step], self._de[step] = u, (e0, e1, e2), (v0, v1, v2)
        return [u[0] / l0, u[1] / l1, u[2] / l2]

    def end_trial(self, trial: dict) -> None:
        """Learn the next trial's feed-forward f_{k+1} from this trial's error and input."""
        if self._policy_trial:
            self._tell_policy("end_trial", trial)
        self._complete_errors(trial)
        base = self._u if self.config.accumulate_feedback else self.feedforward
        self._learn(base + self._increment(self._gp, self._gpd))

    def _increment(self, gp: np.ndarray, gpd: np.ndarray) -> np.ndarray:
        """The previous-cycle term G' e_k[n + m] + G'd de_k[n + m] (N, 3) N m, for learning gains (N m/rad) given."""
        idx = np.minimum(np.arange(self.n_steps) + self.config.lead, self.n_steps)
        return self._e[idx] @ gp.T + self._de[idx] @ gpd.T

    def _complete_errors(self, trial: dict) -> None:
        """Add the error after the last step, which completes e over t_0 .. t_N; hold it after an early end.

        Measured angles, as the controller sees them.
        """
        n = trial["steps"]
        self._e[n] = trial["reference"][-1] - trial["q_measured"][-1, 3:]
        self._de[n] = trial["reference_velocity"][-1] - trial["qd"][-1, 3:]
        self._e[n + 1:] = self._e[n]
        self._de[n + 1:] = self._de[n]

    def _learn(self, f: np.ndarray) -> None:
        """Make ``f`` (N, 3), Q-filtered and saturated, the next trial's feed-forward."""
        cfg = self.config
        if self._q is not None:
            f = filtfilt(*self._q, f, axis=0, padtype="even")
        if cfg.saturation is not None:
            bound = cfg.saturation * self.limits
            f = np.clip(f, -bound, bound)
        self.feedforward = f
        self.iteration += 1


class OpenLoopILC(OpenClosedILC):
    """Open-loop (previous-cycle) ILC: :class:`OpenClosedILC` with G = Gd = 0."""

    def __init__(self, config: ILCConfig, *args, **kwargs) -> None:
        super().__init__(replace(config, gamma=0.0, gamma_d=0.0), *args, **kwargs)


class ClosedLoopILC(OpenClosedILC):
    """Closed-loop (current-cycle) ILC: :class:`OpenClosedILC` with G' = G'd = 0."""

    def __init__(self, config: ILCConfig, *args, **kwargs) -> None:
        super().__init__(replace(config, gamma_prime=0.0, gamma_prime_d=0.0), *args, **kwargs)
