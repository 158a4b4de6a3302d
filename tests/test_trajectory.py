"""A recorded trajectory stays bit-identical: optimisations of the hot path must not change results.

The reference was recorded on this project's CI machine (x86-64, PyBullet 3.2.7); another CPU or
PyBullet build may differ in the last bits.
"""

from __future__ import annotations

import numpy as np
import pytest
from trajectory import PATH, record, versions


def test_recorded_trajectory_is_bit_identical():
    expected = np.load(PATH)
    if not np.array_equal(expected["versions"], versions()):
        pytest.skip(f"recorded with {expected['versions'].tolist()}, this is {versions().tolist()}")
    got = record()
    assert set(got) == set(expected.files) - {"versions"}
    for key in got:
        assert np.array_equal(got[key], expected[key]), key
