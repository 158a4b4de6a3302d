"""The built wheel: its top-level import names, the files the packages read at run time, the console scripts."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> zipfile.ZipFile:
    out = tmp_path_factory.mktemp("wheel")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(REPO)],
                   check=True, capture_output=True, timeout=600)
    (path,) = out.glob("brhl_gym-*.whl")
    with zipfile.ZipFile(path) as z:
        yield z


def test_every_top_level_name_of_the_wheel_starts_with_brhl(wheel) -> None:
    top = {name.split("/")[0] for name in wheel.namelist()}
    packages = sorted(t for t in top if not t.endswith(".dist-info"))
    assert packages == ["brhl_baselines", "brhl_benchmarks", "brhl_gym"]


def test_the_wheel_holds_the_files_read_at_run_time_and_no_results(wheel) -> None:
    names = set(wheel.namelist())
    for needed in ("brhl_gym/assets/brhl.urdf", "brhl_gym/assets/winter_gait.csv", "brhl_gym/py.typed",
                   "brhl_baselines/ilc_tuned.json", "brhl_baselines/ilc_auto.json",
                   "brhl_baselines/rl_hyperparameters.yaml", "brhl_baselines/models/ppo_residual.zip",
                   "brhl_benchmarks/cli.py"):
        assert needed in names, needed
    shipped = [n for n in names if n.startswith("brhl_baselines/models/") and n.endswith(".zip")]
    assert shipped and all(n[:-4] + ".npz" in names for n in shipped), "every shipped model with its numpy export"
    assert not [n for n in names if "results" in n.split("/")[:-1]]
    assert not [n for n in names if "studies" in n or "/common.py" in n], "no study in the wheel"
    assert not [n for n in names if "__pycache__" in n], "no byte code in the wheel"


def test_the_console_scripts_point_at_installed_modules(wheel) -> None:
    (entry_points,) = [n for n in wheel.namelist() if n.endswith(".dist-info/entry_points.txt")]
    text = wheel.read(entry_points).decode()
    assert "brhl-bench = brhl_benchmarks.cli:main" in text
    assert "brhl-demo = brhl_gym.demo:main" in text


@pytest.mark.parametrize("package", ["brhl_gym", "brhl_baselines", "brhl_benchmarks"])
def test_every_module_imports(package) -> None:
    """Every module of the three packages imports (a stale import name fails here, not in a user's run)."""
    import importlib
    import pkgutil

    root = importlib.import_module(package)
    names = [m.name for m in pkgutil.walk_packages(root.__path__, f"{package}.") if not m.name.endswith("__main__")]
    assert names
    for name in names:
        importlib.import_module(name)
