"""Gait variants: a reference gait time-warped within its cycle and reshaped joint by joint.

A variant of a base gait b(t) of period T (:class:`~brhl_gym.gait.GaitReference`) keeps the period and
the cycle's start, and changes when and how far each joint moves:

- **time warp.** The phase phi = t / T runs through the cycle at a varying rate,
  psi(phi) = phi + sum_h c_h (sin(2 pi h phi + p_h) - sin(p_h)) / (2 pi h), so that
  psi'(phi) = 1 + sum_h c_h cos(2 pi h phi + p_h). With sum_h |c_h| < 1 (the warp's *strength*) the
  rate stays positive: psi is smooth, strictly increasing, psi(0) = 0 and psi(phi + 1) = psi(phi) + 1,
  so the warped gait is as smooth and as periodic as the base and starts from the same posture. The
  strength bounds the local change of cadence: at strength 0.2 a part of the cycle runs up to 20 %
  faster or slower than in the base gait.
- **reshaping.** Each joint's excursion about its anchor is scaled by an amplitude factor A_j > 0 and
  shifted by an offset o_j: w_j = a_j + A_j (b_j - a_j) + o_j. The anchor is the cycle mean for the hip
  and the ankle, and the cycle minimum (full extension) for the knee (:data:`ANCHORS`), so a larger knee
  amplitude flexes the knee further in swing rather than hyperextending it in stance.

The variant's angles are w(t) = reshape(b(T psi(t / T))), with the chain rule for the derivatives:
w' = A b'(tau) psi', w'' = A (b''(tau) psi'^2 + b'(tau) psi'' / T), tau = T psi(t / T). A warp only
reparametrizes the cycle, so each joint's range is the reshaped range of the base
(:func:`variant_range`): a variant family can be checked against the joint limits before anything is
drawn from it.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

from brhl_gym.errors import expect, is_real
from brhl_gym.gait import JOINTS, GaitReference

ANCHORS = ("mean", "min", "mean")
"""What each joint's amplitude scales about (hip, knee, ankle): its cycle mean or its cycle minimum."""
MAX_WARP = 0.9
"""The largest warp strength sum_h |c_h| allowed: the cycle's rate stays at least 10 % of the base's."""
RANGE_SAMPLES = 2000
"""Points per cycle on which a base gait's mean, minimum and maximum are taken."""


