"""The reference gait: reading gait CSV files and the smooth periodic joint-angle reference theta*(t).

Gait files give joint angles in degrees against percent of the stride; everything this module returns is in
SI units (radians, seconds).
"""

from __future__ import annotations

import csv
import math
import numbers
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from brhl_gym.errors import GaitFileError, GaitFileNotFoundError, expect
from brhl_gym.resources import asset_path

JOINTS = ("hip", "knee", "ankle")
REQUIRED_COLUMNS = ("gait_pct", "hip_flex_deg", "knee_flex_deg", "ankle_dorsi_deg")

_MIN_ROWS = 8  # fewer samples than this is a handful of points, not a gait
_MIN_SPAN_PCT = 90.0  # the samples must cover at least this much of the stride
_RADIANS_BELOW = 2.0  # if every angle column stays below this magnitude, the file is in radians
_MAX_ABS_DEG = 180.0
_CLOSURE_WARN_DEG = 5.0  # warn if the 0 % and 100 % rows differ by more than this in any joint


def winter_gait_path() -> Path:
    """Return the path of the bundled gait of Winter (2009), ``winter_gait.csv``."""
    return asset_path("winter_gait.csv")


@dataclass(frozen=True, eq=False)
class GaitTable:
    """Samples of one stride as read from a file.

    Attributes:
        percent: (N,) stride percent of each sample, strictly increasing within [0, 100].
        angles_deg: (N, 3) joint angles in degrees, columns hip flexion, knee flexion, ankle dorsiflexion.
        source: where the samples came from (the file's path).

    """

    percent: np.ndarray
    angles_deg: np.ndarray
    source: str

    def __post_init__(self) -> None:
        """Store read-only float copies of the arrays and check their shapes and values."""
        percent = np.array(self.percent, dtype=float)
        angles = np.array(self.angles_deg, dtype=float)
        expect(percent.ndim == 1 and percent.size >= 2, "percent", percent.shape, "1-D with >= 2 values")
        expect(angles.shape == (percent.size, len(JOINTS)), "angles_deg", angles.shape, "of shape (N, 3)")
        expect(bool(np.all(np.isfinite(angles))), "angles_deg", "non-finite values", "finite")
        ok = np.all(np.diff(percent) > 0) and percent[0] >= 0.0 and percent[-1] <= 100.0
        expect(bool(ok), "percent", percent, "strictly increasing within [0, 100]")
        percent.setflags(write=False)
        angles.setflags(write=False)
        object.__setattr__(self, "percent", percent)
        object.__setattr__(self, "angles_deg", angles)


def _fail(file: Path, message: str, lineno: int | None = None) -> GaitFileError:
    """Return a GaitFileError whose message starts with the file and, if given, the line number."""
    return GaitFileError(f"{file}{'' if lineno is None else f', line {lineno}'}: {message}")


