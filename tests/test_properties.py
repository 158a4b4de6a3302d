"""Property-based tests (hypothesis): the ILC law, the gait loader, the aggregation, and an action fuzz."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from toy import GAIN, ToyLiftedEnv, per_degree, run_exact

from brhl_baselines.ilc import ClosedLoopILC, OpenClosedILC, OpenLoopILC
from brhl_baselines.ilc_config import ILCConfig
from brhl_benchmarks.metrics import iqm, iterations_to, max_rise, summary
from brhl_gym.errors import ActionError, GaitFileError, TrialOverError
from brhl_gym.gait import GaitReference, load_gait_csv

pytestmark = pytest.mark.unit

FAST = settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

gains = st.one_of(st.just(0.0), st.floats(1e-3, 1.8))  # b * gamma_r per joint (subnormal gains are refused)
configs = st.builds(
    lambda fb, lr, lead, q, acc: ILCConfig(gamma=per_degree(fb), gamma_prime=per_degree(lr), lead=lead,
                                           q_filter_hz=q, accumulate_feedback=acc),
    st.sampled_from([0.0, 0.2, 0.5]), gains, st.integers(0, 3), st.sampled_from([None, 20.0, 40.0]), st.booleans())


def _errors(controller, amplitude, iterations=3):
    env = ToyLiftedEnv(obs_dtype=np.float64, amplitude=amplitude)
    return np.array([t["error"] for t in run_exact(controller, env, iterations)])


@FAST
@given(configs, st.floats(-3.0, 3.0).filter(lambda c: abs(c) > 1e-3))
def test_ilc_is_linear_in_the_reference_on_a_linear_plant(config, c):
    base = np.array([0.05, 0.08, 0.1])
    e1 = _errors(OpenClosedILC(config, (100.0,) * 3, 0.005, 40), base)
    ec = _errors(OpenClosedILC(config, (100.0,) * 3, 0.005, 40), c * base)
    np.testing.assert_allclose(ec, c * e1, rtol=1e-9, atol=1e-12)


@FAST
@given(configs)
def test_open_and_closed_loop_ilc_are_the_special_cases(config):
    amp = np.array([0.05, 0.08, 0.1])
    args = ((100.0,) * 3, 0.005, 40)
    np.testing.assert_array_equal(
        _errors(OpenLoopILC(config, *args), amp),
        _errors(OpenClosedILC(dataclasses.replace(config, gamma=0.0, gamma_d=0.0), *args), amp))
    np.testing.assert_array_equal(
        _errors(ClosedLoopILC(config, *args), amp),
        _errors(OpenClosedILC(dataclasses.replace(config, gamma_prime=0.0, gamma_prime_d=0.0), *args), amp))


@FAST
@given(st.floats(0.05, 1.95))
def test_open_loop_ilc_contracts_every_sample_by_one_minus_b_gamma(x):
    cfg = ILCConfig(gamma_prime=per_degree(x), lead=1)
    e = _errors(OpenLoopILC(cfg, (100.0,) * 3, 0.005, 40), np.array([0.05, 0.08, 0.1]), iterations=3)
    np.testing.assert_allclose(e[1], (1 - x) * e[0], rtol=1e-9, atol=1e-14)
    np.testing.assert_allclose(e[2], (1 - x) ** 2 * e[0], rtol=1e-8, atol=1e-14)
    assert GAIN.shape == (3,)


angles = st.lists(st.floats(-90.0, 90.0, allow_nan=False), min_size=9, max_size=30)


@FAST
@given(angles, st.integers(0, 2**31 - 1))
def test_gait_loader_round_trip_and_interpolation(tmp_path, values, seed):
    rng = np.random.default_rng(seed)
    n = len(values)
    pct = np.linspace(0.0, 100.0, n)
    table = np.column_stack([pct, values, rng.uniform(-60, 60, n), rng.uniform(-30, 30, n)])
    table[0, 1:] = table[-1, 1:]  # a closed stride
    table[n // 2, 1] = 45.0  # clearly degrees
    path = tmp_path / f"g{seed}.csv"
    rows = [",".join(repr(float(v)) for v in row) for row in table]
    lines = ["gait_pct,hip_flex_deg,knee_flex_deg,ankle_dorsi_deg", *rows]
    path.write_text("\n".join(lines) + "\n")
    loaded = load_gait_csv(path)
    np.testing.assert_array_equal(loaded.percent, table[:, 0])
    np.testing.assert_array_equal(loaded.angles_deg, table[:, 1:])
    ref = GaitReference(loaded, 0.8)
    np.testing.assert_allclose(np.degrees(ref.angles(pct[1:-1] / 100 * 0.8)), table[1:-1, 1:], atol=1e-7)


@FAST
@given(st.lists(st.floats(0.0, 100.0), min_size=9, max_size=20, unique=True))
def test_gait_loader_refuses_non_increasing_percent(tmp_path, pct):
    if sorted(pct) == pct:
        pct = pct[::-1]
    rows = [f"{p!r},{10.0 + i},{20.0 + i},{5.0}" for i, p in enumerate(pct)]
    path = tmp_path / "bad.csv"
    path.write_text("gait_pct,hip_flex_deg,knee_flex_deg,ankle_dorsi_deg\n" + "\n".join(rows) + "\n")
    with pytest.raises(GaitFileError):
        load_gait_csv(path)


curves = st.lists(st.floats(0.01, 50.0), min_size=1, max_size=40)


@settings(max_examples=100, deadline=None)
@given(curves)
def test_aggregation_invariants(curve):
    k = iterations_to(curve)
    assert k is None or (curve[k - 1] < 2.0 and all(v >= 2.0 for v in curve[:k - 1]))
    assert max_rise(curve) >= 0.0
    assert max_rise(sorted(curve, reverse=True)) == 0.0
    assert min(curve) - 1e-9 <= iqm(curve) <= max(curve) + 1e-9
    s = summary(curve)
    assert s["mean"] == pytest.approx(float(np.mean(curve))) and s["ci95"][0] <= s["ci95"][1] + 1e-12


@pytest.fixture(scope="module")
def fuzz_env():
    env = gym.make("BRHL/Track-v0").unwrapped
    yield env
    env.close()


bad = st.sampled_from([np.nan, np.inf, -np.inf])
actions = st.one_of(
    st.lists(st.floats(-1e6, 1e6), min_size=3, max_size=3).map(np.array),  # valid shape, any size: clipped
    st.lists(st.floats(-2.0, 2.0), min_size=0, max_size=6).filter(lambda a: len(a) != 3).map(np.array),
    st.tuples(st.floats(-1.0, 1.0), bad, st.floats(-1.0, 1.0)).map(np.array),
    st.just("not an action"), st.just(None), st.just(np.zeros((3, 1))),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(actions, min_size=1, max_size=40), st.integers(0, 3))
def test_action_fuzz_raises_only_documented_errors(fuzz_env, sequence, seed):
    env = fuzz_env
    env.reset(seed=seed)
    for action in sequence:
        try:
            obs, reward, terminated, truncated, info = env.step(action)
        except ActionError:
            continue
        except TrialOverError:
            env.reset()
            continue
        assert env.observation_space.contains(obs) and np.isfinite(reward)
        if terminated or truncated:
            env.reset()
