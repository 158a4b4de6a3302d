"""The leaderboard from raw per-iteration rows: metrics, aggregation over seeds, tables and figures.

Per entry and scenario, over seeds: iterations to E_RMS < 2 deg (the paper's stopping rule; a seed that
never gets there counts as K + 1 and the count of seeds that did is reported), E_RMS after iterations 1,
10 and K, peak knee error and effort at K, the largest rise of E_RMS from one iteration to the next
(monotonicity), and wall time per iteration. Each as mean +- std and as IQM (the mean of the middle 50 %,
``scipy.stats.trim_mean``) with a 95 % percentile bootstrap interval (``scipy.stats.bootstrap``).
"""

from __future__ import annotations

import datetime
import json
import math
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
from scipy import stats

THRESHOLD_DEG = 2.0
"""The paper's stopping rule: E_RMS < 2 deg."""
THRESHOLDS_DEG = (2.0, 1.0, 0.5)
"""The thresholds of the Table 1 section: the paper's and two stricter ones, where the schemes separate."""
PAPER_TABLE1 = {"open_loop_ilc": 15, "closed_loop_ilc": 17, "open_closed_ilc": 9}
"""The paper's Table 1: iterations to E_RMS < 2."""


def iterations_to(curve, threshold: float = THRESHOLD_DEG) -> int | None:
    """The first iteration (1-based) whose E_RMS is below ``threshold``, or None (not reached): first touch."""
    return next((k for k, v in enumerate(curve, start=1) if v < threshold), None)


def settled_at(curve, threshold: float = THRESHOLD_DEG) -> int | None:
    """The first iteration (1-based) from which E_RMS stays below ``threshold`` to the end, or None.

    Unlike :func:`iterations_to`, a lucky dip below the threshold that does not last is not counted.
    """
    k = None
    for i, v in enumerate(curve, start=1):
        if v < threshold:
            k = i if k is None else k
        else:
            k = None
    return k


def max_rise(curve) -> float:
    """The largest increase of E_RMS from one iteration to the next (0 for a non-increasing curve)."""
    diffs = np.diff(np.asarray(curve, dtype=float))
    return float(max(0.0, np.max(diffs))) if diffs.size else 0.0


def iqm(values, axis: int = -1):
    """Interquartile mean: the mean of the middle 50 % of the values (along ``axis``)."""
    out = stats.trim_mean(np.asarray(values, dtype=float), 0.25, axis=axis)
    return float(out) if np.ndim(out) == 0 else out


