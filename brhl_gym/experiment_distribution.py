"""Training distributions of experiments: named plant and gait families, drawn once per experiment.

An *experiment* is K trials of one plant on one gait (``BRHL/Experiment-v0``,
:mod:`brhl_gym.envs.experiment`). An :class:`ExperimentDistribution` names what an experiment is drawn
from:

- :class:`PlantFamily`: a named set of disturbances (:mod:`brhl_gym.noise`) at stated levels. The
  family is drawn by the distribution; what the disturbances realize (a mismatched plant's masses and
  lengths, a torque bias, every noise sample) is drawn by the environment from the experiment's seed,
  as ``BRHL/Track-v0`` draws it.
- :class:`GaitFamily`: a base gait (``"winter"`` or a gait CSV) and the ranges of its variants
  (:mod:`brhl_gym.gait_variant`): a time warp up to a strength, per-joint amplitude factors and offsets
  drawn uniformly within stated ranges. :meth:`GaitFamily.check_limits` proves a family's every variant
  inside the robot's joint limits before anything is drawn.

:meth:`ExperimentDistribution.draw` picks one family of each kind (by weight), draws the gait variant,
and a seed for the environment, in that order, all from one generator: the same generator state
always gives the same :class:`ExperimentTask`.

:data:`TRAINING_DISTRIBUTION` is the default. Its plant families are the disturbance kinds of the
board's tuning scenarios (torque and sensor noise, initial-state error, model mismatch, their
combination) at the board's levels and a few more; it contains no kind of the board's held-out suite
(actuator delay, torque bias, joint friction, payload) and keeps the 0.8 s period (the held-out suite
has other periods), so an agent trained on it is out of sample there.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from brhl_gym.errors import ArgumentError, expect, is_real
from brhl_gym.gait import GaitReference
from brhl_gym.gait_variant import MAX_WARP, GaitVariant, VariantGait, variant_range
from brhl_gym.noise import Disturbance, InitialStateError, ParameterMismatch, SensorNoise, TorqueNoise
from brhl_gym.robot.params import BRHLParams

WARP_HARMONICS = 2
"""Harmonics of a drawn time warp (the first two: one and two speed-ups per cycle)."""
LIMIT_MARGIN_RAD = math.radians(1.0)
"""How far inside the joint limits every variant of a family must stay (rad)."""


def _name(name: object) -> None:
    expect(isinstance(name, str) and name.strip() == name and bool(name), "name", name,
           "a non-empty name without surrounding spaces")


def _weight(weight: object) -> None:
    expect(is_real(weight) and weight > 0, "weight", weight, "a positive, finite weight")


@dataclass(frozen=True)
class PlantFamily:
    """A named plant: the disturbances of an experiment, at fixed levels.

    Attributes:
        name: the family's name (in the task record and the ``info``).
        disturbances: :mod:`brhl_gym.noise` disturbances; their realizations come from the experiment's seed.
        weight: relative probability of being drawn.
    """

    name: str
    disturbances: tuple[Disturbance, ...] = ()
    weight: float = 1.0

    def __post_init__(self) -> None:
        """Check the name, the disturbances and the weight."""
        _name(self.name)
        expect(isinstance(self.disturbances, tuple) and all(isinstance(d, Disturbance) for d in self.disturbances),
               "disturbances", self.disturbances, "a tuple of brhl_gym.noise.Disturbance")
        _weight(self.weight)


@dataclass(frozen=True)
class GaitFamily:
    """A named base gait and the ranges of its variants; all zero ranges: the base gait itself.

    A variant draws its warp strength s uniformly in [0, ``warp``], splits it over :data:`WARP_HARMONICS`
    harmonics by uniform (Dirichlet) weights with uniform phases, and each joint's amplitude factor and
    offset uniformly within its range (:class:`~brhl_gym.gait_variant.GaitVariant`).

    Attributes:
        name: the family's name.
        gait: ``"winter"`` or the path of a gait CSV (:mod:`brhl_gym.gait`).
        warp: the largest warp strength, in [0, 0.9).
        amplitude: (low, high) factor per joint (hip, knee, ankle), 0 < low <= high.
        offset_deg: (low, high) offset per joint (deg), low <= high.
        weight: relative probability of being drawn.
    """

    name: str
    gait: str = "winter"
    warp: float = 0.0
    amplitude: tuple[tuple[float, float], ...] = ((1.0, 1.0),) * 3
    offset_deg: tuple[tuple[float, float], ...] = ((0.0, 0.0),) * 3
    weight: float = 1.0

    def __post_init__(self) -> None:
        """Check every field."""
        _name(self.name)
        expect(isinstance(self.gait, str | os.PathLike), "gait", self.gait, '"winter" or the path of a gait CSV')
        expect(is_real(self.warp) and 0 <= self.warp < MAX_WARP, "warp", self.warp,
               f"a warp strength in [0, {MAX_WARP})")
        for field_name, lowest in (("amplitude", 0.0), ("offset_deg", -math.inf)):
            ranges = getattr(self, field_name)
            ok = isinstance(ranges, tuple) and len(ranges) == 3 and all(
                isinstance(r, tuple) and len(r) == 2 and all(map(is_real, r)) and lowest < r[0] <= r[1] for r in ranges)
            what = "positive factors" if field_name == "amplitude" else "degrees"
            expect(ok, field_name, ranges, f"three (low, high) pairs of {what} with low <= high (hip, knee, ankle)")
        _weight(self.weight)

    def base(self, period: float) -> GaitReference:
        """The base gait at ``period`` (s)."""
        return GaitReference.from_name_or_path(self.gait, period)

    def draw(self, rng: np.random.Generator) -> GaitVariant:
        """One variant's numbers, from ``rng``."""
        strength = rng.uniform(0.0, self.warp)
        split = rng.dirichlet(np.ones(WARP_HARMONICS))
        phases = rng.uniform(0.0, 2.0 * math.pi, WARP_HARMONICS)
        low, high = np.array(self.amplitude).T
        amplitude = rng.uniform(low, high)
        low, high = np.radians(np.array(self.offset_deg)).T
        offset = rng.uniform(low, high)
        if self.warp == 0:  # the identity warp, so that an unwarped family evaluates its base gait as it is
            return GaitVariant(amplitude=tuple(amplitude), offset_rad=tuple(offset))
        return GaitVariant(rates=tuple(strength * split), phases=tuple(phases), amplitude=tuple(amplitude),
                           offset_rad=tuple(offset))

    def check_limits(self, params: BRHLParams, period: float) -> None:
        """Raise :class:`ArgumentError` unless every variant stays within both legs' joint limits (1 deg inside).

        The extreme variants have the largest amplitudes and the extreme offsets; the warp does not change
        a joint's range (:func:`~brhl_gym.gait_variant.variant_range`).
        """
        base = self.base(period)
        top = tuple(high for _, high in self.amplitude)
        low_rad = tuple(math.radians(lo) for lo, _ in self.offset_deg)
        high_rad = tuple(math.radians(hi) for _, hi in self.offset_deg)
        lowest, _ = variant_range(base, top, low_rad)
        _, highest = variant_range(base, top, high_rad)
        for j, joint in enumerate(("hip", "knee", "ankle")):
            lo = max(leg.joint_limits[j][0] for leg in (params.artificial, params.bionic)) + LIMIT_MARGIN_RAD
            hi = min(leg.joint_limits[j][1] for leg in (params.artificial, params.bionic)) - LIMIT_MARGIN_RAD
            if not (lo <= lowest[j] and highest[j] <= hi):
                raise ArgumentError(
                    f"gait family {self.name!r}: its {joint} reaches {math.degrees(lowest[j]):.1f} to "
                    f"{math.degrees(highest[j]):.1f} deg, outside the joint limits less 1 deg "
                    f"[{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg; narrow amplitude or offset_deg")


