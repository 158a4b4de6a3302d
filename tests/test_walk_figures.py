"""The walking figures' cuts: touchdowns after a swing, cycles resampled on the % of the cycle."""

from __future__ import annotations

import numpy as np
import pytest
from studies import load

pytestmark = pytest.mark.unit

wf = load("walk/walk_figures")


def test_a_touchdown_follows_a_swing_and_a_bounce_is_none() -> None:
    stance = [0] * 5 + [1] * 3 + [0] * 2 + [1] * 10 + [0] * 6 + [1] * 4  # touch, bounce, stance, swing, touch
    assert wf.touchdowns(np.array(stance), min_swing=4).tolist() == [5, 26]
    assert wf.touchdowns(np.array(stance), min_swing=1).tolist() == [5, 10, 26]
    assert wf.touchdowns(np.ones(10), min_swing=1).tolist() == []


def test_cycles_are_cut_at_their_starts_and_resampled_on_the_percent_grid() -> None:
    values = np.arange(30, dtype=float)[:, None] * np.array([[1.0, -1.0]])  # a ramp, two feet
    cut = wf.cycles(values, np.array([0, 10, 30]))
    assert cut.shape == (2, len(wf.CYCLE), 2)
    # cycle 1 is steps 0-9 over 0-90 %; cycle 2 steps 10-29 over 0-95 %; held at the last step after
    assert cut[0, 0, 0] == 0.0 and cut[0, np.searchsorted(wf.CYCLE, 50.0), 0] == pytest.approx(5.0)
    assert cut[1, 0, 0] == 10.0 and cut[1, np.searchsorted(wf.CYCLE, 50.0), 1] == pytest.approx(-20.0)
    assert cut[1, -1, 0] == 29.0
