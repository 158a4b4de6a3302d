"""Disturbances: small frozen specifications, each realized from its own seeded random stream.

A disturbance is either *repetitive* (one realization per experiment, the same in every iteration: ILC
can learn it) or not (a new realization every iteration: it cannot). The environment gives each
disturbance its own generator, derived from the experiment's seed and the disturbance's kind and
position, so adding one disturbance never changes another's realization. A disturbance whose level is
zero is dropped by the environment, which is then bit-identical to the undisturbed one.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np

from brhl_gym.errors import expect
from brhl_gym.robot.params import BRHLParams, LegParams


def _check_level(name: str, value: float, unit: str) -> None:
    expect(isinstance(value, int | float) and math.isfinite(value) and value >= 0, name, value,
           f"a finite, non-negative level in {unit}")


@dataclass(frozen=True, kw_only=True)
class Disturbance:
    """Base class. Subclasses set ``kind`` and implement :meth:`sample`.

    The level is a subclass's first field, so ``TorqueNoise(2.0)`` is a 2 N m noise; ``repetitive`` is
    keyword-only.

    Attributes:
        repetitive: the same realization in every iteration of an experiment.
    """

    kind: ClassVar[str] = "disturbance"
    levels: ClassVar[tuple[tuple[str, str], ...]] = ()
    """The level fields and their units, validated as finite and non-negative."""
    repetitive: bool = False

    def __post_init__(self) -> None:
        """Validate the levels."""
        for name, unit in self.levels:
            _check_level(name, getattr(self, name), unit)

    @property
    def active(self) -> bool:
        """Whether the disturbance changes anything (a non-zero level)."""
        return any(getattr(self, name) > 0 for name, _ in self.levels)

    def sample(self, rng: np.random.Generator, n_steps: int) -> np.ndarray:
        """One iteration's realization, drawn from ``rng``."""
        raise NotImplementedError


@dataclass(frozen=True)
class TorqueNoise(Disturbance):
    """White noise added to the bionic leg's joint torques, held over each control step.

    The paper's Fig. 4 adds white noise to the state equation of the bionic leg (Eq. 3); on a
    torque-driven joint that is a torque disturbance.

    Attributes:
        std_nm: standard deviation per joint (N m).
    """

    kind: ClassVar[str] = "torque_noise"
    levels: ClassVar[tuple[tuple[str, str], ...]] = (("std_nm", "N m"),)
    std_nm: float = 0.0

    def sample(self, rng: np.random.Generator, n_steps: int) -> np.ndarray:
        """Torques (n_steps, 3) N m for the bionic hip, knee (T2) and ankle."""
        return self.std_nm * rng.standard_normal((n_steps, 3))


@dataclass(frozen=True)
class SensorNoise(Disturbance):
    """White noise on the measured joint angles of both legs (not on velocities).

    Attributes:
        std_rad: standard deviation per joint (rad).
    """

    kind: ClassVar[str] = "sensor_noise"
    levels: ClassVar[tuple[tuple[str, str], ...]] = (("std_rad", "rad"),)
    std_rad: float = 0.0

    def sample(self, rng: np.random.Generator, n_steps: int) -> np.ndarray:
        """Angle errors (n_steps + 1, 6) rad: the initial reading, then one after each step."""
        return self.std_rad * rng.standard_normal((n_steps + 1, 6))


@dataclass(frozen=True)
class InitialStateError(Disturbance):
    """An error of the initial joint angles of both legs (the paper's Assumption 2 relaxed).

    Attributes:
        std_rad: standard deviation per joint (rad).
    """

    kind: ClassVar[str] = "initial_error"
    levels: ClassVar[tuple[tuple[str, str], ...]] = (("std_rad", "rad"),)
    std_rad: float = 0.0

    def sample(self, rng: np.random.Generator, n_steps: int) -> np.ndarray:
        """Angle offsets (6,) rad, artificial hip, knee, ankle then bionic hip, knee, ankle."""
        return self.std_rad * rng.standard_normal(6)


@dataclass(frozen=True)
class ParameterMismatch(Disturbance):
    """The simulated plant differs from the nominal model the master controller uses.

    Each segment's (thigh, shank, foot) mass and length of each leg is multiplied by a factor
    1 + std * N(0, 1), clipped to [0.5, 1.5]. Repetitive by default: the plant of one experiment.

    Attributes:
        mass_std: relative standard deviation of the masses.
        length_std: relative standard deviation of the lengths.
    """

    kind: ClassVar[str] = "mismatch"
    levels: ClassVar[tuple[tuple[str, str], ...]] = (("mass_std", "relative units"), ("length_std", "relative units"))
    mass_std: float = 0.0
    length_std: float = 0.0
    repetitive: bool = field(default=True, kw_only=True)

    def sample(self, rng: np.random.Generator, n_steps: int) -> np.ndarray:
        """Factors (2, 2, 3): [mass, length] x [artificial, bionic] x [thigh, shank, foot]."""
        z = rng.standard_normal((2, 2, 3))
        std = np.array([self.mass_std, self.length_std])[:, None, None]
        return np.clip(1.0 + std * z, 0.5, 1.5)

    @staticmethod
    def apply(params: BRHLParams, factors: np.ndarray) -> BRHLParams:
        """The plant: ``params`` with the segments scaled by ``factors`` from :meth:`sample`."""
        def leg(p: LegParams, i: int) -> LegParams:
            return p.scaled(tuple(factors[0, i]), tuple(factors[1, i]))
        return replace(params, artificial=leg(params.artificial, 0), bionic=leg(params.bionic, 1))


@dataclass
class DisturbanceStreams:
    """The realizations of one experiment's disturbances, iteration by iteration.

    Args:
        disturbances: the active disturbances.
        root_seed: the experiment's seed for the disturbance streams.
    """

    disturbances: tuple[Disturbance, ...]
    root_seed: int
    _rngs: list[np.random.Generator] = field(init=False)
    _fixed: dict[int, np.ndarray] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        """One generator per disturbance, keyed by its kind and its rank among disturbances of that kind."""
        rank: dict[str, int] = {}
        self._rngs = []
        for d in self.disturbances:
            r = rank.get(d.kind, 0)
            rank[d.kind] = r + 1
            seq = np.random.SeedSequence(self.root_seed, spawn_key=(zlib.crc32(d.kind.encode()), r))
            self._rngs.append(np.random.Generator(np.random.PCG64(seq)))

    def next_iteration(self, n_steps: int) -> list[tuple[Disturbance, np.ndarray]]:
        """Each disturbance with its realization for the next iteration."""
        out = []
        for i, (d, rng) in enumerate(zip(self.disturbances, self._rngs, strict=True)):
            if d.repetitive and i in self._fixed:
                out.append((d, self._fixed[i]))
                continue
            value = d.sample(rng, n_steps)
            if d.repetitive:
                self._fixed[i] = value
            out.append((d, value))
        return out
