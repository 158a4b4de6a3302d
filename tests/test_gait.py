"""Tests of brhl_gym.gait: reading gait CSV files and the periodic spline reference theta*(t)."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from brhl_gym.errors import ArgumentError, GaitFileError, GaitFileNotFoundError
from brhl_gym.gait import JOINTS, REQUIRED_COLUMNS, GaitReference, GaitTable, load_gait_csv, winter_gait_path

pytestmark = pytest.mark.unit

HEADER = ",".join(REQUIRED_COLUMNS)
HIP, KNEE, ANKLE = range(3)
PERIOD = 1.1  # s; not 1, so that a reference that confuses phase with time fails the landmark tests


def smooth_deg(pct: np.ndarray) -> np.ndarray:
    """Smooth 100 %-periodic joint angles in degrees, shape (len(pct), 3)."""
    x = 2.0 * np.pi * np.asarray(pct, dtype=float) / 100.0
    return np.column_stack([20.0 * np.sin(x) + 5.0, 30.0 * np.sin(2.0 * x + 0.3) + 30.0, 10.0 * np.cos(x)])


def rows_for(pct: np.ndarray, deg: np.ndarray | None = None) -> list[list[float]]:
    """Rows (percent, hip, knee, ankle) for the given percents; angles default to smooth_deg."""
    deg = smooth_deg(pct) if deg is None else deg
    return np.column_stack([pct, deg]).tolist()


def write_csv(tmp_path: Path, rows: list, header: str = HEADER, name: str = "gait.csv") -> Path:
    """Write a gait CSV with a comment line, the header and one line per row; return its path."""
    lines = ["# a test gait", header, *(",".join(str(v) for v in row) for row in rows)]
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def winter() -> GaitReference:
    """The bundled Winter gait with a stride of PERIOD seconds."""
    return GaitReference.from_name_or_path("winter", PERIOD)


@pytest.fixture(scope="module")
def winter_deg(winter: GaitReference) -> tuple[np.ndarray, np.ndarray]:
    """Percent grid at 0.01 % steps and the Winter reference's angles in degrees on it."""
    pct = np.linspace(0.0, 100.0, 10001)
    return pct, np.rad2deg(winter.angles(pct / 100.0 * PERIOD))


# --- the bundled gait -------------------------------------------------------------------------------------


def test_bundled_winter_file_loads() -> None:
    path = winter_gait_path()
    assert path.is_file()
    table = load_gait_csv(path)
    assert table.angles_deg.shape == (51, len(JOINTS))
    np.testing.assert_array_equal(table.percent, np.arange(0.0, 101.0, 2.0))
    assert table.source == str(path)
    # The file's stride is not closed exactly: 0 % and 100 % rows differ (hip 12.80 vs 12.30).
    np.testing.assert_allclose(table.angles_deg[[0, -1], HIP], [12.80, 12.30])


def test_winter_does_not_warn_about_its_small_closure_gap() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        GaitReference.from_name_or_path("winter", PERIOD)


# Landmarks of Winter (2009), Table A.4, in degrees. The resampled file gives knee 16.27 at 14.2 %,
# knee peak 66.56 at 70.4 %, hip min -6.21 at 52.7 %, ankle min -20.42 at 62.2 % (measured on the spline).
def test_winter_knee_stance_flexion_peak(winter_deg: tuple[np.ndarray, np.ndarray]) -> None:
    pct, deg = winter_deg
    window = (pct >= 10.0) & (pct <= 18.0)
    assert deg[window, KNEE].max() == pytest.approx(16.3, abs=1.5)


def test_winter_knee_swing_peak(winter_deg: tuple[np.ndarray, np.ndarray]) -> None:
    pct, deg = winter_deg
    assert deg[:, KNEE].max() == pytest.approx(66.6, abs=1.5)
    assert 68.0 <= pct[np.argmax(deg[:, KNEE])] <= 74.0


