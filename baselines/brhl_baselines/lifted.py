"""The lifted (supervector) model of the bionic leg: its identification, the paper's condition, predictions.

The paper (Section 3.2) proves convergence under rho[(I + G D)^-1 (I - G' D)] < 1, D the direct
feedthrough of the plant (:func:`paper_condition`). For a torque-driven joint D = 0 and the condition
degenerates to rho(I) = 1; what it stands in for is the lifted error map of one trial to the next, which
:class:`LiftedILC` computes on a :class:`LiftedModel` identified from PyBullet trials (:func:`identify`).
The identified model of an environment, cached on disk, is :func:`brhl_baselines.lifted_cache.lifted_model`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import butter, filtfilt

from brhl_baselines.contract import evaluate
from brhl_baselines.feedback import ComputedTorqueController
from brhl_baselines.ilc_config import ILCConfig, gain_matrix


def paper_condition(gamma: np.ndarray, gamma_prime: np.ndarray, feedthrough: np.ndarray) -> float:
    """rho[(I + G D)^-1 (I - G' D)], the paper's sufficient condition (< 1: convergence).

    Args:
        gamma: G (n x n).
        gamma_prime: G' (n x n).
        feedthrough: D (n x n), in units such that G D is dimensionless.
    """
    gamma, gamma_prime, d = (np.atleast_2d(np.asarray(x, dtype=float)) for x in (gamma, gamma_prime, feedthrough))
    eye = np.eye(d.shape[0])
    m = np.linalg.solve(eye + gamma @ d, eye - gamma_prime @ d)
    return float(np.max(np.abs(np.linalg.eigvals(m))))


@dataclass(frozen=True)
class LiftedModel:
    """The trial-to-trial linearization of the bionic leg about a nominal input, in lifted form.

    Inputs are the bionic torques u(t_0 .. t_{N-1}) (N m), outputs the bionic angles y and velocities v at
    t_1 .. t_N, all flattened time-major (index 3 n + joint).

    Attributes:
        p: dy/du, (3N, 3N) rad per N m, block lower triangular (Markov parameters).
        pv: dv/du, (3N, 3N) rad/s per N m.
        u0: the nominal input (N, 3) N m.
        y0, v0: the outputs under ``u0`` (N, 3).
        r, rv: the bionic reference angles and velocities at t_1 .. t_N (N, 3).
        control_dt: control period (s).
        grid: output indices of the 0.02 s E_RMS grid.
    """

    p: np.ndarray
    pv: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    v0: np.ndarray
    r: np.ndarray
    rv: np.ndarray
    control_dt: float
    grid: np.ndarray

    @property
    def n_steps(self) -> int:
        """N, steps per trial."""
        return self.u0.shape[0]

    def feedthrough_deg(self) -> np.ndarray:
        """The first Markov parameter block (3 x 3), deg per N m: the role of the paper's D."""
        return np.degrees(self.p[:3, :3])


def nominal_input(env, controller=None) -> np.ndarray:
    """The bionic torques (N, 3) N m of one trial under ``controller`` (default: computed torque)."""
    controller = controller or ComputedTorqueController.for_env(env)
    return evaluate(controller, env, 1, seed=0)[0].trial["torque"][:, 3:].copy()


def identify(env, u0: np.ndarray, delta: float = 0.05) -> LiftedModel:
    """Identify the lifted model by finite differences of PyBullet trials about ``u0``.

    Each column perturbs one joint's torque at one step by ``delta`` N m and replays the rest of the
    trial from a saved state (:meth:`brhl_gym.sim.BRHLSim.save`, which wraps ``pybullet.saveState``; its
    :meth:`~brhl_gym.sim.BRHLSim.restore` also resets the knee stop's state, which ``pybullet.restoreState``
    does not), so the identification costs about 3 N^2 / 2 steps.
    The artificial leg gets no torque: on the rig (fixed crotch) it is dynamically independent of the
    bionic leg, and the bionic reference is taken from the environment's nominal trial.
    """
    raw = env.unwrapped
    sim = raw.sim
    n = raw.n_steps
    limits = np.asarray(raw.params.bionic.torque_limits, dtype=float)
    u0 = np.clip(np.asarray(u0, dtype=float), -limits, limits)
    first = evaluate_reference(env)
    raw.reset(seed=0)
    zeros = [0.0, 0.0, 0.0]
    saved, y0, v0 = [], np.zeros((n, 3)), np.zeros((n, 3))
    for j in range(n):
        saved.append(sim.save())
        sim.step(zeros + u0[j].tolist())
        s = sim.read()
        y0[j], v0[j] = s.q[3:], s.qd[3:]
    p = np.zeros((3 * n, 3 * n))
    pv = np.zeros((3 * n, 3 * n))
    for j in range(n):
        for i in range(3):
            sim.restore(saved[j])
            # a saturated input is perturbed inwards, as the environment would clip it
            step = delta if u0[j, i] + delta <= limits[i] else -delta
            for t in range(j, n):
                u = u0[t].copy()
                if t == j:
                    u[i] += step
                sim.step(zeros + u.tolist())
                s = sim.read()
                p[3 * t:3 * t + 3, 3 * j + i] = (s.q[3:] - y0[t]) / step
                pv[3 * t:3 * t + 3, 3 * j + i] = (s.qd[3:] - v0[t]) / step
    for state in saved:
        sim.remove(state)
    raw.reset(seed=0)
    return LiftedModel(p=p, pv=pv, u0=u0, y0=y0, v0=v0, r=first["reference"], rv=first["reference_velocity"],
                       control_dt=raw.control_dt, grid=first["grid"])


def evaluate_reference(env) -> dict:
    """One trial of zero actions: its record gives the bionic reference (independent of the bionic input)."""
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(np.zeros(env.action_space.shape, np.float32))
        if terminated or truncated:
            return info["trial"]


def _blocks(gain_rad: np.ndarray, n: int) -> np.ndarray:
    return np.kron(np.eye(n), gain_rad)


def _shift(n: int, by: int) -> np.ndarray:
    """(N, N) map from outputs at t_1..t_N to their values at t_{k + by} for inputs k = 0..N-1.

    Index k + by - 1 of the outputs; t_0 (before the first step) contributes nothing (the trial starts on
    the reference); beyond t_N the last output is held, as the controller does.
    """
    s = np.zeros((n, n))
    for k in range(n):
        j = k + by - 1
        if j >= 0:
            s[k, min(j, n - 1)] = 1.0
    return s


def q_filter_matrix(config: ILCConfig, n: int, control_dt: float) -> np.ndarray:
    """The zero-phase Q-filter of ``config`` as an (N, N) matrix (identity without a filter)."""
    if config.q_filter_hz is None:
        return np.eye(n)
    b, a = butter(config.q_filter_order, config.q_filter_hz / (0.5 / control_dt))
    return filtfilt(b, a, np.eye(n), axis=0, padtype="even")


@dataclass(frozen=True)
class ErrorMap:
    """What the lifted model predicts for one ILC configuration.

    Attributes:
        spectral_radius: rho of the trial-to-trial map; < 1 predicts asymptotic convergence.
        norm: its induced 2-norm on the learned input (N m); < 1 predicts monotonic convergence of the
            learned input, hence of the error up to the plant's gain.
        error_norm: the induced 2-norm of the same map on the error (rad); it carries the conditioning of
            P H^-1 (torque-driven joints: Markov parameters growing from ~Ts^2/2J), so it can be far above 1
            while the error still decreases in practice.
    """

    spectral_radius: float
    norm: float
    error_norm: float

    @property
    def asymptotic(self) -> bool:
        """Convergence predicted."""
        return self.spectral_radius < 1.0

    @property
    def monotonic(self) -> bool:
        """Monotonic convergence in the 2-norm predicted."""
        return self.norm < 1.0


class LiftedILC:
    """The law of :class:`brhl_baselines.ilc.OpenClosedILC` on a :class:`LiftedModel` (saturation ignored).

    With H = I + G S P + Gd S Pv (the current-cycle feedback closed around the plant) and
    L = G' Lm P + G'd Lm Pv (the learning operator with lead m), the learned input evolves as
    f_{k+1} = Q (B - L H^-1) f_k + c, B = H^-1 when feedback is accumulated (Eq. 2) and I otherwise; the
    error e_k = e_free - P H^-1 f_k inherits the map's spectrum.
    """

    def __init__(self, model: LiftedModel, config: ILCConfig) -> None:
        n = model.n_steps
        deg = 180.0 / np.pi
        g, gd, gp, gpd = (_blocks(gain_matrix(k, getattr(config, k)) * deg, n)
                          for k in ("gamma", "gamma_d", "gamma_prime", "gamma_prime_d"))
        eye3 = np.eye(3)
        now = np.kron(_shift(n, 0), eye3)
        lead = np.kron(_shift(n, config.lead), eye3)
        self.model, self.config = model, config
        self.h = np.eye(3 * n) + g @ now @ model.p + gd @ now @ model.pv
        self.h_inv = np.linalg.inv(self.h)
        self.learn = gp @ lead @ model.p + gpd @ lead @ model.pv
        self.q = np.kron(q_filter_matrix(config, n, model.control_dt), eye3)
        base = self.h_inv if config.accumulate_feedback else np.eye(3 * n)
        self.map_f = self.q @ (base - self.learn @ self.h_inv)
        # constant parts: errors of the nominal input, and the feedback/learning they drive
        self._g, self._gd, self._gp, self._gpd, self._now, self._lead = g, gd, gp, gpd, now, lead

    def inner_loop_stable(self) -> bool:
        """Whether the current-cycle feedback loop is stable on the lifted model.

        Stable means the loop attenuates the plant's response to the feed-forward, ||P H^-1||_2 <= ||P||_2;
        an unstable inner loop makes P H^-1 grow by orders of magnitude over a trial (it stays bounded on
        the robot only through torque saturation and joint stops).
        """
        return self.amplification() <= 1.0

    def amplification(self) -> float:
        """||P H^-1||_2 / ||P||_2: above 1, the feedback loop amplifies the plant's response (unstable)."""
        return float(np.linalg.norm(self.feedforward_map(), 2) / np.linalg.norm(self.model.p, 2))

    def spectral_radius(self) -> float:
        """Rho of the learned input's trial-to-trial map (< 1: convergence)."""
        return float(np.max(np.abs(np.linalg.eigvals(self.map_f))))

    def error_map(self) -> ErrorMap:
        """Spectral radius and 2-norm of the trial-to-trial error map."""
        m = self.model.p @ self.h_inv
        map_e = m @ np.linalg.solve(m.T, self.map_f.T).T  # m T m^-1
        return ErrorMap(spectral_radius=self.spectral_radius(),
                        norm=float(np.linalg.norm(self.map_f, 2)), error_norm=float(np.linalg.norm(map_e, 2)))

    def predict_rms(self, iterations: int, learning: np.ndarray | None = None,
                    initial: np.ndarray | None = None) -> np.ndarray:
        """Predicted E_RMS (deg, bionic knee, 0.02 s grid) of iterations 1..K from f_1 = ``initial`` (default 0).

        ``learning``: a (3N, 3N) operator L that replaces the P-type learning of the configuration, as in
        norm-optimal ILC: f_{k+1} = Q (f_k + L e_k) (the parallel architecture, angles only).
        ``initial``: the first trial's feed-forward (N, 3) N m, e.g. ``initial_input="model"``'s.
        """
        md = self.model
        p, pv = md.p, md.pv
        e0 = (md.r - md.y0).ravel() + p @ md.u0.ravel()  # error of zero input (linearized)
        de0 = (md.rv - md.v0).ravel() + pv @ md.u0.ravel()
        feedback0 = self._g @ (self._now @ e0) + self._gd @ (self._now @ de0)
        f = np.zeros(3 * md.n_steps) if initial is None else np.asarray(initial, dtype=float).ravel().copy()
        out = []
        for _ in range(iterations):
            u = self.h_inv @ (f + feedback0)
            e, de = e0 - p @ u, de0 - pv @ u
            out.append(float(np.degrees(np.sqrt(np.mean(e.reshape(-1, 3)[md.grid, 1] ** 2)))))
            if learning is not None:
                f = self.q @ (f + learning @ e)
                continue
            base = u if self.config.accumulate_feedback else f
            f = self.q @ (base + self._gp @ (self._lead @ e) + self._gpd @ (self._lead @ de))
        return np.array(out)

    def feedforward_map(self) -> np.ndarray:
        """T = P H^-1 (rad per N m): the angles' response to the feed-forward with the feedback closed."""
        return self.model.p @ self.h_inv