@dataclass(frozen=True)
class ExperimentTask:
    """One drawn experiment: its plant and gait families, the gait variant, and the environment's seed.

    Attributes:
        plant: the plant family.
        gait: the gait family.
        variant: the drawn gait variant.
        seed: the seed of the experiment's ``BRHL/Track-v0`` (its disturbances' realizations).
    """

    plant: PlantFamily
    gait: GaitFamily
    variant: GaitVariant
    seed: int

    def reference(self, period: float, base: GaitReference | None = None) -> GaitReference:
        """The experiment's gait at ``period`` (s): the base gait itself for the identity variant.

        Args:
            period: the gait period (s).
            base: the gait family's base gait at ``period``, if already read (default: read it).
        """
        base = self.gait.base(period) if base is None else base
        if not (self.variant.warped or self.variant.reshaped):
            return base
        return VariantGait(base, self.variant, name=self.gait.name)

    def summary(self) -> dict:
        """Plain values for a log: the families' names, the variant's numbers and the seed."""
        v = self.variant
        return {"plant": self.plant.name, "gait": self.gait.name, "warp_strength": v.strength,
                "amplitude": v.amplitude, "offset_deg": tuple(math.degrees(o) for o in v.offset_rad),
                "seed": self.seed}


@dataclass(frozen=True)
class ExperimentDistribution:
    """Where experiments come from: named plant families and gait families.

    Attributes:
        name: the distribution's name.
        plants: the plant families (distinct names).
        gaits: the gait families (distinct names).
    """

    name: str
    plants: tuple[PlantFamily, ...]
    gaits: tuple[GaitFamily, ...]

    def __post_init__(self) -> None:
        """Check the families: at least one of each kind, names distinct within a kind."""
        _name(self.name)
        for field_name, kind in (("plants", PlantFamily), ("gaits", GaitFamily)):
            families = getattr(self, field_name)
            expect(isinstance(families, tuple) and len(families) >= 1 and all(isinstance(f, kind) for f in families),
                   field_name, families, f"a non-empty tuple of {kind.__name__}")
            names = [f.name for f in families]
            expect(len(set(names)) == len(names), field_name, names, "families with distinct names")

    def family(self, name: str) -> PlantFamily | GaitFamily:
        """The plant or gait family called ``name``."""
        for f in (*self.plants, *self.gaits):
            if f.name == name:
                return f
        raise ArgumentError(f"name must be one of the families of {self.name!r} "
                            f"{[f.name for f in (*self.plants, *self.gaits)]}; got {name!r}")

    def check(self, params: BRHLParams, period: float) -> None:
        """Raise :class:`ArgumentError` if a gait family can leave the joint limits of ``params``."""
        for family in self.gaits:
            family.check_limits(params, period)

    def draw(self, rng: np.random.Generator) -> ExperimentTask:
        """One experiment: a plant family, a gait family, its variant and a seed, in that order from ``rng``."""
        plant = self.plants[_pick(rng, [f.weight for f in self.plants])]
        gait = self.gaits[_pick(rng, [f.weight for f in self.gaits])]
        variant = gait.draw(rng)
        seed = int(rng.integers(0, 2**31 - 1))
        return ExperimentTask(plant=plant, gait=gait, variant=variant, seed=seed)


