"""The robot as PyBullet sees it: masses, lengths and inertias read back, dynamics, the four-bar in the loop.

Every expected value comes from :mod:`brhl_gym.robot.params` / :mod:`brhl_gym.robot.fourbar` (the model);
every measured value is read back from the PyBullet client, so a URDF or a state-read mistake shows up.
The URDF writes positions with 6 decimals (1 um), hence the 1e-6 tolerances on lengths.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as pb
import pytest

from brhl_gym.errors import ArgumentError
from brhl_gym.robot import fourbar
from brhl_gym.robot.dynamics import PlanarChain, inverse_dynamics
from brhl_gym.robot.params import BRHLParams, LegParams
from brhl_gym.sim import BRHLSim, reusing_clients

pytestmark = pytest.mark.unit

DEG = math.pi / 180.0
SEGMENT_LINKS = {"artificial": ("a_thigh", "a_shank", "a_foot"), "bionic": ("b_thigh", "b_shank", "b_foot")}
A_JOINTS = ("a_hip", "a_knee", "a_ankle")


def _dyn(sim: BRHLSim, link: str) -> tuple:
    return pb.getDynamicsInfo(sim.body, sim.link[link], physicsClientId=sim.client)


def _joint_origin(sim: BRHLSim, joint: str) -> np.ndarray:
    """A joint's origin in its parent link's (joint) frame: PyBullet gives it from the parent's inertial frame."""
    info = pb.getJointInfo(sim.body, sim.joint[joint], physicsClientId=sim.client)
    parent = info[16]
    if parent < 0:
        inertial_pos, inertial_orn = pb.getDynamicsInfo(sim.body, -1, physicsClientId=sim.client)[3:5]
    else:
        inertial_pos, inertial_orn = pb.getDynamicsInfo(sim.body, parent, physicsClientId=sim.client)[3:5]
    # the generated URDF has no rotated inertial or joint frames (and pb.multiplyTransforms is float32)
    assert inertial_orn == (0.0, 0.0, 0.0, 1.0) and info[15] == (0.0, 0.0, 0.0, 1.0)
    return np.add(inertial_pos, info[14])


def _segments(leg: LegParams):
    return (leg.thigh, leg.shank, leg.foot)


# -- masses, lengths, inertias ----------------------------------------------------------------------------
@pytest.mark.parametrize("leg_name", ["artificial", "bionic"])
def test_segment_masses_read_back(sim: BRHLSim, params: BRHLParams, leg_name: str) -> None:
    leg = getattr(params, leg_name)
    for link, seg in zip(SEGMENT_LINKS[leg_name], _segments(leg), strict=True):
        assert _dyn(sim, link)[0] == pytest.approx(seg.mass, abs=1e-6), link


def test_bar_masses_read_back(sim: BRHLSim, params: BRHLParams) -> None:
    for link in ("b_anterior_bar", "b_posterior_bar"):
        assert _dyn(sim, link)[0] == pytest.approx(params.bionic.bar_mass, abs=1e-6), link
    total = sum(_dyn(sim, link)[0] for link in sim.link if link.startswith("b_"))
    assert total == pytest.approx(params.bionic.mass, abs=1e-5)


@pytest.mark.parametrize("leg_name", ["artificial", "bionic"])
def test_segment_inertias_read_back(sim: BRHLSim, params: BRHLParams, leg_name: str) -> None:
    leg = getattr(params, leg_name)
    for link, seg in zip(SEGMENT_LINKS[leg_name], _segments(leg), strict=True):
        iyy = _dyn(sim, link)[2][1]
        assert iyy == pytest.approx(seg.inertia, rel=1e-6), link
        assert iyy == pytest.approx(seg.mass * (seg.gyration * seg.length) ** 2, rel=1e-6)


def test_artificial_link_lengths_read_back(sim: BRHLSim, params: BRHLParams) -> None:
    leg = params.artificial
    np.testing.assert_allclose(_joint_origin(sim, "a_knee"), [0.0, 0.0, -leg.thigh.length], atol=1e-6)
    np.testing.assert_allclose(_joint_origin(sim, "a_ankle"), [0.0, 0.0, -leg.shank.length], atol=1e-6)


def test_bionic_link_lengths_read_back(sim: BRHLSim, params: BRHLParams) -> None:
    leg, g = params.bionic, params.bionic.fourbar
    # the thigh's pivots A, B sit at (x, y - L_thigh) of the linkage frame (origin at the knee centre)
    for joint, pivot in (("b_knee_anterior", g.a), ("b_knee_posterior", g.b)):
        np.testing.assert_allclose(_joint_origin(sim, joint), [pivot[0], 0.0, pivot[1] - leg.thigh.length],
                                   atol=1e-6)
    # the shank's frame sits at C; its ankle is L_shank below the knee centre
    ankle_from_knee_centre = _joint_origin(sim, "b_ankle") + np.array([g.c[0], 0.0, g.c[1]])
    np.testing.assert_allclose(ankle_from_knee_centre, [0.0, 0.0, -leg.shank.length], atol=1e-6)
    # the coupler joint C is at the end of the anterior bar
    np.testing.assert_allclose(_joint_origin(sim, "b_knee_coupler"),
                               [g.c[0] - g.a[0], 0.0, g.c[1] - g.a[1]], atol=1e-6)


