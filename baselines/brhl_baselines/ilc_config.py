"""The configuration of the paper's ILC law (Eq. 2): its gains, their units and validation, the paper's gains.

The law itself is :class:`brhl_baselines.ilc.OpenClosedILC`; this module holds what describes it and
imports no environment (neither ``brhl_gym``'s simulator nor PyBullet), so that the lifted model
(:mod:`brhl_baselines.lifted`) and the law can both build on it.

Units: G and G' in N m per degree of error (the paper's Gamma = 1 and Gamma' = 25 read in these units),
Gd and G'd in N m s per degree. Each gain is a scalar, three diagonal values (hip, knee, ankle) or a
symmetric positive definite 3 x 3 matrix; a zero gain switches its term off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from brhl_gym.errors import ArgumentError, expect

DEG_PER_RAD = 180.0 / math.pi
"""Degrees per radian: a gain per degree times this is the gain per radian."""
INITIAL_INPUTS = ("zero", "model")
"""Allowed ``ILCConfig.initial_input``: u_0 = 0, or the nominal model's feed-forward along the reference."""


def gain_matrix(name: str, value) -> np.ndarray:
    """A gain as a 3 x 3 matrix: zero, or symmetric positive definite (else ArgumentError naming ``name``)."""
    try:
        g = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ArgumentError(f"{name} must be a number, 3 numbers or a 3 x 3 matrix; got {value!r}") from exc
    if not np.all(np.isfinite(g)):
        raise ArgumentError(f"{name} must be finite; got {np.asarray(value).tolist()}")
    if g.ndim == 0:
        g = g * np.eye(3)
    elif g.shape == (3,):
        g = np.diag(g)
    if g.shape != (3, 3):
        raise ArgumentError(f"{name} must be a number, 3 numbers or a 3 x 3 matrix; got shape {g.shape}")
    if not np.allclose(g, g.T, rtol=1e-10, atol=1e-12):
        raise ArgumentError(f"{name} must be symmetric; got {g.tolist()}")
    if np.any(g != 0) and np.linalg.eigvalsh(g).min() <= 0:
        raise ArgumentError(f"{name} must be positive definite (or zero); got eigenvalues "
                            f"{np.linalg.eigvalsh(g).round(6).tolist()}")
    return g


@dataclass(frozen=True)
class ILCConfig:
    """The gains and options of :class:`OpenClosedILC`; the law is in :mod:`brhl_baselines.ilc`.

    Attributes:
        gamma: G, current-cycle P gain (N m/deg).
        gamma_prime: G', previous-cycle P gain (N m/deg).
        gamma_d: Gd, current-cycle D gain (N m s/deg).
        gamma_prime_d: G'd, previous-cycle D gain: PD-type learning (N m s/deg).
        lead: m, steps by which the previous trial's error leads the input.
        q_filter_hz: cutoff of the zero-phase Butterworth Q-filter (Hz), or None for Q = I. The filter runs
            forwards and backwards over the trial with even (mirror) padding, so that it does not amplify
            near the trial's ends (odd padding gives |Q| up to 2.2 at 4 Hz).
        q_filter_order: order of that filter (applied forwards and backwards).
        accumulate_feedback: learn from the whole applied input (Eq. 2, current-cycle architecture) or from
            the learned part only (parallel architecture).
        saturation: bound of the learned input as a fraction of the torque limits, or None.
        initial_input: the first trial's feed-forward f_1: ``"zero"`` (u_0 = 0) or ``"model"`` (the nominal
            lumped model's torques along the reference, :func:`brhl_baselines.feedback.model_feedforward`).
    """

    gamma: float | tuple = 0.0
    gamma_prime: float | tuple = 0.0
    gamma_d: float | tuple = 0.0
    gamma_prime_d: float | tuple = 0.0
    lead: int = 0
    q_filter_hz: float | None = None
    q_filter_order: int = 2
    accumulate_feedback: bool = True
    saturation: float | None = None
    initial_input: str = "zero"

    @classmethod
    def from_dict(cls, data: dict) -> ILCConfig:
        """The configuration of a JSON dict (lists become tuples)."""
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})

    def __post_init__(self) -> None:
        """Validate every field."""
        for name in ("gamma", "gamma_prime", "gamma_d", "gamma_prime_d"):
            gain_matrix(name, getattr(self, name))
        expect(isinstance(self.lead, int) and self.lead >= 0, "lead", self.lead, "a non-negative number of steps")
        q = self.q_filter_hz
        expect(q is None or (isinstance(q, int | float) and math.isfinite(q) and q > 0),
               "q_filter_hz", self.q_filter_hz, "None or a positive cutoff in Hz")
        expect(isinstance(self.q_filter_order, int) and self.q_filter_order >= 1, "q_filter_order",
               self.q_filter_order, "a positive integer")
        expect(self.saturation is None or (math.isfinite(self.saturation) and self.saturation > 0),
               "saturation", self.saturation, "None or a positive fraction of the torque limits")
        expect(self.initial_input in INITIAL_INPUTS, "initial_input", self.initial_input,
               f"one of {list(INITIAL_INPUTS)}")


PAPER = ILCConfig(gamma=1.0, gamma_prime=25.0)
"""The paper's gains (Section 4): Gamma = 1, Gamma' = 25, every robust option off."""