def _pick(rng: np.random.Generator, weights: list[float]) -> int:
    """An index drawn with probabilities proportional to ``weights``."""
    p = np.asarray(weights, dtype=float)
    return int(rng.choice(len(p), p=p / p.sum()))


_TORQUE, _SENSOR = TorqueNoise(5.0), SensorNoise(math.radians(0.5))
_INITIAL, _MISMATCH = InitialStateError(math.radians(2.0)), ParameterMismatch(0.10, 0.03)
_RESHAPE = {"amplitude": ((0.85, 1.15),) * 3, "offset_deg": ((-5.0, 5.0), (0.0, 5.0), (-5.0, 5.0))}
TRAINING_DISTRIBUTION = ExperimentDistribution(
    name="train-v0",
    plants=(
        PlantFamily("nominal"),
        PlantFamily("torque_noise_5nm", (_TORQUE,)),
        PlantFamily("torque_noise_10nm", (TorqueNoise(10.0),)),
        PlantFamily("sensor_noise_0.5deg", (_SENSOR,)),
        PlantFamily("initial_error_2deg", (_INITIAL,)),
        PlantFamily("mismatch_5pct", (ParameterMismatch(0.05, 0.015),)),
        PlantFamily("mismatch_10pct", (_MISMATCH,)),
        PlantFamily("mismatch_20pct", (ParameterMismatch(0.20, 0.05),)),
        PlantFamily("combined", (_TORQUE, _SENSOR, _INITIAL, _MISMATCH)),
    ),
    gaits=(
        GaitFamily("winter"),
        GaitFamily("winter_warped", warp=0.2),
        GaitFamily("winter_reshaped", **_RESHAPE),
        GaitFamily("winter_warped_reshaped", warp=0.2, **_RESHAPE),
    ),
)
"""The default training distribution: 9 plant families and 4 gait families, each drawn with equal weight.

Gaits: Winter's own; time-warped up to strength 0.2; reshaped with amplitude factors in [0.85, 1.15] and
offsets of hip and ankle in [-5, 5] deg and of the knee in [0, 5] deg (the knee's full extension is
near its limit); and both. Mismatch levels are the relative standard deviations of mass and length
(5 %/1.5 %, 10 %/3 %, 20 %/5 %)."""


__all__ = ["LIMIT_MARGIN_RAD", "TRAINING_DISTRIBUTION", "WARP_HARMONICS", "ExperimentDistribution",
           "ExperimentTask", "GaitFamily", "PlantFamily"]