def load_gait_csv(path: str | os.PathLike) -> GaitTable:
    """Read one stride of joint angles from a CSV file.

    Lines starting with ``#`` and blank lines are skipped; the first other line is the header, which must
    name the :data:`REQUIRED_COLUMNS` (extra columns are ignored). Angles are in degrees.

    Args:
        path: the CSV file.

    Returns:
        The samples, with ``source`` set to ``str(path)``.

    Raises:
        GaitFileNotFoundError: the file does not exist.
        GaitFileError: the file is malformed: a required column is missing, a value is not a finite number,
            gait_pct is not strictly increasing, leaves [0, 100] or spans less than 90 %, there are fewer
            than 8 rows, the angles look like radians, or an angle exceeds 180 deg.

    """
    file = Path(path)
    if not file.is_file():
        raise GaitFileNotFoundError(f"gait file {str(file)!r} does not exist")
    try:
        text = file.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise _fail(file, f"cannot be read ({exc})") from exc
    lines = [(n, s) for n, s in enumerate(text.splitlines(), 1) if s.strip() and s.lstrip()[0] != "#"]
    if not lines:
        raise _fail(file, "no header line; the file holds only comments or blank lines")
    header = [name.strip() for name in next(csv.reader([lines[0][1]]))]
    missing = [col for col in REQUIRED_COLUMNS if col not in header]
    if missing:
        raise _fail(file, f"missing required column(s) {missing}; columns found: {header}")
    rows = [lineno for lineno, _ in lines[1:]]
    data = np.empty((len(rows), len(REQUIRED_COLUMNS)))
    for i, (lineno, line) in enumerate(lines[1:]):
        fields = next(csv.reader([line]))
        if len(fields) != len(header):
            raise _fail(file, f"{len(fields)} fields, but the header has {len(header)}", lineno)
        for j, col in enumerate(REQUIRED_COLUMNS):
            cell = fields[header.index(col)].strip()
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise _fail(file, f"column {col}: {cell!r} is not a number", lineno) from None
            if not math.isfinite(data[i, j]):
                raise _fail(file, f"column {col}: {cell!r} is NaN or infinite", lineno)
    if len(rows) < _MIN_ROWS:
        raise _fail(file, f"only {len(rows)} data rows, a handful of points; a stride needs >= {_MIN_ROWS}")
    pct, deg = data[:, 0], data[:, 1:]
    back = np.flatnonzero(np.diff(pct) <= 0)
    if back.size:
        i = back[0] + 1
        raise _fail(file, f"gait_pct is not strictly increasing: {pct[i]:g} after {pct[i - 1]:g}", rows[i])
    outside = np.flatnonzero((pct < 0.0) | (pct > 100.0))
    if outside.size:
        raise _fail(file, f"gait_pct {pct[outside[0]]:g} is outside [0, 100]", rows[outside[0]])
    if pct[-1] - pct[0] < _MIN_SPAN_PCT:
        raise _fail(file, f"gait_pct spans only {pct[0]:g}..{pct[-1]:g} %, less than {_MIN_SPAN_PCT:g} %")
    if np.all(np.max(np.abs(deg), axis=0) < _RADIANS_BELOW):
        raise _fail(
            file, f"all angles are within +-{_RADIANS_BELOW:g}: it looks like radians; degrees expected"
        )
    over = np.argwhere(np.abs(deg) > _MAX_ABS_DEG)
    if over.size:
        i, j = over[0]
        raise _fail(file, f"{REQUIRED_COLUMNS[j + 1]} {deg[i, j]:g} is beyond +-{_MAX_ABS_DEG:g}", rows[i])
    return GaitTable(percent=pct.copy(), angles_deg=deg.copy(), source=str(file))


def _closed_stride(table: GaitTable) -> tuple[np.ndarray, np.ndarray]:
    """Return knots (percent) and angles (deg) of the table, with equal first and last angles."""
    pct, deg = np.array(table.percent), np.array(table.angles_deg)
    has_start, has_end = pct[0] == 0.0, pct[-1] == 100.0
    if has_start and has_end:
        gap = np.abs(deg[-1] - deg[0])
        if np.any(gap > _CLOSURE_WARN_DEG):
            joint = JOINTS[int(np.argmax(gap))]
            warnings.warn(
                f"{table.source}: the 0 % and 100 % rows differ by {gap.max():.2f} deg ({joint}); "
                "both are set to their mean to close the stride",
                UserWarning,
                stacklevel=3,
            )
        deg[0] = deg[-1] = 0.5 * (deg[0] + deg[-1])
    elif has_start:
        pct, deg = np.append(pct, 100.0), np.vstack([deg, deg[:1]])
    elif has_end:
        pct, deg = np.insert(pct, 0, 0.0), np.vstack([deg[-1:], deg])
    else:
        pct, deg = np.append(pct, pct[0] + 100.0), np.vstack([deg, deg[:1]])
    return pct, deg


