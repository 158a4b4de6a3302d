"""The automatic gain design of the paper's law, on a lifted double-integrator plant (three joints)."""

from __future__ import annotations

import numpy as np
import pytest

from brhl_baselines.gain_design import config_of, design_one, joint_shape, start_point
from brhl_baselines.lifted import LiftedILC, LiftedModel

pytestmark = pytest.mark.unit

N, TS = 30, 0.005
INERTIA = np.array([0.2, 0.05, 0.01])  # kg m^2: three joints of decreasing inertia


def double_integrator() -> LiftedModel:
    """Torque-driven joints under zero-order hold: Markov parameters Ts^2 (2j - 1) / (2 J), j = 1, 2, ..."""
    p, pv = np.zeros((3 * N, 3 * N)), np.zeros((3 * N, 3 * N))
    for t in range(N):
        for k in range(t + 1):
            for j in range(3):
                p[3 * t + j, 3 * k + j] = TS**2 * (2 * (t - k) + 1) / (2 * INERTIA[j])
                pv[3 * t + j, 3 * k + j] = TS / INERTIA[j]
    time = np.arange(1, N + 1) * TS
    w = 2 * np.pi / (N * TS)
    amplitude = [0.1, 0.2, 0.05]
    r, rv = np.outer(np.sin(w * time), amplitude), np.outer(w * np.cos(w * time), amplitude)
    zeros = np.zeros((N, 3))
    return LiftedModel(p=p, pv=pv, u0=zeros, y0=zeros, v0=zeros, r=r, rv=rv, control_dt=TS, grid=np.arange(3, N, 4))


def test_joint_shape_is_the_inertia_ratio() -> None:
    np.testing.assert_allclose(joint_shape(double_integrator()), INERTIA / INERTIA[0], rtol=1e-12)


def test_design_converges_on_the_model_and_beats_its_start() -> None:
    model = double_integrator()
    design = design_one(model, lead=1, q_filter_hz=None, start_kp_hip=0.5, iterations=8, max_evaluations=150)
    assert design is not None
    lifted = LiftedILC(model, design.config)
    assert lifted.inner_loop_stable() and lifted.error_map().spectral_radius < 1.0
    curve = np.array(design.predicted_rms_deg)
    np.testing.assert_allclose(curve, lifted.predict_rms(8), rtol=1e-12)  # the prediction is of the rounded gains
    start = LiftedILC(model, config_of(start_point(model, 0.5), 1, None)).predict_rms(8)
    assert np.mean(np.log(curve)) < np.mean(np.log(start)) - 1.0  # the objective: mean log E_k, lower by e
    assert curve.max() < start.min()
    assert design.contraction == pytest.approx((curve[-1] / curve[0]) ** (1 / 7))
    assert design.config.accumulate_feedback is False and design.config.lead == 1
