"""Recorded trajectories stay bit-identical: optimisations of the hot path must not change results.

The reference was recorded on this project's CI machine (x86-64, an AMD EPYC, PyBullet 3.2.7); another
CPU model or PyBullet build may differ in the last bits, and there the comparison is skipped.
"""

from __future__ import annotations

import numpy as np
import pytest
from trajectory import PATH, record, versions

pytestmark = pytest.mark.regression


@pytest.fixture(scope="module")
def recorded():
    expected = np.load(PATH)
    if not np.array_equal(expected["versions"], versions()):
        pytest.skip(f"recorded with {expected['versions'].tolist()}, this is {versions().tolist()}")
    return expected, record()


def test_recorded_trajectory_is_bit_identical(recorded):
    expected, got = recorded
    assert set(got) == set(expected.files) - {"versions"}
    for key in got:
        assert got[key].dtype == expected[key].dtype, key
        assert np.array_equal(got[key], expected[key]), key


def test_recording_exercises_clipping_and_both_actuation_modes(recorded):
    expected, _ = recorded
    for run in ("noise", "all"):
        assert expected[f"{run}/action_clipped"].sum() > 0, run
        assert expected[f"{run}/trial_completed"].all(), run
    assert expected["noise/obs"].shape[1] == expected["all/obs"].shape[1] == 32
    assert expected["all/trial_action"].shape[-1] == 6 and expected["noise/trial_action"].shape[-1] == 3
