"""Feedback baselines without learning: PD, and computed torque from the nominal model.

They show what learning adds: every trial is the same (up to noise), whatever the iteration.
"""

from __future__ import annotations

import numpy as np

from brhl_baselines.contract import TrialController
from brhl_gym.envs.track import OBS_INDEX
from brhl_gym.master import MasterGains
from brhl_gym.robot import fourbar
from brhl_gym.robot.dynamics import PlanarChain, inverse_dynamics_list
from brhl_gym.robot.params import LegParams

TRACKING_SLICES = tuple(OBS_INDEX[k] for k in ("bionic_q", "bionic_qd", "reference_q", "reference_qd"))
"""Where the bionic joints' angles and rates and their references sit in the observation: the slices that the
controllers' per-step float forms read (:meth:`PDController.act_list`, ``OpenClosedILC.act_floats``)."""
_Q, _QD, _REF, _REF_D = TRACKING_SLICES
PD_KP = (600.0, 300.0, 60.0)
"""Default PD position gains of the bionic hip, knee (on T2) and ankle (N m/rad)."""
PD_KD = (30.0, 10.0, 3.0)
"""Default PD velocity gains (N m s/rad)."""


class PDController(TrialController):
    """tau = Kp e + Kd de on the bionic leg, e = reference - measured angle (SI gains).

    Args:
        torque_limits: the bionic leg's torque limits (N m), which normalize the action.
        kp: position gains (N m/rad), hip, knee, ankle.
        kd: velocity gains (N m s/rad).
    """

    def __init__(self, torque_limits, kp=PD_KP, kd=PD_KD) -> None:
        self.limits = np.asarray(torque_limits, dtype=float)
        self.kp, self.kd = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
        self._per_joint = tuple(zip(self.kp.tolist(), self.kd.tolist(), self.limits.tolist(), strict=True))

    @classmethod
    def for_env(cls, env, kp=PD_KP, kd=PD_KD) -> PDController:
        """The controller sized for a ``BRHL/Track-v0`` environment."""
        return cls(env.unwrapped.params.bionic.torque_limits, kp, kd)

    def act(self, observation: np.ndarray, step: int) -> np.ndarray:
        """The PD torques, normalized and clipped.

        Per joint in plain floats (the same float64 operations as on arrays): numpy's per-call overhead on
        three values would cost more than the arithmetic, every control step.
        """
        return np.array(self.act_list(observation.tolist()))

    def act_floats(self, observation: list[float], step: int) -> list[float]:
        """:meth:`act` in floats (:meth:`act_list`)."""
        return self.act_list(observation)

    def act_list(self, o: list[float]) -> list[float]:
        """:meth:`act` on the observation as a list of floats, returning a list: the per-step form."""
        return [min(max((kp * (ref - q) + kd * (ref_d - qd)) / limit, -1.0), 1.0)
                for (kp, kd, limit), q, qd, ref, ref_d in zip(self._per_joint, o[_Q], o[_QD], o[_REF], o[_REF_D],
                                                              strict=True)]


class ComputedTorqueController(TrialController):
    """Computed torque on the bionic leg from its nominal model (the four-bar lumped, see dynamics).

    tau = M(q) (qdd_ref + Kd de + Kp e) + h(q, qd) on the hip, knee and ankle; the knee torque becomes the
    four-bar's drive torque through the linkage's kinematics, T2 = tau_knee / (d alpha_A / d phi). The
    reference acceleration is the planned gait's, shifted by the master-slave delay (the measured master
    trajectory has no acceleration to offer).

    Args:
        leg: the nominal bionic leg.
        planned_acceleration: (n_steps + 1, 3) the reference acceleration at every step (rad/s^2).
        gains: the error dynamics.
    """

    def __init__(self, leg: LegParams, planned_acceleration: np.ndarray, gains: MasterGains | None = None) -> None:
        self.leg, self.chain = leg, PlanarChain.from_leg(leg)
        self.qdd_ref = np.asarray(planned_acceleration, dtype=float)
        self.gains = gains or MasterGains()
        self.limits = np.asarray(leg.torque_limits, dtype=float)

    @classmethod
    def for_env(cls, env, gains: MasterGains | None = None) -> ComputedTorqueController:
        """The controller for a ``BRHL/Track-v0`` environment, from its nominal parameters and gait."""
        raw = env.unwrapped
        t = np.arange(raw.n_steps + 1) * raw.control_dt - raw.delay
        return cls(raw.params.bionic, raw.bionic_gait.accelerations(t), gains)

    def act(self, observation: np.ndarray, step: int) -> np.ndarray:
        """The computed torques, normalized and clipped."""
        q, qd = observation[OBS_INDEX["bionic_q"]], observation[OBS_INDEX["bionic_qd"]]
        e = observation[OBS_INDEX["reference_q"]] - q
        de = observation[OBS_INDEX["reference_qd"]] - qd
        v = self.qdd_ref[min(step, len(self.qdd_ref) - 1)] + self.gains.kd * de + self.gains.kp * e
        return (self.drive_torques(q, qd, v) / self.limits).clip(-1.0, 1.0)

    def drive_torques(self, q, qd, qdd) -> np.ndarray:
        """The inverse dynamics M(q) qdd + h(q, qd) (N m), the knee's as the four-bar's drive torque T2.

        T2 = tau_knee / r(phi), r = d alpha_A / d phi from the linkage's loop solved at phi. (The env's
        tabled ratio, :class:`brhl_gym.knee_actuator.DriveRatio`, would be cheaper (``benchmarks/REJECTED.md``),
        but its parts-per-million difference moves this trial, which is norm-optimal ILC's linearization
        input, and with it every committed result of norm-optimal ILC.)
        """
        tau = np.array(inverse_dynamics_list(self.chain, q, qd, qdd))  # the per-step form: no shape checks
        if self.leg.fourbar is not None:
            ratio = -fourbar.joint_rates(self.leg.fourbar, float(q[1]), 1.0).anterior
            tau[1] = tau[1] / ratio
        return tau


def model_feedforward(env) -> np.ndarray:
    """The nominal lumped model's torques along the bionic reference, no feedback: (N, 3) N m, clipped.

    Step n's torque is the inverse dynamics of the planned bionic trajectory at t_n = n T_s - dT (the
    master-slave delay), the computed-torque controller with zero error; the knee's is the four-bar's
    drive torque. ILC's ``initial_input="model"`` starts from it.
    """
    raw = env.unwrapped
    t = np.arange(raw.n_steps) * raw.control_dt - raw.delay
    q, qd, qdd = raw.bionic_gait.sample(t)
    ct = ComputedTorqueController(raw.params.bionic, qdd)
    tau = np.array([ct.drive_torques(q[n], qd[n], qdd[n]) for n in range(raw.n_steps)])
    return np.clip(tau, -ct.limits, ct.limits)
