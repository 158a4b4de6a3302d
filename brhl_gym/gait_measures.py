"""Gait-lab measures of one stride from its recorded arrays: loading, clearance, symmetry, cost of transport.

Pure functions on arrays, used by ``BRHL/Walk-v0`` for its trial record (:mod:`brhl_gym.envs.walk`):

- :func:`impact_and_loading`: the impact peak (the largest vertical ground reaction within
  :data:`IMPACT_WINDOW` of a touchdown, in body weights) and the loading rate (the mean slope from 20 % to
  80 % of that peak, body weights per second), at the resolution the forces are given in (the physics step);
- :func:`minimum_toe_clearance`: the lowest height of the toe (the ball of the foot) over the middle half
  of the longest swing;
- :func:`knee_function`: a knee's peak swing flexion, its angle at heel strike and its stance flexion;
- :func:`step_lengths` and :func:`symmetry_index`: the step length of each leg at its touchdown and the
  symmetry index 100 |a - b| / ((a + b) / 2) (%) of a measure of the two legs (the symmetry index of
  Robinson et al. 1987, *Arch Phys Med Rehabil*; recalled, not re-read);
- :func:`saturated_sign_flips`: torque reversals from one limit towards the other between consecutive
  control steps (a control-rate limit cycle);
- :func:`positive_work` and :func:`cost_of_transport`: the joints' positive mechanical work over the stride
  and the mechanical cost of transport W+ / (m g d), by which Collins et al. 2005 (*Science*; recalled)
  compare walking robots and people.

A measure that a stride cannot give takes the value that says so without a NaN (so that equal records
compare equal, as Gymnasium's determinism checks need): no touchdown, an impact peak and a loading rate
of 0 and a step length of 0; no swing, a toe clearance of 0 (the foot never left the ground); no forward
progress, an infinite cost of transport; an undefined symmetry (legs of opposite sign), infinite.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

IMPACT_WINDOW = 0.05
"""s after a touchdown within which the impact peak is sought (the heel-strike transient of human walking
lasts some tens of milliseconds; Whittle 1999, *Gait & Posture*; recalled, not re-read)."""


def touchdowns(force: np.ndarray) -> np.ndarray:
    """Indices where a foot's vertical force (n,) turns positive after a sample at zero or below."""
    loaded = np.asarray(force, dtype=float) > 0.0
    return np.flatnonzero(loaded[1:] & ~loaded[:-1]) + 1


def impact_and_loading(force: np.ndarray, dt: float, weight: float) -> tuple[float, float]:
    """(impact peak in body weights, loading rate in body weights per s) of one foot's vertical force (n,) N.

    Over every touchdown in the record (the largest of each); 0 for both where the foot never touches
    down within it. ``dt``: the samples' spacing (s); ``weight``: the body weight the ground carries (N).
    """
    force = np.asarray(force, dtype=float)
    window = max(1, round(IMPACT_WINDOW / dt))
    peak = rate = 0.0
    for start in touchdowns(force):
        segment = force[start:start + window]
        top = int(np.argmax(segment))
        p = float(segment[top])
        rising = segment[:top + 1]
        t20 = int(np.argmax(rising >= 0.2 * p))
        t80 = int(np.argmax(rising >= 0.8 * p))
        slope = 0.6 * p / (max(t80 - t20, 1) * dt)
        peak, rate = max(peak, p), max(rate, slope)
    return peak / weight, rate / weight


def longest_run(mask: np.ndarray) -> tuple[int, int]:
    """(length, first index) of the longest run of true samples in ``mask`` (the later of equal ones), or (0, 0)."""
    best, start = (0, 0), None
    for i, s in enumerate([*np.asarray(mask, dtype=bool), False]):
        if s and start is None:
            start = i
        elif not s and start is not None:
            best = max(best, (i - start, start))
            start = None
    return best