@pytest.mark.parametrize(("joint", "value", "near_pct"), [(HIP, -6.2, 52.0), (ANKLE, -20.5, 62.0)])
def test_winter_minima(winter_deg: tuple[np.ndarray, np.ndarray], joint: int, value: float, near_pct: float):
    pct, deg = winter_deg
    assert deg[:, joint].min() == pytest.approx(value, abs=1.5)
    assert pct[np.argmin(deg[:, joint])] == pytest.approx(near_pct, abs=3.0)


# --- interpolation and stride closure ----------------------------------------------------------------------


def test_winter_passes_through_samples_and_averages_endpoints(winter: GaitReference) -> None:
    table = load_gait_csv(winter_gait_path())
    t = table.percent / 100.0 * PERIOD
    got = winter.angles(t)
    np.testing.assert_allclose(got[1:-1], np.deg2rad(table.angles_deg[1:-1]), rtol=0, atol=1e-9)
    mean = np.deg2rad(0.5 * (table.angles_deg[0] + table.angles_deg[-1]))
    np.testing.assert_allclose(got[0], mean, rtol=0, atol=1e-9)
    np.testing.assert_allclose(got[-1], mean, rtol=0, atol=1e-9)


@pytest.mark.parametrize(
    "pct",
    [
        pytest.param(np.arange(0.0, 100.0, 5.0), id="no-100-row"),
        pytest.param(np.arange(5.0, 100.1, 5.0), id="no-0-row"),
        pytest.param(np.arange(3.0, 99.0, 5.0), id="neither"),
    ],
)
def test_open_stride_is_closed_and_passes_through_every_sample(tmp_path: Path, pct: np.ndarray) -> None:
    # Distorted angles so that the 0 % and 100 % values are not equal by construction of smooth_deg.
    deg = smooth_deg(pct) + np.linspace(0.0, 4.0, pct.size)[:, None]
    ref = GaitReference(load_gait_csv(write_csv(tmp_path, rows_for(pct, deg))), PERIOD)
    t = pct / 100.0 * PERIOD
    np.testing.assert_allclose(ref.angles(t), np.deg2rad(deg), rtol=0, atol=1e-9)
    if pct[0] == 0.0:  # closed with the first sample at 100 %
        np.testing.assert_allclose(ref.angles(PERIOD * (1 - 1e-12)), np.deg2rad(deg[0]), atol=1e-9)
    elif pct[-1] == 100.0:  # closed with the last sample at 0 %
        np.testing.assert_allclose(ref.angles(0.0), np.deg2rad(deg[-1]), atol=1e-9)
    # C1 across the wrap, which lies at the first sample.
    eps = 1e-7
    t0 = t[0]
    np.testing.assert_allclose(ref.velocities(t0 - eps), ref.velocities(t0 + eps), rtol=0, atol=1e-4)


def test_large_closure_gap_warns_and_uses_mean(tmp_path: Path) -> None:
    pct = np.arange(0.0, 100.1, 5.0)
    deg = smooth_deg(pct)
    deg[-1, KNEE] += 10.0
    table = load_gait_csv(write_csv(tmp_path, rows_for(pct, deg)))
    with pytest.warns(UserWarning, match="knee"):
        ref = GaitReference(table, PERIOD)
    np.testing.assert_allclose(ref.angles(0.0), np.deg2rad(0.5 * (deg[0] + deg[-1])), atol=1e-9)


def test_columns_found_by_name_extra_columns_ignored(tmp_path: Path) -> None:
    pct = np.arange(0.0, 100.1, 5.0)
    deg = smooth_deg(pct)
    rows = [["x", a, k, p, h] for p, (h, k, a) in zip(pct, deg, strict=True)]
    header = "note,ankle_dorsi_deg,knee_flex_deg,gait_pct,hip_flex_deg"
    table = load_gait_csv(write_csv(tmp_path, rows, header=header))
    np.testing.assert_array_equal(table.percent, pct)
    np.testing.assert_allclose(table.angles_deg, deg, rtol=0, atol=1e-12)


def test_table_arrays_are_read_only() -> None:
    table = load_gait_csv(winter_gait_path())
    with pytest.raises(ValueError):
        table.angles_deg[0, 0] = 1.0


