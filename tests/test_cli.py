"""``brhl-bench`` as a user runs it: the installed console script in a subprocess, with users' own entries.

Exit status, what goes to stdout and stderr, ``module:callable`` entries (serial, in a process pool,
resumed, on Ray), entries registered by an installed distribution, ``--env-kwargs``, and the README's
example of a user's controller on the leaderboard.
"""

from __future__ import annotations

import csv
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.e2e

REPO = Path(__file__).resolve().parents[1]
TINY = ["--scenarios", "nominal", "--seeds", "0", "--iterations", "2", "--workers", "1", "--no-progress"]

USER_MODULE = '''
import numpy as np

from brhl_baselines.feedback import PDController


def make_controller(env):
    return PDController.for_env(env)


def make_broken(env):
    raise RuntimeError("the user's controller exploded")


class Factory:
    def scaled(env):
        return PDController.for_env(env, kp=(300.0, 150.0, 30.0))


not_callable = 3
'''


def brhl_bench() -> str:
    """The console script installed beside this interpreter (the project's own install puts it there)."""
    script = Path(sys.executable).with_name("brhl-bench")
    found = str(script) if script.is_file() else shutil.which("brhl-bench")
    assert found, "brhl-bench is not installed: pip install -e '.[test]'"
    return found


def bench(args, cwd: Path, pythonpath: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if pythonpath is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(pythonpath), *filter(None, [env.get("PYTHONPATH")])])
    return subprocess.run([brhl_bench(), *args], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)


def rows(out: Path) -> list[dict]:
    with open(out / "results.csv") as f:
        return list(csv.DictReader(f))


@pytest.fixture
def user_dir(tmp_path) -> Path:
    (tmp_path / "user_entries.py").write_text(USER_MODULE)
    return tmp_path