def summary(values, seed: int = 0) -> dict:
    """mean, sample std, IQM and the IQM's 95 % bootstrap interval of per-seed values (NaN-free).

    The IQM is scipy's ``trim_mean(x, 0.25)``, rliable's definition: a quarter of the values, rounded
    down, cut from each end (the middle 3 of 5 seeds). The std is the sample std (ddof = 1), NaN for one
    value.
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return {"mean": math.nan, "std": math.nan, "iqm": math.nan, "ci95": [math.nan, math.nan], "n": 0}
    out = {"mean": float(np.mean(x)), "std": float(np.std(x, ddof=1)) if x.size > 1 else math.nan, "iqm": iqm(x),
           "n": int(x.size)}
    if x.size < 2 or np.ptp(x) == 0.0:
        out["ci95"] = [out["iqm"], out["iqm"]]
    else:
        res = stats.bootstrap((x,), iqm, confidence_level=0.95, n_resamples=2000, method="percentile",
                              random_state=np.random.default_rng(seed), vectorized=True)
        out["ci95"] = [float(res.confidence_interval.low), float(res.confidence_interval.high)]
    return out


def aggregate(rows: list[dict], iterations: int) -> list[dict]:
    """One record per (entry, scenario) in the order the rows come, from the raw rows."""
    from brhl_benchmarks.entries import in_sample

    groups: dict[tuple[str, str], dict[int, list[dict]]] = {}
    for r in rows:
        groups.setdefault((r["entry"], r["scenario"]), {}).setdefault(r["seed"], []).append(r)
    out = []
    at = sorted({1, min(10, iterations), iterations})
    for (entry, scenario), seeds in groups.items():
        # a cell that raised is a failure; a trial that terminated (a physics blow-up) is a result
        failed = [s for s, rs in seeds.items() if any(r["status"].startswith("failed") for r in rs)]
        ok = {s: sorted(rs, key=lambda r: r["iteration"]) for s, rs in seeds.items() if s not in failed}
        curves = {s: [r["rms_deg"] for r in rs] for s, rs in ok.items()}
        # a trial that blew up never counts as below the threshold, whatever its partial error
        # a deterministic cell (the environment and the controller draw nothing) gives the same rows for every
        # seed: it is one run, not a sample of them
        signature = {s: tuple((r["rms_deg"], r["status"]) for r in rs) for s, rs in ok.items()}
        deterministic = len(ok) > 1 and len(set(signature.values())) == 1
        if deterministic:
            keep = min(ok)
            ok, curves = {keep: ok[keep]}, {keep: curves[keep]}
        ok_curves = {s: [r["rms_deg"] if r["status"] == "ok" else math.inf for r in rs] for s, rs in ok.items()}
        reached_at = {f"{t:g}": {s: iterations_to(c, t) for s, c in ok_curves.items()} for t in THRESHOLDS_DEG}
        reached = reached_at[f"{THRESHOLD_DEG:g}"]
        settled = {f"{t:g}": {s: settled_at(c, t) for s, c in ok_curves.items()} for t in THRESHOLDS_DEG}
        rec = {
            "entry": entry, "scenario": scenario, "in_sample": in_sample(entry, scenario),
            "seeds": sorted(seeds), "failed_seeds": sorted(failed),
            "deterministic": deterministic, "runs": len(ok),
            "settling": {t: {"settled": sum(v is not None for v in d.values()), "of": len(d),
                             "median": float(np.median([v for v in d.values() if v is not None]))
                             if any(v is not None for v in d.values()) else None} for t, d in settled.items()},
            "failures": {s: next(r["status"] for r in seeds[s] if r["status"].startswith("failed")) for s in failed},
            "terminated_trials": sum(r["status"].startswith("terminated") for rs in ok.values() for r in rs),
            "iterations_to_2deg": summary([reached[s] or iterations + 1 for s in ok]),
            "reached": sum(v is not None for v in reached.values()),
            "iterations_to": {t: summary([r[s] or iterations + 1 for s in ok]) for t, r in reached_at.items()},
            "reached_at": {t: sum(v is not None for v in r.values()) for t, r in reached_at.items()},
            "rms_deg_at": {k: summary([c[k - 1] for c in curves.values() if len(c) >= k]) for k in at},
            "peak_err_deg": summary([rs[-1]["peak_err_deg"] for rs in ok.values()]),
            "effort_rms_nm": summary([rs[-1]["effort_rms_nm"] for rs in ok.values()]),
            "max_rise_deg": summary([max_rise(c) for c in curves.values()]),
            "wall_s_per_iteration": summary([np.mean([r["wall_s"] for r in rs]) for rs in ok.values()]),
            "mean_curve": np.mean([c for c in curves.values()], axis=0).tolist() if curves else [],
        }
        out.append(rec)
    return out


def _git_commit() -> str:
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


def header(command: str, wall_s: float) -> dict:
    """Version, commit, date, CPU and the exact command of a run."""
    import os

    import brhl_gym

    return {"brhl_gym": brhl_gym.__version__, "commit": _git_commit(),
            "date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "cpu": f"{cpu_name()} ({os.cpu_count()} cores)", "python": platform.python_version(), "command": command,
            "wall_s": round(wall_s, 1)}


def _fmt(s: dict, digits: int = 2) -> str:
    if not s["n"]:
        return "-"
    if s["n"] == 1:
        return f"{s['mean']:.{digits}f}"
    return f"{s['mean']:.{digits}f} ± {s['std']:.{digits}f}"


def _settles(rec: dict, threshold: float = THRESHOLD_DEG) -> str:
    """Median settling iteration among the runs that settle, and how many of how many did."""
    st = rec["settling"][f"{threshold:g}"]
    if st["settled"] == 0:
        return f"not settled (0/{st['of']})"
    median = f"{st['median']:g}"
    return f"{median} ({st['settled']}/{st['of']})"


def markdown(aggregates: list[dict], protocol, head: dict, across_scenarios: dict | None = None) -> str:
    """The leaderboard page."""
    k = protocol.iterations
    ten = min(10, k)
    mid = f" @{ten} |" if 1 < ten < k else ""
    lines = ["# BRHL leaderboard", "",
             f"brhl-gym {head['brhl_gym']}, commit {head['commit']}, {head['date']}, {head['cpu']}, "
             f"Python {head['python']}; {head['wall_s']} s.", "", f"Command: `{head['command']}`", "",
             f"Seeds {list(protocol.seeds)}, K = {k} iterations. E_RMS: the bionic knee's RMS error on the 0.02 s "
             "grid (deg). Values: mean ± sample std over the seeds' runs. A cell whose runs are identical for "
             "every seed (nothing random in the scenario or the controller) is one run: its values stand alone "
             "and its interval reads 'deterministic'. 'Settles < 2°': the median, over the runs that settle, "
             f"of the first iteration from which E_RMS stays below {THRESHOLD_DEG:g}° to iteration K, and how many "
             "runs settle (first touch, the first iteration below, is in leaderboard.json). A trial that blew up "
             "(terminated by the environment) is scored over the whole trial with its last error held. IQM: the "
             "mean of the runs with a quarter cut from each end (rliable's; the middle 3 of 5), with a 95 % "
             "percentile bootstrap interval over the runs: with 5 runs it cannot reach beyond their range. "
             "*In-sample* marks a row whose scenario selected the entry's preset or trained its agent (on other "
             "seeds where the scenario is random): the tuned ILC presets on `nominal` and `white_noise`, "
             "norm-optimal ILC also on `mismatch`, `open_closed_ilc_auto` on the nominal model, the RL agents "
             "on `nominal` (the memory agents on `combined`'s disturbances). The `heldout_` scenarios are "
             "out-of-sample for every entry.", ""]
    if head.get("env_kwargs"):
        lines[5:5] = [f"Environment arguments of every scenario: `{json.dumps(head['env_kwargs'])}`", ""]
    if head.get("physics"):
        ph = head["physics"]
        costs = ", ".join(f"{k} {v:g} µs" for k, v in ph["raw_step_us"].items())
        replayed = ""
        if ph.get("overhead_factor_replayed") is not None and ph.get("replays"):
            kinds = ", ".join(f"{k} {v:g} µs" for k, v in ph["raw_step_us_replayed"].items())
            replayed = (f" Against the cells' own physics, each cell's last trial replayed raw ({kinds} per step, "
                        f"means over the cells; {ph['replays_identical']} of {ph['replays']} replays ended in their "
                        f"trial's state bit for bit): {ph['physics_replayed_s']:g} s, overhead factor "
                        f"{ph['overhead_factor_replayed']}.")
        lines[5:5] = [f"Raw PyBullet control step on a trial of random actions, measured at the run's start "
                      f"(and at its end: the lower of the two): {costs}. {ph['cells_run']} cells "
                      f"run on {ph['workers']} worker(s) in {ph['cells_wall_s']:g} s for {ph['physics_s']:g} s "
                      f"of raw physics: overhead factor {ph['overhead_factor']} (wall x workers / physics)."
                      + replayed
                      + (f" {ph['cells_copied']} cells of scenarios without randomness were not run: for each "
                         "entry there, the first two seeds gave bit-identical rows and arrays, and the other "
                         "seeds' cells are copies of the first's (`cells/*.copy.json`, no wall time)."
                         if ph.get("cells_copied") else ""), ""]
    if "report_regenerated" in head:
        lines[4:4] = [f"Report regenerated from these results: {head['report_regenerated']}", ""]
    for scenario in protocol.scenarios:
        recs = [r for r in aggregates if r["scenario"] == scenario]
        recs.sort(key=lambda r: (r["rms_deg_at"][k]["iqm"] if r["rms_deg_at"][k]["n"] else math.inf))
        lines += [f"## {scenario}", "",
                  f"| entry | settles < 2° | E_RMS @1 |{mid} @{k} | IQM @{k} [95 % CI] | peak @{k} | "
                  f"effort @{k} (N·m) | max rise | s/iteration |",
                  "|---|---|---|" + ("---|" if mid else "") + "---|---|---|---|---|---|"]
        for r in recs:
            q = r["rms_deg_at"][k]
            ci = f"{q['iqm']:.2f} [{q['ci95'][0]:.2f}, {q['ci95'][1]:.2f}]" if q["n"] else "-"
            if r.get("deterministic"):
                ci = "deterministic"
            failed = f" ({len(r['failed_seeds'])} failed)" if r["failed_seeds"] else ""
            if r["terminated_trials"]:
                failed += f" ({r['terminated_trials']} trials blew up)"
            middle = f" {_fmt(r['rms_deg_at'][ten])} |" if mid else ""
            if r.get("in_sample"):
                failed += " *in-sample*"
            lines.append(f"| `{r['entry']}`{failed} | {_settles(r)} | {_fmt(r['rms_deg_at'][1])} |{middle} "
                         f"{_fmt(q)} | {ci} | {_fmt(r['peak_err_deg'])} | "
                         f"{_fmt(r['effort_rms_nm'], 1)} | {_fmt(r['max_rise_deg'])} | "
                         f"{_fmt(r['wall_s_per_iteration'], 3)} |")
        lines.append("")
    table1 = [r for r in aggregates if r["entry"] in PAPER_TABLE1 and r["scenario"] in ("nominal", "white_noise")]
    if table1:
        present = [s for s in ("nominal", "white_noise") if any(r["scenario"] == s for r in table1)]
        columns = [f"{s} < {t:g}°" for s in present for t in THRESHOLDS_DEG]
        lines += ["## The paper's Table 1 from these runs", "",
                  f"Iterations to settle below {', '.join(f'{t:g}°' for t in THRESHOLDS_DEG)} (median over the "
                  "runs that settle, and how many do; the paper's Table 1 is for "
                  f"{THRESHOLD_DEG:g}°, the stricter thresholds show where the schemes separate). The tuned "
                  "presets were selected on this environment (nominal and white noise, tuning seeds 1000-1002), so "
                  "these rows are in-sample for the tuning.", "",
                  "| scheme | paper (< 2°) | " + " | ".join(columns) + " |", "|---|---|" + "---|" * len(columns)]
        for entry in PAPER_TABLE1:
            cells = [_settles(r, t) for s in present for r in table1 if r["entry"] == entry and r["scenario"] == s
                     for t in THRESHOLDS_DEG]
            if cells:
                lines.append(f"| `{entry}` | {PAPER_TABLE1[entry]} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += across_markdown(across_scenarios or {}, protocol)
    return "\n".join(lines)


def across(rows: list[dict], protocol) -> dict:
    """Aggregates across scenarios (:mod:`brhl_benchmarks.intervals`): every Track-v0 scenario, and the held-out ones.

    Without rliable (a plain ``pip install brhl-gym``), none: a line on stderr says so.
    """
    try:
        import rliable  # noqa: F401
    except ImportError:
        print("brhl-bench: no aggregates across scenarios: they need rliable (pip install 'brhl-gym[bench]')",
              file=sys.stderr)
        return {}
    from brhl_benchmarks.intervals import across_scenarios
    from brhl_benchmarks.scenarios import HELD_OUT, env_id

    track = [s for s in protocol.scenarios if env_id(s) == "BRHL/Track-v0"]
    sets = {"track": track, "held_out": [s for s in track if s in HELD_OUT]}
    return across_scenarios(rows, {k: v for k, v in sets.items() if v}, protocol.iterations, list(protocol.entries))


ACROSS_TITLES = {"track": "every Track-v0 scenario", "held_out": "the held-out scenarios"}


def across_markdown(result: dict, protocol) -> list[str]:
    """The section of the aggregates across scenarios."""
    if not result:
        return []
    from brhl_benchmarks.entries import in_sample

    k = protocol.iterations
    lines = ["## Across scenarios", "",
             f"Scores: E_RMS @{k} (deg) of every run, a matrix of runs (seeds) x scenarios per entry, aggregated "
             "with rliable: the IQM over all runs and scenarios and the median of the scenarios' means, with 95 % "
             "stratified bootstrap intervals (seeds resampled within each scenario, 2000 draws); a deterministic "
             "scenario enters as the same value in every row. P(A < B): paired probability of improvement, per "
             "scenario the fraction of seeds on which A ends lower than B (ties half), averaged over scenarios, "
             "with a 95 % interval from resampling the seeds jointly. With 5 seeds per scenario the intervals are "
             "wide: a difference whose intervals overlap is not established. Performance profiles: "
             "`leaderboard.json` and "
             "`figures/performance_profile.png`.", ""]
    for name, res in result.items():
        lines += [f"### {ACROSS_TITLES.get(name, name)}: {len(res['seeds'])} seeds x {len(res['scenarios'])} "
                  f"scenarios ({', '.join(res['scenarios'])})", "",
                  f"| entry | runs per scenario | IQM @{k} [95 % CI] | median @{k} [95 % CI] | in-sample scenarios "
                  "among them |", "|---|---|---|---|---|"]
        for e in res["order"]:
            a = res["aggregates"][e]
            own = [s for s in res["scenarios"] if in_sample(e, s)]
            runs = f"{a['runs']}" + (f" ({a['training_seeds']} training seeds)" if a["training_seeds"] > 1 else "")
            lines.append(f"| `{e}` | {runs} | {a['iqm']:.3f} [{a['iqm_ci95'][0]:.3f}, {a['iqm_ci95'][1]:.3f}] | "
                         f"{a['median']:.3f} [{a['median_ci95'][0]:.3f}, {a['median_ci95'][1]:.3f}] | "
                         f"{', '.join(own) or '-'} |")
        lines += ["", "| A | B | P(A < B) [95 % CI] |", "|---|---|---|"]
        for c in res["probability_of_improvement"]:
            ci = f"[{c['ci95'][0]:.2f}, {c['ci95'][1]:.2f}]"
            lines.append(f"| `{c['a']}` | `{c['b']}` | {c['p_a_better']:.2f} {ci} |")
        lines.append("")
    return lines


def save_json(path: Path, data) -> None:
    """Write ``data`` as indented JSON to ``path`` (folders created) and say so."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")
    print(f"saved {path}")