class GaitReference:
    """Smooth periodic joint-angle reference theta*(t) of one gait period, time-scaled to ``period`` seconds.

    Each joint is a periodic cubic spline (``scipy.interpolate.CubicSpline``, ``bc_type='periodic'``, so
    C2 across the wrap) through the table's samples in radians. The stride is closed as follows: with both a
    0 % and a 100 % row, both ends are set to their mean (a ``UserWarning`` if they differ by more than
    5 deg in any joint); without a 100 % row the 0 % row is repeated at 100 %; without a 0 % row the 100 %
    row is repeated at 0 %; with neither, the first sample is repeated at its percent + 100.

    Args:
        table: the samples of one stride.
        period: the duration of one stride in seconds, finite and > 0.

    Raises:
        ArgumentError: ``period`` is not a finite positive number, or ``table`` is not a GaitTable.

    """

    def __init__(self, table: GaitTable, period: float) -> None:
        """Fit the splines; see the class docstring."""
        expect(isinstance(table, GaitTable), "table", table, "a GaitTable")
        positive = isinstance(period, numbers.Real) and not isinstance(period, bool)
        expect(positive and math.isfinite(period) and period > 0, "period", period, "finite seconds > 0")
        self._period = float(period)
        self._source = table.source
        pct, deg = _closed_stride(table)
        self._start_pct = float(pct[0])
        self._spline = CubicSpline(pct, np.deg2rad(deg), axis=0, bc_type="periodic")

    @classmethod
    def from_name_or_path(cls, gait: str | os.PathLike, period: float) -> GaitReference:
        """Build the reference from a gait name or CSV path.

        Args:
            gait: ``"winter"`` for the bundled gait of Winter (2009), or the path of a gait CSV file.
            period: the duration of one stride in seconds.

        Raises:
            GaitFileNotFoundError: ``gait`` names a file that does not exist.
            GaitFileError: the file is malformed (see :func:`load_gait_csv`).
            ArgumentError: ``gait`` is neither a str nor a path, or ``period`` is not allowed.

        """
        expect(isinstance(gait, (str, os.PathLike)), "gait", gait, '"winter" or a path to a gait CSV file')
        path = winter_gait_path() if gait == "winter" else Path(gait)
        if not path.is_file():
            what = "(bundled) is missing" if gait == "winter" else "does not exist"
            raise GaitFileNotFoundError(f'gait must be "winter" or a path to a CSV file; {path} {what}')
        return cls(load_gait_csv(path), period)

    @property
    def period(self) -> float:
        """The duration of one stride in seconds."""
        return self._period

    @property
    def source(self) -> str:
        """Where the samples came from (the gait file's path)."""
        return self._source

    def _evaluate(self, t: np.ndarray | float, order: int) -> np.ndarray:
        """Return the ``order``-th time derivative of the angles at times ``t`` (s), shape (*t.shape, 3)."""
        phase_pct = np.mod(np.asarray(t, dtype=float) / self._period, 1.0) * 100.0
        knot = self._start_pct + np.mod(phase_pct - self._start_pct, 100.0)
        return self._spline(knot, order) * (100.0 / self._period) ** order

    def angles(self, t: np.ndarray | float) -> np.ndarray:
        """Return the joint angles theta*(t) in rad, shape (*t.shape, 3) (hip, knee, ankle); t in s."""
        return self._evaluate(t, 0)

    def velocities(self, t: np.ndarray | float) -> np.ndarray:
        """Return the joint velocities d theta*/dt in rad/s, shape (*t.shape, 3); t in s."""
        return self._evaluate(t, 1)

    def accelerations(self, t: np.ndarray | float) -> np.ndarray:
        """Return the joint accelerations d^2 theta*/dt^2 in rad/s^2, shape (*t.shape, 3); t in s."""
        return self._evaluate(t, 2)

    def sample(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Return (angles in rad, velocities in rad/s, accelerations in rad/s^2), each (len(t), 3).

        Args:
            t: 1-D array of times in seconds.

        """
        t = np.asarray(t, dtype=float)
        expect(t.ndim == 1, "t", t.shape, "a 1-D array of times in seconds")
        return self.angles(t), self.velocities(t), self.accelerations(t)
