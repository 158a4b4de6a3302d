"""Where a result came from: the commit, the CPU, the date and the command of a run, and JSON saving."""

from __future__ import annotations

import datetime
import json
import os
import platform
import subprocess
from pathlib import Path

import brhl_gym


def git_commit() -> str:
    """The checkout's commit, with "-dirty" when the code differs from it (results folders aside).

    Of the working directory's checkout, else of this file's folder's; "unknown" outside git.
    """
    for where in (Path.cwd(), Path(__file__).parent):
        try:
            head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                  check=True, cwd=where).stdout.strip()
            changed = subprocess.run(["git", "status", "--porcelain", "--", ".", ":(exclude)benchmarks/results",
                                      ":(exclude)runs"], capture_output=True, text=True, check=True,
                                     cwd=where).stdout.strip()
            return head + ("-dirty" if changed else "")
        except (OSError, subprocess.CalledProcessError):
            continue
    return "unknown"


def cpu_name() -> str:
    """The CPU's model name (Linux), else what ``platform`` knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def utc_now() -> str:
    """The date and time, to the minute, in UTC."""
    return datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")


def header(command: str, wall_s: float) -> dict:
    """Version, commit, date, CPU and the exact command of a run."""
    return {"brhl_gym": brhl_gym.__version__, "commit": git_commit(), "date": utc_now(),
            "cpu": f"{cpu_name()} ({os.cpu_count()} cores)", "python": platform.python_version(), "command": command,
            "wall_s": round(wall_s, 1)}


def save_json(path: Path, data) -> None:
    """Write ``data`` as indented JSON to ``path`` (folders created) and say so."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")
    print(f"saved {path}")