def warp_phase(phi: np.ndarray, rates: tuple[float, ...], phases: tuple[float, ...]
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The warped phase psi(phi) and its first two derivatives d psi / d phi, d^2 psi / d phi^2.

    Args:
        phi: phases (cycles; not reduced modulo 1).
        rates: c_h, the rate deviation of harmonic h = 1, 2, ...
        phases: p_h (rad), one per harmonic.

    Returns:
        psi, psi', psi'' at ``phi``, each of its shape.
    """
    phi = np.asarray(phi, dtype=float)
    psi, d1, d2 = phi.copy(), np.ones_like(phi), np.zeros_like(phi)
    for h, (c, p) in enumerate(zip(rates, phases, strict=True), start=1):
        w = 2.0 * math.pi * h
        arg = w * phi + p
        psi += c * (np.sin(arg) - math.sin(p)) / w
        d1 += c * np.cos(arg)
        d2 -= c * w * np.sin(arg)
    return psi, d1, d2


@dataclass(frozen=True)
class GaitVariant:
    """One variant's numbers (see the module docstring); the identity by default.

    Attributes:
        rates: c_h, the time warp's rate deviation per harmonic h = 1, 2, ... (sum of magnitudes < 0.9).
        phases: p_h (rad), one per harmonic.
        amplitude: A_j, the excursion's factor per joint (hip, knee, ankle), > 0.
        offset_rad: o_j, the shift per joint (rad).
    """

    rates: tuple[float, ...] = ()
    phases: tuple[float, ...] = ()
    amplitude: tuple[float, float, float] = (1.0, 1.0, 1.0)
    offset_rad: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        """Store plain float tuples and check them."""
        for name in ("rates", "phases", "amplitude", "offset_rad"):
            value = getattr(self, name)
            expect(isinstance(value, tuple | list) and all(is_real(v) for v in value), name, value,
                   "a tuple of finite numbers")
            object.__setattr__(self, name, tuple(float(v) for v in value))
        expect(len(self.phases) == len(self.rates), "phases", self.phases,
               f"one phase per warp harmonic ({len(self.rates)})")
        expect(sum(map(abs, self.rates)) <= MAX_WARP, "rates", self.rates,
               f"rate deviations whose magnitudes sum to at most {MAX_WARP} (a strictly increasing warp)")
        expect(len(self.amplitude) == 3 and min(self.amplitude) > 0, "amplitude", self.amplitude,
               "three positive factors (hip, knee, ankle)")
        expect(len(self.offset_rad) == 3, "offset_rad", self.offset_rad, "three offsets in rad (hip, knee, ankle)")

    @property
    def warped(self) -> bool:
        """Whether the cycle's timing changes."""
        return any(c != 0.0 for c in self.rates)

    @property
    def reshaped(self) -> bool:
        """Whether any joint's amplitude or offset changes."""
        return self.amplitude != (1.0, 1.0, 1.0) or self.offset_rad != (0.0, 0.0, 0.0)

    @property
    def strength(self) -> float:
        """sum_h |c_h|: the largest relative change of the cycle's rate."""
        return float(sum(map(abs, self.rates)))

    def describe(self) -> str:
        """One line: the warp's strength, the amplitudes and the offsets (deg)."""
        amp = ", ".join(f"{a:.3f}" for a in self.amplitude)
        off = ", ".join(f"{math.degrees(o):+.2f}" for o in self.offset_rad)
        return f"warp {self.strength:.3f}, amplitude ({amp}), offset ({off}) deg"


def base_statistics(base: GaitReference) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean, minimum and maximum (rad, 3 each) of ``base``'s angles over one cycle (:data:`RANGE_SAMPLES`)."""
    angles = base.angles(np.arange(RANGE_SAMPLES) * base.period / RANGE_SAMPLES)
    return angles.mean(axis=0), angles.min(axis=0), angles.max(axis=0)


def anchors(base: GaitReference) -> np.ndarray:
    """a_j (rad, 3): each joint's anchor of :data:`ANCHORS` for ``base``."""
    mean, low, _ = base_statistics(base)
    return np.array([mean[j] if kind == "mean" else low[j] for j, kind in enumerate(ANCHORS)])


def variant_range(base: GaitReference, amplitude: tuple[float, float, float],
                  offset_rad: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The lowest and highest angle (rad, 3 each) of a variant of ``base``: the warp does not change them."""
    mean, low, high = base_statistics(base)
    a = np.array([mean[j] if kind == "mean" else low[j] for j, kind in enumerate(ANCHORS)])
    amp, off = np.asarray(amplitude, dtype=float), np.asarray(offset_rad, dtype=float)
    return a + amp * (low - a) + off, a + amp * (high - a) + off


class VariantGait(GaitReference):
    """A :class:`GaitReference` that is ``variant`` applied to ``base`` (see the module docstring).

    The identity variant returns the base's values bit for bit.

    Args:
        base: the gait it varies (its period is the variant's).
        variant: the time warp and the reshaping.
        name: a name for the variant, in :attr:`source` after the base's source (which stays unique per
            base and variant).
    """

    def __init__(self, base: GaitReference, variant: GaitVariant, name: str | None = None) -> None:
        """Keep the base and the variant.

        GaitReference's own ``__init__`` is not called: it fits splines to a table, and a variant has none of
        its own; it evaluates the base's.
        """
        expect(isinstance(base, GaitReference), "base", base, "a GaitReference")
        expect(isinstance(variant, GaitVariant), "variant", variant, "a GaitVariant")
        self.base, self.variant = base, variant
        self._period = base.period
        digest = zlib.crc32(repr(variant).encode())  # the exact numbers, which describe() rounds
        self._source = f"{base.source} ({'' if name is None else f'{name}: '}{variant.describe()}; #{digest:08x})"
        self._anchor = anchors(base)
        self._amplitude = np.array(variant.amplitude)
        self._offset = np.array(variant.offset_rad)

    def _evaluate(self, t: np.ndarray | float, order: int) -> np.ndarray:
        """The ``order``-th time derivative of the variant's angles at times ``t`` (s), shape (*t.shape, 3)."""
        variant, period, base = self.variant, self._period, self.base
        if variant.warped:
            t = np.asarray(t, dtype=float)
            psi, d1, d2 = warp_phase(t / period, variant.rates, variant.phases)
            tau = period * psi
            if order == 0:
                out = base.angles(tau)
            elif order == 1:
                out = base.velocities(tau) * d1[..., None]
            else:
                out = base.accelerations(tau) * (d1 * d1)[..., None] + base.velocities(tau) * (d2 / period)[..., None]
        else:
            out = (base.angles, base.velocities, base.accelerations)[order](t)
        if not variant.reshaped:
            return out
        if order == 0:
            return self._anchor + self._amplitude * (out - self._anchor) + self._offset
        return self._amplitude * out


__all__ = ["ANCHORS", "JOINTS", "MAX_WARP", "GaitVariant", "VariantGait", "anchors", "base_statistics",
           "variant_range", "warp_phase"]
