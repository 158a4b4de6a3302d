"""A recorded trajectory stays bit-identical: optimisations of the hot path must not change results.

The reference was recorded on this project's CI machine (x86-64, PyBullet 3.2.7); another CPU or
PyBullet build may differ in the last bits.
"""

from __future__ import annotations

import numpy as np
from trajectory import PATH, record


def test_recorded_trajectory_is_bit_identical():
    expected = np.load(PATH)
    got = record()
    assert set(got) == set(expected.files)
    for key in expected.files:
        assert np.array_equal(got[key], expected[key]), key
