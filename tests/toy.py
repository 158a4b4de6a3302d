"""A toy lifted plant with the interface of ``BRHL/Track-v0`` for exact tests of the baselines.

Three independent joints, each a one-step-delay pure gain: y_j(t_{n+1}) = b_j u_j(t_n), y(t_0) = 0. The
reference is r_j(t) = A_j sin(2 pi t / T), T = N dt, so r(t_0) = 0 and every trial starts on it. The
observation follows :data:`brhl_gym.envs.track.OBS_INDEX` (velocities are reported as zeros) and the trial
record carries the keys the ILC controllers and :func:`brhl_baselines.contract.evaluate` read.

Also here: the closed-form trial-to-trial recursion of the ILC law on this plant, and a runner that
drives a :class:`brhl_baselines.contract.TrialController` through ``act`` with float64 observations and
actions, bypassing the float32 casts of the observation and of ``predict``.
"""

from __future__ import annotations

from types import SimpleNamespace

import gymnasium as gym
import numpy as np

from brhl_gym.envs.track import OBS_INDEX

N_STEPS = 40
DT = 0.005
GAIN = np.array([0.02, 0.01, 0.05])  # b, rad per N m
AMPLITUDE = np.array([0.05, 0.08, 0.1])  # A, rad
LIMITS = np.array([100.0, 100.0, 100.0])  # N m
GRID_EVERY = 4
DEG = 180.0 / np.pi  # degrees per radian
JOINT_NAMES = ("hip", "knee", "ankle")


class ToyLiftedEnv(gym.Env):
    """y(t_{n+1}) = diag(b) u(t_n), u = action * limits; one episode = one trial of ``n_steps`` steps.

    Args:
        n_steps: N, steps per trial.
        control_dt: control period (s).
        gain: b per joint (rad per N m).
        amplitude: A per joint (rad).
        torque_limits: scale of the normalized action (N m); the action is *not* clipped.
        obs_dtype: dtype of the observation (float32 like the real environment, or float64).
        terminate_at: end every trial early, terminated, after this many steps (None: never).
    """

    metadata = {"render_modes": []}

    def __init__(self, n_steps: int = N_STEPS, control_dt: float = DT, gain=GAIN, amplitude=AMPLITUDE,
                 torque_limits=LIMITS, obs_dtype=np.float32, terminate_at: int | None = None) -> None:
        self.n_steps, self.control_dt = int(n_steps), float(control_dt)
        self.gain = np.asarray(gain, dtype=float)
        self.amplitude = np.asarray(amplitude, dtype=float)
        self.params = SimpleNamespace(bionic=SimpleNamespace(torque_limits=tuple(float(x) for x in torque_limits)))
        self.limits = np.asarray(torque_limits, dtype=float)
        self.obs_dtype = obs_dtype
        self.terminate_at = terminate_at
        self.action_space = gym.spaces.Box(-1.0, 1.0, (3,), np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (32,), obs_dtype)
        t = np.arange(self.n_steps + 1) * self.control_dt
        self.r_all = self.amplitude * np.sin(2 * np.pi * t / (self.n_steps * self.control_dt))[:, None]
        self.grid = np.arange(GRID_EVERY - 1, self.n_steps, GRID_EVERY)
        self.iteration = 0
        self._n = self.n_steps

    @property
    def reference(self) -> np.ndarray:
        """r(t_1 .. t_N), (N, 3)."""
        return self.r_all[1:].copy()

    def _obs(self) -> np.ndarray:
        obs = np.zeros(32)
        obs[OBS_INDEX["bionic_q"]] = self._y
        obs[OBS_INDEX["reference_q"]] = self.r_all[self._n]
        return obs.astype(self.obs_dtype)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.iteration = 1 if seed is not None else self.iteration + 1
        self._n = 0
        self._y = np.zeros(3)
        self._ys, self._us = [], []
        return self._obs(), {"iteration": self.iteration}

    def step(self, action):
        if self._n >= self.n_steps:
            raise RuntimeError("the trial is over; call reset()")
        u = np.asarray(action, dtype=np.float64) * self.limits
        self._y = self.gain * u
        self._n += 1
        self._ys.append(self._y.copy())
        self._us.append(u.copy())
        terminated = self._n == self.terminate_at
        truncated = self._n == self.n_steps and not terminated
        obs = self._obs()
        info = {"iteration": self.iteration}
        if terminated or truncated:
            info["trial"] = self._trial("toy stop" if terminated else None)
            self._n = self.n_steps
        return obs, 0.0, terminated, truncated, info

    def _trial(self, reason: str | None) -> dict:
        y, u = np.array(self._ys), np.array(self._us)
        n = len(y)
        ref = self.r_all[1:n + 1].copy()
        error = ref - y
        grid = self.grid[self.grid < n]
        rms = np.degrees(np.sqrt(np.mean(error[grid] ** 2, axis=0)))
        six = np.zeros((n, 6))
        q, torque = six.copy(), six.copy()
        q[:, 3:], torque[:, 3:] = y, u
        return {
            "iteration": self.iteration, "steps": n, "completed": reason is None, "termination_reason": reason,
            "reference": ref, "reference_velocity": np.zeros((n, 3)), "q": q, "q_measured": q.copy(),
            "qd": np.zeros((n, 6)), "error": error, "torque": torque, "grid": grid,
            "rms_deg": float(rms[1]), "rms_deg_joints": dict(zip(JOINT_NAMES, map(float, rms), strict=True)),
        }