def test_leg_asymmetry_is_explicit(sim: BRHLSim, params: BRHLParams) -> None:
    a, b = params.artificial, params.bionic
    # the model: a lighter shank + foot on the same thigh, mirrored hips
    assert b.shank.mass + b.foot.mass < a.shank.mass + a.foot.mass
    assert b.thigh == a.thigh
    assert b.lateral_offset == -a.lateral_offset != 0.0
    # ... and PyBullet agrees
    lower = {name: sum(_dyn(sim, link)[0] for link in SEGMENT_LINKS[name][1:]) for name in SEGMENT_LINKS}
    assert lower["bionic"] < lower["artificial"] - 1.0
    assert _dyn(sim, "b_thigh")[0] == _dyn(sim, "a_thigh")[0]
    assert _dyn(sim, "b_thigh")[2] == _dyn(sim, "a_thigh")[2]
    hip_a, hip_b = _joint_origin(sim, "a_hip"), _joint_origin(sim, "b_hip")
    assert hip_a[1] == pytest.approx(a.lateral_offset, abs=1e-6)
    assert hip_b[1] == pytest.approx(-hip_a[1], abs=1e-9)
    assert hip_a[1] > 0 > hip_b[1]


# -- dynamics -----------------------------------------------------------------------------------------
def _pybullet_inverse_dynamics(sim: BRHLSim, q, qd, qdd) -> np.ndarray:
    """PyBullet's inverse dynamics of the tree with the artificial joints set and every other joint at 0."""
    n = pb.getNumJoints(sim.body, physicsClientId=sim.client)
    full = [[0.0] * n for _ in range(3)]
    for i, name in enumerate(A_JOINTS):
        j = sim.joint[name]
        full[0][j], full[1][j], full[2][j] = float(q[i]), float(qd[i]), float(qdd[i])
    tau = pb.calculateInverseDynamics(sim.body, *full, physicsClientId=sim.client)
    return np.array([tau[sim.joint[name]] for name in A_JOINTS])


