"""Unit tests of the small parts: shipped URDF, trial record, disturbance streams, master, coordination."""

from __future__ import annotations

import math

import numpy as np
import pytest

from brhl_gym.coordination import SlaveReference
from brhl_gym.errors import ArgumentError
from brhl_gym.gait import GaitReference
from brhl_gym.master import MasterGains
from brhl_gym.noise import DisturbanceStreams, InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise
from brhl_gym.resources import asset_path
from brhl_gym.robot.params import BRHLParams, Segment
from brhl_gym.robot.urdf import build_urdf
from brhl_gym.trial import TrialRecorder, rms_deg

pytestmark = pytest.mark.unit


def test_shipped_urdf_is_the_generated_one():
    assert asset_path("brhl.urdf").read_text() == build_urdf(BRHLParams())


def test_segment_inertia_is_dempster_form():
    s = Segment(mass=7.5, length=0.42875, com=0.433, gyration=0.323)
    assert s.inertia == pytest.approx(7.5 * (0.323 * 0.42875) ** 2)
    # the data README's worked example: thigh of a 1.75 m, 75 kg body, I about 0.144 kg m^2
    assert s.inertia == pytest.approx(0.144, abs=0.001)
    with pytest.raises(ArgumentError, match="mass"):
        Segment(mass=-1.0, length=0.4, com=0.4, gyration=0.3)


def test_rms_deg_against_hand_values():
    err = np.radians(np.array([[1.0, 3.0], [-1.0, 4.0]]))
    assert rms_deg(err) == pytest.approx([1.0, math.sqrt(12.5)])


def test_trial_recorder_grid_and_rms():
    rec = TrialRecorder(n_steps=8, grid_every=4)
    rec.begin(3)
    for n in range(1, 9):
        q = np.zeros(6)
        ref = np.array([0.0, math.radians(n), 0.0])  # knee error = n degrees after step n
        rec.record(q, q, q, ref, np.zeros(3), np.zeros(6), np.zeros(3), np.zeros(2), 1e-4 * n, 0.0, n % 2)
    trial = rec.finish(None)
    assert trial["iteration"] == 3 and trial["completed"] and trial["steps"] == 8
    assert trial["grid"].tolist() == [3, 7]  # the states after steps 4 and 8
    assert trial["rms_deg"] == pytest.approx(math.sqrt((4**2 + 8**2) / 2))
    assert trial["max_loop_error"] == pytest.approx(8e-4)
    assert trial["actions_clipped"] == 4
    assert trial["error"].shape == (8, 3)


def test_repetitive_and_non_repetitive_streams():
    streams = DisturbanceStreams((TorqueNoise(std_nm=1.0, repetitive=True), TorqueNoise(std_nm=1.0)), root_seed=7)
    (_, rep1), (_, new1) = streams.next_iteration(10)
    (_, rep2), (_, new2) = streams.next_iteration(10)
    assert np.array_equal(rep1, rep2)
    assert not np.array_equal(new1, new2)
    assert not np.array_equal(rep1, new1)


def test_streams_do_not_depend_on_other_disturbances():
    alone = DisturbanceStreams((TorqueNoise(std_nm=1.0),), root_seed=3).next_iteration(5)[0][1]
    mixed = DisturbanceStreams((SensorNoise(std_rad=0.01), TorqueNoise(std_nm=1.0), InitialStateError(std_rad=0.01)),
                               root_seed=3).next_iteration(5)[1][1]
    assert np.array_equal(alone, mixed)
    other_seed = DisturbanceStreams((TorqueNoise(std_nm=1.0),), root_seed=4).next_iteration(5)[0][1]
    assert not np.array_equal(alone, other_seed)


def test_noise_levels_and_shapes():
    rng = np.random.default_rng(0)
    torque = TorqueNoise(std_nm=2.0).sample(rng, 20000)
    assert torque.shape == (20000, 3)
    assert torque.std() == pytest.approx(2.0, rel=0.02)
    assert SensorNoise(std_rad=0.01).sample(rng, 10).shape == (11, 6)
    assert InitialStateError(std_rad=0.01).sample(rng, 10).shape == (6,)
    assert not TorqueNoise().active and TorqueNoise(std_nm=0.1).active
    for bad in (-1.0, float("nan"), float("inf")):
        with pytest.raises(ArgumentError, match="std_nm"):
            TorqueNoise(std_nm=bad)


def test_parameter_mismatch_scales_segments():
    factors = ParameterMismatch(mass_std=0.1, length_std=0.05).sample(np.random.default_rng(1), 0)
    assert factors.shape == (2, 2, 3) and np.all((factors >= 0.5) & (factors <= 1.5))
    nominal = BRHLParams()
    plant = ParameterMismatch.apply(nominal, factors)
    assert plant.artificial.thigh.mass == pytest.approx(nominal.artificial.thigh.mass * factors[0, 0, 0])
    assert plant.bionic.shank.length == pytest.approx(nominal.bionic.shank.length * factors[1, 1, 1])
    assert plant.bionic.fourbar == nominal.bionic.fourbar
    assert ParameterMismatch().repetitive  # the plant of one experiment by default


def test_master_gains():
    g = MasterGains(natural_frequency_hz=5.0, damping_ratio=0.7)
    w = 2 * math.pi * 5.0
    assert g.kp == pytest.approx(w**2) and g.kd == pytest.approx(2 * 0.7 * w)
    with pytest.raises(ArgumentError, match="natural_frequency_hz"):
        MasterGains(natural_frequency_hz=0.0)


def test_slave_reference_delays_the_master():
    gait = GaitReference.from_name_or_path("winter", 0.8)
    ref = SlaveReference(gait, 0.005, 160, delay_steps=80, mode="master", preview=10)
    assert np.allclose(ref.q[0], gait.angles(-0.4))
    ref.record_master(0, np.array([1.0, 2.0, 3.0]), np.zeros(3))
    assert ref.q[80].tolist() == [1.0, 2.0, 3.0]
    assert np.allclose(ref.q[79], gait.angles(79 * 0.005 - 0.4))
    ref.begin_trial()
    assert np.allclose(ref.q[80], gait.angles(0.0))
    planned = SlaveReference(gait, 0.005, 160, delay_steps=80, mode="planned", preview=10)
    planned.record_master(0, np.array([1.0, 2.0, 3.0]), np.zeros(3))
    assert np.allclose(planned.q[80], gait.angles(0.0))
    with pytest.raises(ArgumentError, match="delay"):
        SlaveReference(gait, 0.005, 160, delay_steps=5, mode="master", preview=10)