def run_exact(controller, env: ToyLiftedEnv, iterations: int, seed: int = 0) -> list[dict]:
    """The trials of ``controller`` on ``env`` driven through ``act`` in float64 (no float32 casts)."""
    assert env.obs_dtype == np.float64
    trials = []
    obs, _ = env.reset(seed=seed)
    for k in range(iterations):
        if k:
            obs, _ = env.reset()
        controller.begin_trial()
        n, done = 0, False
        while not done:
            obs, _, terminated, truncated, info = env.step(controller.act(np.asarray(obs, dtype=np.float64), n))
            n, done = n + 1, terminated or truncated
        controller.end_trial(info["trial"])
        trials.append(info["trial"])
    return trials


def error_seen(trial: dict, lead: int, e0=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(N, 3) the error e(t_{n + lead}) for input n = 0..N-1: e(t_0) = ``e0``, held after t_N."""
    e = np.vstack([np.asarray(e0, dtype=float)[None], trial["error"]])  # e(t_0 .. t_N)
    n = trial["steps"]
    return e[np.minimum(np.arange(n) + lead, n)]


def shift_matrix(n: int) -> np.ndarray:
    """S, the strict lower shift: (S e)[k] = e[k - 1], (S e)[0] = 0."""
    return np.eye(n, k=-1)


def q_matrix(q_filter_hz: float | None, order: int = 2, n: int = N_STEPS, dt: float = DT) -> np.ndarray:
    """The zero-phase Q-filter as an (N, N) matrix, from :func:`brhl_baselines.lifted.q_filter_matrix`.

    The closed form below thus does not fix how the filter treats the trial's edges; the tests check that
    the controller filters with this matrix and, separately, the filter's response.
    """
    from brhl_baselines.ilc_config import ILCConfig
    from brhl_baselines.lifted import q_filter_matrix

    return q_filter_matrix(ILCConfig(q_filter_hz=q_filter_hz, q_filter_order=order), n, dt)


def per_degree(x, gain=GAIN) -> tuple[float, float, float]:
    """The diagonal gain per degree (ILCConfig's unit) with b_j gamma_j (per rad) = x_j."""
    x = np.broadcast_to(np.asarray(x, dtype=float), (3,))
    return tuple(float(v) for v in x / (np.asarray(gain) * DEG))


def closed_form_errors(x_feedback, x_learning, iterations: int, q_filter_hz: float | None = None,
                       env: ToyLiftedEnv | None = None) -> list[np.ndarray]:
    """e_1 .. e_K (N, 3) of lead-1, accumulated P-type ILC with b gamma_r = x_feedback, b gamma'_r = x_learning.

    e_{k+1} = (I + b gamma_r S)^-1 [(I - Q) r + (1 - b gamma'_r) Q e_k], e_1 = (I + b gamma_r S)^-1 r.
    """
    env = env or ToyLiftedEnv()
    n = env.n_steps
    xf = np.broadcast_to(np.asarray(x_feedback, dtype=float), (3,))
    xl = np.broadcast_to(np.asarray(x_learning, dtype=float), (3,))
    s, eye, q = shift_matrix(n), np.eye(n), q_matrix(q_filter_hz, n=n, dt=env.control_dt)
    r = env.reference
    out = []
    for j in range(3):
        h = eye + xf[j] * s
        e = np.linalg.solve(h, r[:, j])
        col = [e]
        for _ in range(iterations - 1):
            e = np.linalg.solve(h, (eye - q) @ r[:, j] + (1.0 - xl[j]) * (q @ e))
            col.append(e)
        out.append(col)
    return [np.stack([out[j][k] for j in range(3)], axis=1) for k in range(iterations)]


def toy_model(env: ToyLiftedEnv):
    """The toy's exact lifted model: y(t_{n+1}) = diag(b) u(t_n), P block diagonal (index 3 n + joint)."""
    from brhl_baselines.lifted import LiftedModel

    n = env.n_steps
    zeros = np.zeros((n, 3))
    return LiftedModel(p=np.kron(np.eye(n), np.diag(env.gain)), pv=np.zeros((3 * n, 3 * n)), u0=zeros, y0=zeros,
                       v0=zeros, r=env.reference, rv=zeros.copy(), control_dt=env.control_dt, grid=env.grid)