def write_report(rows: list[dict], protocol, out: Path, command: str, wall_s: float,
                 physics: dict | None = None) -> dict:
    """``leaderboard.md``, ``leaderboard.json``, the figures and ``leaderboard.html`` in ``out``; returns them.

    ``physics``: the run's raw step costs and overhead factor (:func:`brhl_benchmarks.run.physics_overhead`).
    """
    aggregates = aggregate(rows, protocol.iterations)
    head = header(command, wall_s) | {"env_kwargs": json.loads(protocol.env_kwargs or "{}")}
    if physics:
        head["physics"] = physics
    across_scenarios = across(rows, protocol)
    md = markdown(aggregates, protocol, head, across_scenarios)
    (out / "leaderboard.md").write_text(md + "\n")
    data = {"header": head, "protocol": {"entries": list(protocol.entries), "scenarios": list(protocol.scenarios),
                                         "seeds": list(protocol.seeds), "iterations": protocol.iterations,
                                         "env_kwargs": protocol.env_kwargs},
            "aggregates": aggregates, "across_scenarios": across_scenarios}
    (out / "leaderboard.json").write_text(json.dumps(data, indent=1, default=str) + "\n")
    from brhl_benchmarks.figures import figures
    from brhl_benchmarks.page import write_page

    figs = figures(aggregates, protocol, out, across_scenarios)
    write_page(out)
    return {"markdown": md, "data": data, "figures": [str(f) for f in figs]}