def test_a_successful_run_exits_0_with_the_report_alone_on_stdout(tmp_path) -> None:
    res = bench(["--entries", "pd", *TINY, "--out", str(tmp_path / "x")], cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("# BRHL leaderboard")
    assert "`pd`" in res.stdout and "cells" not in res.stdout.splitlines()[-1]
    assert "'markdown'" not in res.stderr and "Traceback" not in res.stderr
    assert re.search(r"brhl-bench: 1 cells \(0 resumed, 1 run, 0 copied after a proof of determinism\)", res.stderr)
    assert (tmp_path / "x" / "leaderboard.md").read_text().strip() == res.stdout.strip()


def test_a_failed_cell_exits_1_and_names_the_cell_on_stderr(user_dir) -> None:
    out = user_dir / "x"
    res = bench(["--entries", "user_entries:make_broken,pd", *TINY, "--out", str(out)], cwd=user_dir,
                pythonpath=user_dir)
    assert res.returncode == 1
    assert "1 cell(s) failed" in res.stderr
    assert "user_entries:make_broken__nominal__0: failed: RuntimeError: the user's controller exploded" in res.stderr
    assert res.stdout.startswith("# BRHL leaderboard")  # the others are still reported
    assert [r["status"] for r in rows(out) if r["entry"] == "pd"] == ["ok", "ok"]


@pytest.mark.parametrize(("args", "message"), [
    (["--entries", "nonsense"], "nonsense"),
    (["--entries", "user_entries:missing"], "has no attribute 'missing'"),
    (["--entries", "no_such_module:make"], "cannot import module 'no_such_module'"),
    (["--entries", "user_entries:not_callable"], "not a callable"),
    (["--iterations", "0"], "--iterations"),
    (["--env-kwargs", "[1, 2]"], "JSON object"),
    (["--env-kwargs", "{not json"], "JSON object"),
    (["--env-kwargs", '{"delay": -0.1}'], "delay"),
    (["--env-kwargs", '{"no_such_argument": 1}'], "no_such_argument"),
    (["--env-kwargs", '{"gait": "no_such_gait.csv"}'], "no_such_gait.csv"),
])
def test_usage_errors_exit_2_with_a_message_and_no_traceback(user_dir, args, message) -> None:
    full = ["--entries", "pd", *TINY, "--out", str(user_dir / "x"), *args]
    res = bench(full, cwd=user_dir, pythonpath=user_dir)
    assert res.returncode == 2, res.stderr
    assert message in res.stderr and "Traceback" not in res.stderr
    assert res.stdout == ""
    assert not (user_dir / "x" / "results.csv").exists()


def test_an_out_that_is_a_file_is_a_usage_error(tmp_path) -> None:
    target = tmp_path / "report.txt"
    target.write_text("keep me")
    res = bench(["--entries", "pd", *TINY, "--out", str(target)], cwd=tmp_path)
    assert res.returncode == 2
    assert "--out" in res.stderr and "is a file" in res.stderr and "Traceback" not in res.stderr
    assert target.read_text() == "keep me"


def test_help_documents_the_exit_status_and_user_entries(tmp_path) -> None:
    res = bench(["--help"], cwd=tmp_path)
    assert res.returncode == 0
    for text in ("exit status:", "0  every cell succeeded", "1  some cell failed", "2  usage error",
                 "module:callable", "brhl_gym.entries", "--env-kwargs", "open_closed_ilc_paper"):
        assert text in res.stdout, text


def test_a_module_callable_entry_runs_in_a_pool_and_resumes_under_its_own_name(user_dir) -> None:
    """A user's entry gives the same rows as the built-in it wraps, serially, with 2 workers and resumed."""
    entries = "user_entries:make_controller,pd,user_entries:Factory.scaled"
    args = ["--entries", entries, "--scenarios", "nominal", "--seeds", "0,1", "--iterations", "2", "--no-progress"]
    serial, pool = user_dir / "serial", user_dir / "pool"
    assert bench([*args, "--workers", "1", "--out", str(serial)], cwd=user_dir, pythonpath=user_dir).returncode == 0
    assert bench([*args, "--workers", "2", "--out", str(pool)], cwd=user_dir, pythonpath=user_dir).returncode == 0
    got = rows(pool)
    assert {r["entry"] for r in got} == {"user_entries:make_controller", "pd", "user_entries:Factory.scaled"}
    mine = [r["rms_deg"] for r in got if r["entry"] == "user_entries:make_controller"]
    assert mine == [r["rms_deg"] for r in got if r["entry"] == "pd"]  # the same PD controller
    assert mine != [r["rms_deg"] for r in got if r["entry"] == "user_entries:Factory.scaled"]
    assert [{k: v for k, v in r.items() if k != "wall_s"} for r in got] == \
        [{k: v for k, v in r.items() if k != "wall_s"} for r in rows(serial)]
    # resume: remove one finished cell of the user's entry; only that one is run again
    (cell,) = (pool / "cells").glob("user_entries%3Amake_controller__nominal__1.csv")
    cell.unlink()
    res = bench([*args, "--workers", "2", "--out", str(pool), "--resume"], cwd=user_dir, pythonpath=user_dir)
    assert res.returncode == 0 and "(5 resumed, 1 run, 0 copied" in res.stderr
    assert [r["rms_deg"] for r in rows(pool)] == [r["rms_deg"] for r in got]


def test_a_module_callable_entry_runs_on_ray(user_dir) -> None:
    pytest.importorskip("ray")
    out = user_dir / "ray"
    res = bench(["--entries", "user_entries:make_controller", *TINY, "--executor", "ray", "--out", str(out)],
                cwd=user_dir, pythonpath=user_dir, timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    assert [r["status"] for r in rows(out)] == ["ok", "ok"]


def test_an_installed_distribution_registers_named_entries(user_dir) -> None:
    """An entry point in the group ``brhl_gym.entries`` appears in --help and runs by name."""
    info = user_dir / "user_entries_dist-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: user-entries-dist\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[brhl_gym.entries]\nmy_pd = user_entries:make_controller\n")
    help_text = bench(["--help"], cwd=user_dir, pythonpath=user_dir).stdout
    assert "my_pd" in help_text.split("entries:", 1)[1]
    out = user_dir / "x"
    res = bench(["--entries", "my_pd,pd", *TINY, "--out", str(out)], cwd=user_dir, pythonpath=user_dir)
    assert res.returncode == 0, res.stderr
    got = rows(out)
    assert [r["rms_deg"] for r in got if r["entry"] == "my_pd"] == [r["rms_deg"] for r in got if r["entry"] == "pd"]


def test_env_kwargs_reach_every_scenario_and_the_report(tmp_path) -> None:
    base = ["--entries", "pd", "--scenarios", "nominal,mr_damper", "--seeds", "0", "--iterations", "1",
            "--workers", "1", "--no-progress"]
    plain, shifted = tmp_path / "plain", tmp_path / "shifted"
    assert bench([*base, "--out", str(plain)], cwd=tmp_path).returncode == 0
    res = bench([*base, "--out", str(shifted), "--env-kwargs", '{"delay": 0.2, "reference": "planned"}'],
                cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    a, b = rows(plain), rows(shifted)
    assert [r["scenario"] for r in a] == [r["scenario"] for r in b] == ["nominal", "mr_damper"]
    assert all(x["rms_deg"] != y["rms_deg"] for x, y in zip(a, b, strict=True))
    report = json.loads((shifted / "leaderboard.json").read_text())
    assert report["header"]["env_kwargs"] == {"delay": 0.2, "reference": "planned"}
    assert 'Environment arguments of every scenario: `{"delay": 0.2, "reference": "planned"}`' in res.stdout
    # the cells of another env are other files, so a resume into the same folder cannot mix them
    res = bench([*base, "--out", str(plain), "--resume", "--env-kwargs", '{"delay": 0.2, "reference": "planned"}'],
                cwd=tmp_path)
    assert res.returncode == 0 and "(0 resumed, 2 run, 0 copied" in res.stderr


def readme_example() -> tuple[str, str]:
    """The README's user-controller module and the command that puts it on the leaderboard."""
    text = (REPO / "README.md").read_text()
    section = text.split("## Your controller on the leaderboard", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    command = re.search(r"```bash\n(.*?)```", section, re.S).group(1).strip()
    return code, command


def test_the_readmes_user_controller_example_runs_as_written(tmp_path) -> None:
    code, command = readme_example()
    assert code.startswith("# my_controller.py")
    (tmp_path / "my_controller.py").write_text(code)
    assert command.startswith("PYTHONPATH=. brhl-bench ")
    args = shlex.split(command.removeprefix("PYTHONPATH=. brhl-bench ").replace("\\\n", " "))  # as a shell reads it
    res = bench([*args, "--no-progress"], cwd=tmp_path, pythonpath=tmp_path)
    assert res.returncode == 0, res.stderr
    out = tmp_path / args[args.index("--out") + 1]
    mine = [float(r["rms_deg"]) for r in rows(out)
            if r["entry"] == "my_controller:make_controller" and r["scenario"] == "nominal" and r["seed"] == "0"]
    pd = [float(r["rms_deg"]) for r in rows(out) if r["entry"] == "pd" and r["scenario"] == "nominal"
          and r["seed"] == "0"]
    assert mine[0] == pytest.approx(pd[0])  # the first trial is the PD controller's: nothing learned yet
    assert mine[-1] < 0.5 * mine[0]  # then it learns from trial to trial
    assert "`my_controller:make_controller`" in res.stdout


def test_python_m_brhl_benchmarks_is_the_same_command(tmp_path) -> None:
    res = subprocess.run([sys.executable, "-m", "brhl_benchmarks", "--entries", "pd", *TINY, "--out",
                          str(tmp_path / "x")], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.startswith("# BRHL leaderboard")
    res = subprocess.run([sys.executable, "-m", "brhl_benchmarks", "--iterations", "0"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2


def test_without_matplotlib_the_run_succeeds_without_figures(tmp_path) -> None:
    """A plain install has no matplotlib: the results and the report are written, the figures skipped."""
    code = ("import sys; sys.modules['matplotlib'] = None; from brhl_benchmarks.cli import main; "
            f"sys.exit(main(['--entries', 'pd', *{TINY!r}, '--out', {str(tmp_path / 'x')!r}]))")
    res = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "no figures: they need matplotlib" in res.stderr
    assert (tmp_path / "x" / "leaderboard.md").is_file() and not (tmp_path / "x" / "figures").exists()


def test_another_gait_period_runs_whole_trials(tmp_path) -> None:
    """--env-kwargs '{"period": 1.0}': 200-step trials, not cut at the registered 160 steps."""
    import csv
    import subprocess

    proc = subprocess.run(["brhl-bench", "--entries", "pd", "--scenarios", "mismatch", "--seeds", "0",
                           "--iterations", "2", "--env-kwargs", '{"period": 1.0}', "--out", str(tmp_path),
                           "--no-progress"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with (tmp_path / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [r["status"] for r in rows] == ["ok", "ok"]