# --- periodicity, derivatives, time scaling ----------------------------------------------------------------


def test_periodic_in_time(winter: GaitReference) -> None:
    t = np.random.default_rng(0).uniform(-3.0, 3.0, 200)
    close = np.testing.assert_allclose
    for shift in (PERIOD, -PERIOD, 7 * PERIOD):
        close(winter.angles(t + shift), winter.angles(t), rtol=0, atol=1e-10)
        close(winter.velocities(t + shift), winter.velocities(t), rtol=0, atol=1e-8)
        close(winter.accelerations(t + shift), winter.accelerations(t), rtol=0, atol=1e-5)


def test_continuous_across_the_wrap(winter: GaitReference) -> None:
    eps = 1e-7
    np.testing.assert_allclose(winter.angles(PERIOD - eps), winter.angles(eps), rtol=0, atol=1e-5)
    np.testing.assert_allclose(winter.velocities(PERIOD - eps), winter.velocities(eps), rtol=0, atol=1e-3)
    np.testing.assert_allclose(winter.velocities(-eps), winter.velocities(eps), rtol=0, atol=1e-3)
    np.testing.assert_allclose(winter.accelerations(-eps), winter.accelerations(eps), rtol=0, atol=1e-2)


def test_derivatives_match_finite_differences(winter: GaitReference) -> None:
    t = np.linspace(-0.05, PERIOD + 0.05, 397)  # includes the wrap
    h = 1e-6
    fd_vel = (winter.angles(t + h) - winter.angles(t - h)) / (2 * h)
    fd_acc = (winter.velocities(t + h) - winter.velocities(t - h)) / (2 * h)
    vel, acc = winter.velocities(t), winter.accelerations(t)
    assert np.abs(vel).max() > 1.0  # rad/s; the check below is not vacuous
    np.testing.assert_allclose(vel, fd_vel, rtol=0, atol=1e-5 * np.abs(vel).max())
    np.testing.assert_allclose(acc, fd_acc, rtol=0, atol=1e-5 * np.abs(acc).max())


