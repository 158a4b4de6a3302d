"""How far a change moved a leaderboard's results: two ``brhl-bench`` runs compared.

For a change of the physics (another solver setting through ``--env-kwargs``) or of the code: reads
both runs' ``leaderboard.json`` and prints, and saves as JSON,

* each run's wall time, raw step cost and overhead factors (its header);
* per scenario, the trials that blew up (terminated early), as the reports count them;
* over the (entry, scenario) pairs both runs have, the relative change of the mean E_RMS at iteration K
  where the first run's is below ``--under`` degrees (median, 90th percentile, largest), and the pairs
  that moved by more than ``--moved`` of their value;
* whether the ranking of the ``--scenario`` scenario (by mean E_RMS at K) keeps its first ``--top``.

    brhl-bench compare BASE OTHER [--under 3] [--moved 0.1] [--scenario nominal] [--top 8] [--out FILE]
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from brhl_gym.errors import ArgumentError


def read_board(folder: Path) -> dict:
    """``folder/leaderboard.json``, or an exit that names the missing file."""
    path = folder / "leaderboard.json"
    if not path.is_file():
        raise ArgumentError(f"{path} does not exist (give a brhl-bench --out folder)")
    return json.loads(path.read_text())


def header_summary(board: dict) -> dict:
    """What a run's header says of its cost: wall time, raw Track-v0 step, overhead factors, arguments."""
    h = board["header"]
    physics = h.get("physics", {})
    return {"commit": h["commit"], "cpu": h["cpu"], "wall_s": h["wall_s"], "env_kwargs": h.get("env_kwargs", {}),
            "raw_step_us": physics.get("raw_step_us", {}), "overhead_factor": physics.get("overhead_factor"),
            "overhead_factor_replayed": physics.get("overhead_factor_replayed")}


def last_iteration(board: dict) -> str:
    """The key of iteration K in the aggregates' ``rms_deg_at``."""
    return str(board["protocol"]["iterations"])


def compare(base: dict, other: dict, under: float, moved: float, scenario: str, top: int) -> dict:
    """The comparison described in the module docstring."""
    k = last_iteration(base)
    if last_iteration(other) != k:
        raise ArgumentError(f"the runs have different K ({k} and {last_iteration(other)} iterations)")
    a = {(r["entry"], r["scenario"]): r for r in base["aggregates"]}
    b = {(r["entry"], r["scenario"]): r for r in other["aggregates"]}
    common = [key for key in a if key in b]
    terminated: dict[str, list[int]] = {}
    for key in common:
        counts = terminated.setdefault(key[1], [0, 0])
        counts[0] += a[key]["terminated_trials"]
        counts[1] += b[key]["terminated_trials"]
    changes, moved_pairs = [], []
    for key in common:
        x, y = a[key]["rms_deg_at"][k]["mean"], b[key]["rms_deg_at"][k]["mean"]
        if x < under:
            change = abs(y - x) / x
            changes.append(change)
            if change > moved:
                moved_pairs.append({"entry": key[0], "scenario": key[1], "base": x, "other": y})

    def ranking(rows: dict) -> list[str]:
        ranked = sorted((key for key in common if key[1] == scenario),
                        key=lambda key: rows[key]["rms_deg_at"][k]["mean"])
        return [key[0] for key in ranked]

    rank_a, rank_b = ranking(a), ranking(b)
    return {
        "base": header_summary(base), "other": header_summary(other), "iteration": int(k), "pairs": len(common),
        "terminated_trials": {s: {"base": c[0], "other": c[1]} for s, c in sorted(terminated.items())},
        "rms_change": {"under_deg": under, "pairs": len(changes),
                       "median": float(np.median(changes)) if changes else None,
                       "p90": float(np.percentile(changes, 90)) if changes else None,
                       "max": float(max(changes)) if changes else None},
        "moved": {"threshold": moved, "pairs": moved_pairs},
        "ranking": {"scenario": scenario, "top": top, "base": rank_a[:top], "other": rank_b[:top],
                    "same_top": rank_a[:top] == rank_b[:top]},
    }


def summary_lines(result: dict) -> list[str]:
    """The comparison as the lines ``brhl-bench compare`` prints."""
    lines = []
    for side in ("base", "other"):
        h = result[side]
        lines.append(f"{side:5s} {h['commit']} {json.dumps(h['env_kwargs'])}: {h['wall_s']} s, overhead factor "
                     f"{h['overhead_factor']} (random-action raw) / {h['overhead_factor_replayed']} (own physics)")
    for s, c in result["terminated_trials"].items():
        lines.append(f"  {s:22s} trials blown up: {c['base']:5d} -> {c['other']:5d}")
    r = result["rms_change"]
    if r["pairs"]:
        lines.append(f"E_RMS@{result['iteration']} means under {r['under_deg']} deg ({r['pairs']} pairs): relative "
                     f"change median {r['median']:.2%}, 90th percentile {r['p90']:.2%}, largest {r['max']:.2%}")
    for p in result["moved"]["pairs"]:
        lines.append(f"  moved: {p['entry']} on {p['scenario']}: {p['base']:.3f} -> {p['other']:.3f} deg")
    g = result["ranking"]
    lines.append(f"{g['scenario']}'s first {g['top']}: {'the same' if g['same_top'] else 'changed'} "
                 f"({', '.join(g['base'])}{'' if g['same_top'] else ' -> ' + ', '.join(g['other'])})")
    return lines