def _random_states(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield rng.uniform(-1.0, 1.0, 3), rng.uniform(-5.0, 5.0, 3), rng.uniform(-50.0, 50.0, 3)


def _chain_read_back(sim: BRHLSim) -> PlanarChain:
    """The artificial leg's chain from PyBullet's own (URDF-rounded) masses, inertias, COMs and joint frames."""
    dyn = [_dyn(sim, link) for link in SEGMENT_LINKS["artificial"]]
    knee, ankle = _joint_origin(sim, "a_knee"), _joint_origin(sim, "a_ankle")
    return PlanarChain(
        masses=tuple(d[0] for d in dyn),
        inertias=tuple(d[2][1] for d in dyn),
        coms=tuple((d[3][0], d[3][2]) for d in dyn),
        tips=((knee[0], knee[2]), (ankle[0], ankle[2]), (0.0, 0.0)),
    )


def test_inverse_dynamics_algorithm_equals_pybullet(sim: BRHLSim) -> None:
    """Newton-Euler on the parameters PyBullet actually loaded: equal to rounding."""
    chain = _chain_read_back(sim)
    for q, qd, qdd in _random_states(25):
        np.testing.assert_allclose(inverse_dynamics(chain, q, qd, qdd), _pybullet_inverse_dynamics(sim, q, qd, qdd),
                                   rtol=0, atol=1e-9)


def test_inverse_dynamics_of_nominal_chain_equals_pybullet(sim: BRHLSim, params: BRHLParams) -> None:
    chain = PlanarChain.from_leg(params.artificial)
    for q, qd, qdd in _random_states(25):
        np.testing.assert_allclose(inverse_dynamics(chain, q, qd, qdd), _pybullet_inverse_dynamics(sim, q, qd, qdd),
                                   rtol=0, atol=1e-6)


def test_inverse_dynamics_names_a_wrongly_shaped_argument(params: BRHLParams) -> None:
    chain = PlanarChain.from_leg(params.artificial)
    with pytest.raises(ArgumentError, match=r"qd must be an array of shape \(3,\).*got \(4,\)"):
        inverse_dynamics(chain, np.zeros(3), np.zeros(4), np.zeros(3))


def test_inverse_dynamics_of_nominal_chain_is_close_to_pybullet(sim: BRHLSim, params: BRHLParams) -> None:
    """What holds today: within the URDF's rounding (1e-3 N m), far below any torque of interest."""
    chain = PlanarChain.from_leg(params.artificial)
    for q, qd, qdd in _random_states(25):
        np.testing.assert_allclose(inverse_dynamics(chain, q, qd, qdd), _pybullet_inverse_dynamics(sim, q, qd, qdd),
                                   rtol=0, atol=1e-3)


# -- the four-bar in PyBullet ---------------------------------------------------------------------------
KNEE_DEG = [0.0, 5.0, 10.0, 20.0, 30.0, 45.0, 60.0, 75.0, 90.0]


def _state(phi: float) -> tuple[np.ndarray, np.ndarray]:
    """A pose with every joint away from zero (the thigh pitched, so the thigh-frame conversion matters)."""
    q = np.array([0.2, 0.4, -0.1, 0.35, phi, 0.15])
    qd = np.array([1.0, -2.0, 0.5, -1.5, 3.0, 0.7])
    return q, qd


@pytest.mark.parametrize("deg", KNEE_DEG)
def test_fourbar_reset_and_read(sim: BRHLSim, params: BRHLParams, deg: float) -> None:
    phi = deg * DEG
    q, qd = _state(phi)
    sim.reset_state(q, qd)
    s = sim.read()
    assert s.q[4] == pytest.approx(phi, abs=1e-6)
    np.testing.assert_allclose(s.q, q, atol=1e-6)
    np.testing.assert_allclose(s.qd, qd, atol=1e-6)
    assert s.loop_error < 1e-5
    # fourbar's (x anterior, y proximal) is the sim's (x anterior, z proximal): same numbers
    np.testing.assert_allclose(s.icr, fourbar.icr(params.bionic.fourbar, phi), rtol=0, atol=1e-6)


def _urdf_knee(sim: BRHLSim) -> float:
    return sum(pb.getJointState(sim.body, sim.joint[j], physicsClientId=sim.client)[0]
               for j in ("b_knee_anterior", "b_knee_coupler"))


def test_pose_knee_angle_equals_sum_of_tree_joint_angles(sim: BRHLSim) -> None:
    for deg in KNEE_DEG:
        sim.reset_state(*_state(deg * DEG))
        assert sim.read().q[4] == pytest.approx(_urdf_knee(sim), abs=1e-6)
    # and while the linkage moves under load, away from the configurations reset_state wrote
    sim.reset_state(*_state(20 * DEG))
    seen = []
    for _ in range(40):
        sim.step(np.array([0.0, 0.0, 0.0, 0.0, 4.0, 0.0]))  # T2 flexes the knee, clear of its stops
        s = sim.read()
        assert s.q[4] == pytest.approx(_urdf_knee(sim), abs=1e-6)
        assert s.loop_error < 1e-4
        seen.append(s.q[4])
    assert np.ptp(seen) > 10 * DEG  # the knee did move


def test_icr_locus_from_pybullet_is_j_shaped(sim: BRHLSim, params: BRHLParams) -> None:
    degs = np.arange(0.0, 91.0, 5.0)
    locus = []
    for deg in degs:
        sim.reset_state(*_state(deg * DEG))
        locus.append(sim.read().icr)
    locus = np.array(locus)
    y = dict(zip(degs, locus[:, 1], strict=True))
    assert y[0.0] > y[30.0] + 0.1  # high at extension, drops fast
    assert np.argmin(locus[:, 1]) > 0
    assert locus[:, 0].max() > 0.0 > locus[-1, 0]  # hooks anteriorly, then ends posterior: the J
    np.testing.assert_allclose(locus, fourbar.icr_locus(params.bionic.fourbar, degs * DEG), atol=1e-6)


def test_close_twice_and_disconnects(params: BRHLParams) -> None:
    s = BRHLSim(params)
    cid = s.client
    assert pb.isConnected(cid)
    s.close()
    s.close()
    assert not pb.isConnected(cid)


def test_a_kept_client_is_reused_and_a_simulator_on_it_steps_as_on_a_new_one(params: BRHLParams) -> None:
    """Inside ``reusing_clients`` a closed simulator's client serves the next one, reset; leaving it disconnects."""
    def trajectory(sim: BRHLSim) -> list[list[float]]:
        sim.reset_state(np.array([0.2, 0.3, -0.1, 0.1, 0.4, 0.05]), np.zeros(6))
        out = []
        for k in range(40):
            sim.step([20.0 * math.sin(0.1 * k), -10.0, 3.0, 15.0, -8.0 * math.cos(0.2 * k), 2.0])
            out.append(sim.read().q + sim.read().qd)
        return out

    fresh = BRHLSim(params)
    try:
        expected = trajectory(fresh)
    finally:
        fresh.close()
    with reusing_clients():
        first = BRHLSim(params, solver_iterations=50)  # other settings and another state on the client first
        trajectory(first)
        kept = first.client
        first.close()
        assert pb.isConnected(kept) and first.client == -1
        second = BRHLSim(params)
        assert second.client == kept
        assert trajectory(second) == expected  # bit for bit
        second.close()
    assert not pb.isConnected(kept)
    outside = BRHLSim(params)
    cid = outside.client
    outside.close()
    assert not pb.isConnected(cid)