def regenerate(out: Path) -> dict:
    """Rewrite the report of ``out`` from its ``results.csv``, keeping the run's header."""
    from brhl_benchmarks.run import Protocol, parse_rows

    old = json.loads((out / "leaderboard.json").read_text())
    p = old["protocol"]
    protocol = Protocol(tuple(p["entries"]), tuple(p["scenarios"]), tuple(p["seeds"]), p["iterations"],
                        p.get("env_kwargs", ""))
    rows = parse_rows((out / "results.csv").read_text())
    command = f"`python -m brhl_benchmarks.report {out}`"
    head = old["header"] | {"report_regenerated": f"{command} at commit {_git_commit()}, "
                            f"{datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')}"}
    aggregates = aggregate(rows, protocol.iterations)
    across_scenarios = across(rows, protocol)
    md = markdown(aggregates, protocol, head, across_scenarios)
    (out / "leaderboard.md").write_text(md + "\n")
    data = {"header": head, "protocol": p, "aggregates": aggregates, "across_scenarios": across_scenarios}
    (out / "leaderboard.json").write_text(json.dumps(data, indent=1, default=str) + "\n")
    from brhl_benchmarks.figures import figures
    from brhl_benchmarks.page import write_page

    figures(aggregates, protocol, out, across_scenarios)
    write_page(out)
    return {"markdown": md, "data": data}


if __name__ == "__main__":  # python -m brhl_benchmarks.report OUT: the report again, from OUT/results.csv
    import sys

    print(regenerate(Path(sys.argv[1]))["markdown"])