def minimum_toe_clearance(toe_height: np.ndarray, stance: np.ndarray, min_samples: int = 4) -> float:
    """The lowest toe height (m) over the middle half of the longest run of swing samples; 0 without one.

    Args:
        toe_height: (n,) the toe's lowest point above the ground (m).
        stance: (n,) whether the foot bore load.
        min_samples: the shortest swing counted.
    """
    length, first = longest_run(~np.asarray(stance, dtype=bool))
    if length < min_samples:
        return 0.0
    middle = np.asarray(toe_height, dtype=float)[first + length // 4:first + length - length // 4]
    return float(middle.min())


def knee_function(knee: np.ndarray, stance: np.ndarray, min_samples: int = 4) -> tuple[float, float, float]:
    """(peak swing flexion, knee angle at heel strike, stance flexion) of one knee over a stride (its angle's unit).

    The functional measures of a prosthetic knee (what a semi-active knee's controller is set for):

    - peak swing flexion: the largest knee angle over the longest run of swing samples;
    - at heel strike: the angle at the first sample of the longest run of stance samples (a leg whose stance
      opens the stride gives its start state, which is its heel strike);
    - stance flexion: the largest angle over the first half of that stance run (weight acceptance).

    Each is 0 where the stride has no swing (or stance) of ``min_samples``. ``knee``: (n,) flexion angles;
    ``stance``: (n,) whether the foot bore load.
    """
    knee = np.asarray(knee, dtype=float)
    stance = np.asarray(stance, dtype=bool)
    swing_length, swing_first = longest_run(~stance)
    peak = float(knee[swing_first:swing_first + swing_length].max()) if swing_length >= min_samples else 0.0
    length, first = longest_run(stance)
    if length < min_samples:
        return peak, 0.0, 0.0
    return peak, float(knee[first]), float(knee[first:first + max(1, length // 2)].max())


def step_lengths(heel_x: np.ndarray, stance: np.ndarray) -> tuple[float, float]:
    """Each leg's step length (m) at its first touchdown in the record: its heel's x minus the other heel's.

    Args:
        heel_x: (n, 2) the heels' forward positions (m), artificial then bionic.
        stance: (n, 2) whether each foot bore load.

    0 for a leg that does not touch down within the record.
    """
    heel_x, stance = np.asarray(heel_x, dtype=float), np.asarray(stance, dtype=float)
    out = []
    for leg in (0, 1):
        down = touchdowns(stance[:, leg])
        out.append(float(heel_x[down[0], leg] - heel_x[down[0], 1 - leg]) if down.size else 0.0)
    return out[0], out[1]


def symmetry_index(a: float, b: float) -> float:
    """100 |a - b| / ((a + b) / 2), in %: 0 for equal legs; infinite for unequal ones whose mean is not positive."""
    mean = 0.5 * (a + b)
    if a == b:
        return 0.0
    return 100.0 * abs(a - b) / mean if mean > 0 else math.inf


def positive_work(torque: np.ndarray, q: np.ndarray, q_start: np.ndarray, joints: Sequence[int]) -> float:
    """The positive mechanical work (J) of ``joints`` over a record: sum of max(0, tau[n] (q[n] - q[n-1])).

    Args:
        torque: (n, J) the torque held over each step (N m).
        q: (n, J) the angles after each step (rad), in the torques' coordinates.
        q_start: (J,) the angles before the first step.
        joints: the columns counted.
    """
    q = np.vstack([np.asarray(q_start, dtype=float)[None, :], np.asarray(q, dtype=float)])
    power = np.asarray(torque, dtype=float)[:, joints] * np.diff(q[:, joints], axis=0)
    return float(np.clip(power, 0.0, None).sum())


def saturated_sign_flips(torque: np.ndarray, limit: float, saturated: float = 0.95) -> int:
    """Control-rate limit cycling of one joint's torque (n,): steps whose torque reverses against the last one.

    Counted where the sign changes, the change exceeds ``limit`` and one of the two torques is at
    ``saturated`` x ``limit`` or beyond: a bang-bang flip that no gait asks for.
    """
    tau = np.asarray(torque, dtype=float)
    before, after = tau[:-1], tau[1:]
    flips = (np.sign(before) * np.sign(after) < 0) & (np.abs(after - before) > limit) & (
        np.maximum(np.abs(before), np.abs(after)) >= saturated * limit)
    return int(flips.sum())


def cost_of_transport(work: float, mass: float, distance: float, gravity: float = 9.81) -> float:
    """The mechanical cost of transport W+ / (m g d) (1); infinite for a distance that is not positive."""
    return float(work / (mass * gravity * distance)) if distance > 0 else math.inf


__all__ = ["IMPACT_WINDOW", "cost_of_transport", "impact_and_loading", "minimum_toe_clearance", "positive_work",
           "saturated_sign_flips", "step_lengths", "symmetry_index", "touchdowns"]