def test_time_scaling() -> None:
    table = load_gait_csv(winter_gait_path())
    fast, slow = GaitReference(table, 0.8), GaitReference(table, 1.6)
    assert (fast.period, slow.period) == (0.8, 1.6)
    t = np.linspace(-1.0, 2.0, 301)
    np.testing.assert_allclose(fast.angles(t), slow.angles(2 * t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.velocities(t), 2 * slow.velocities(2 * t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.accelerations(t), 4 * slow.accelerations(2 * t), rtol=1e-12, atol=1e-9)


def test_shapes(winter: GaitReference) -> None:
    assert winter.angles(0.3).shape == (3,)
    assert winter.velocities(np.zeros((4, 5))).shape == (4, 5, 3)
    angles, velocities, accelerations = winter.sample(np.linspace(0.0, 1.0, 7))
    assert angles.shape == velocities.shape == accelerations.shape == (7, 3)
    np.testing.assert_array_equal(angles[2], winter.angles(1.0 / 3.0))
    with pytest.raises(ArgumentError, match="t"):
        winter.sample(np.zeros((2, 2)))


# --- errors -------------------------------------------------------------------------------------------------


PCT = np.arange(0.0, 100.1, 5.0)


def good_rows() -> list[list[float]]:
    """Rows of a valid table at 0, 5, ..., 100 %."""
    return rows_for(PCT)


def _with(rows: list, i: int, j: int, value: object) -> list:
    rows = [list(r) for r in rows]
    rows[i][j] = value
    return rows


MALFORMED = {
    "missing-column": (good_rows(), "gait_pct,hip_flex_deg,knee_deg,ankle_dorsi_deg", "knee_flex_deg"),
    "not-a-number": (_with(good_rows(), 3, 2, "abc"), HEADER, "not a number"),
    "nan": (_with(good_rows(), 4, 1, "nan"), HEADER, "NaN"),
    "inf": (_with(good_rows(), 4, 3, "inf"), HEADER, "infinite"),
    "not-increasing": (good_rows()[:5] + good_rows()[6:4:-1] + good_rows()[7:], HEADER, "increasing"),
    "repeated-percent": (_with(good_rows(), 6, 0, 25.0), HEADER, "increasing"),
    "below-0": (rows_for(np.arange(-5.0, 96.0, 5.0)), HEADER, "outside"),
    "above-100": (rows_for(np.arange(10.0, 111.0, 5.0)), HEADER, "outside"),
    "short-span": (rows_for(np.arange(0.0, 81.0, 5.0)), HEADER, "spans"),
    "few-rows": (rows_for(np.arange(0.0, 100.1, 20.0)), HEADER, "handful"),
    "radians": (rows_for(PCT, np.deg2rad(smooth_deg(PCT))), HEADER, "radians"),
    "beyond-180": (_with(good_rows(), 8, 2, 200.0), HEADER, "180"),
    "ragged-row": (good_rows()[:3] + [[15.0, 1.0, 2.0]] + good_rows()[4:], HEADER, "fields"),
    "no-header": ([], "# only a comment", "header"),
}


@pytest.mark.parametrize(("rows", "header", "keyword"), list(MALFORMED.values()), ids=list(MALFORMED))
def test_malformed_file_raises(tmp_path: Path, rows: list, header: str, keyword: str) -> None:
    path = write_csv(tmp_path, rows, header=header)
    with pytest.raises(GaitFileError, match=keyword) as info:
        load_gait_csv(path)
    assert str(path) in str(info.value)


def test_error_names_the_line(tmp_path: Path) -> None:
    path = write_csv(tmp_path, _with(good_rows(), 3, 2, "nan"))  # line 1 comment, 2 header, row 3 on line 6
    with pytest.raises(GaitFileError, match=r"line 6: column knee_flex_deg"):
        load_gait_csv(path)


def test_missing_column_message_lists_found_columns(tmp_path: Path) -> None:
    path = write_csv(tmp_path, good_rows(), header="gait_pct,hip_flex_deg,knee_deg,ankle_dorsi_deg")
    with pytest.raises(GaitFileError, match=r"missing.*knee_flex_deg.*found.*knee_deg"):
        load_gait_csv(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(GaitFileNotFoundError, match="nope.csv"):
        load_gait_csv(tmp_path / "nope.csv")
    with pytest.raises(FileNotFoundError, match=r"gait.*winter"):
        GaitReference.from_name_or_path(str(tmp_path / "nope.csv"), PERIOD)
    with pytest.raises(GaitFileNotFoundError, match="gait"):
        GaitReference.from_name_or_path(tmp_path / "nope.csv", PERIOD)


def test_from_path_accepts_str_and_pathlike(tmp_path: Path) -> None:
    path = write_csv(tmp_path, good_rows())
    for gait in (path, str(path)):
        ref = GaitReference.from_name_or_path(gait, PERIOD)
        assert ref.source == str(path)
        np.testing.assert_allclose(ref.angles(0.25 * PERIOD), np.deg2rad(smooth_deg([25.0])[0]), atol=1e-9)


@pytest.mark.parametrize("gait", [42, None, b"winter", ["winter"]])
def test_gait_of_wrong_type(gait: object) -> None:
    with pytest.raises(ArgumentError, match="gait"):
        GaitReference.from_name_or_path(gait, PERIOD)  # type: ignore[arg-type]


@pytest.mark.parametrize("period", [0.0, -1.0, float("nan"), float("inf"), "1.0", None, True])
def test_bad_period(period: object) -> None:
    table = load_gait_csv(winter_gait_path())
    with pytest.raises(ArgumentError, match="period"):
        GaitReference(table, period)  # type: ignore[arg-type]
    with pytest.raises(ArgumentError, match="period"):
        GaitReference.from_name_or_path("winter", period)  # type: ignore[arg-type]


def test_table_shape_is_checked() -> None:
    with pytest.raises(ArgumentError, match="angles_deg"):
        GaitTable(percent=np.arange(10.0), angles_deg=np.zeros((10, 2)), source="test")
