"""The leaderboard's figures, drawn from its aggregates (so they regenerate from ``results.csv`` alone).

- ``fig_headline.png`` and the curves and distributions (:mod:`brhl_benchmarks.report.aggregate_figures`):
  normalized aggregates of the best entry of each family, IQM and the fraction settled against the
  iteration, rank distributions, paired differences;
- ``fig_intervals.png``: per scenario, the IQM of E_RMS at iteration K with its 95 % bootstrap interval of
  the best entry of each family and of PD, sorted, coloured by family, the 2 deg threshold marked.
- ``fig_heatmap.png``: entries x scenarios, the IQM at K on a log colour scale, the value in each cell.
- ``fig3_rms_nominal.png``, ``fig4_rms_white_noise.png``: the paper's Fig. 3 and 4 (the three tuned ILC
  schemes, as the paper draws them), then a panel per family, and the RL agents' training curves
  against environment steps with the tuned open-closed ILC's iteration k at k x 160 steps.
- ``fig2_knee_tracking.png``: the paper's Fig. 2, knee tracking in the first and the last iteration.
- ``performance_profile.png``: the aggregates across scenarios (:mod:`brhl_benchmarks.report.intervals`).
- ``normalized_iqm.png``: the normalized IQM across scenarios per entry, hollow where it is not compared.

Without matplotlib (a plain ``pip install brhl-gym``), no figures: a line on stderr says so.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from brhl_benchmarks.entries import FAMILIES, family, rl_training_curve
from brhl_benchmarks.metrics import THRESHOLD_DEG
from brhl_benchmarks.report.intervals import REFERENCE
from brhl_benchmarks.report.markdown import ACROSS_TITLES
from brhl_benchmarks.report.ticks import finite_range, log_axis
from brhl_benchmarks.results import parse_rows
from brhl_benchmarks.scenarios import SCENARIOS

PAPER_SCHEMES = ("open_closed_ilc", "open_loop_ilc", "closed_loop_ilc")


def _final(rec: dict, k: int) -> tuple[float, float, float]:
    """IQM at iteration k and its interval (the single run's value, twice, for a deterministic cell)."""
    q = rec["rms_deg_at"][k]
    if not q["n"]:
        return math.nan, math.nan, math.nan
    if rec.get("deterministic"):
        return q["mean"], q["mean"], q["mean"]
    return q["iqm"], q["ci95"][0], q["ci95"][1]


def _panel_entries(recs: list[dict], k: int) -> list[dict]:
    """The best record of each family by IQM @k (training-seed entries aside), and PD's, best first."""
    best: dict[str, dict] = {}
    ranked = sorted((r for r in recs if "__seed" not in r["entry"] and not math.isnan(_final(r, k)[0])),
                    key=lambda r: _final(r, k)[0])
    for r in ranked:
        best.setdefault(family(r["entry"]), r)
    chosen = list(best.values()) + [r for r in ranked if r["entry"] == REFERENCE and r not in best.values()]
    return sorted(chosen, key=lambda r: _final(r, k)[0])


def interval_figure(aggregates: list[dict], protocol, folder: Path) -> Path:
    """One panel per scenario: IQM @K with its 95 % interval of the best entry of each family and PD.

    Three panels a row, 8-point labels, log axes labelled at a few values (:func:`~.ticks.log_axis`); the
    whole board is in the heatmap and the tables.
    """
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    k = protocol.iterations
    scenarios = [s for s in protocol.scenarios if any(r["scenario"] == s for r in aggregates)]
    cols = min(3, len(scenarios))
    rows = math.ceil(len(scenarios) / cols)
    panels = {s: _panel_entries([r for r in aggregates if r["scenario"] == s], k) for s in scenarios}
    n_rows = max((len(p) for p in panels.values()), default=1)
    fig, axes = plt.subplots(rows, cols, figsize=(4.0 * cols, (0.24 * n_rows + 1.0) * rows), squeeze=False)
    for ax, scenario in zip(axes.flat, scenarios, strict=False):
        recs = panels[scenario]
        values = []
        for y, r in enumerate(recs):
            mid, low, high = _final(r, k)
            colour = "black" if r["entry"] == REFERENCE else FAMILIES[family(r["entry"])]
            ax.plot([low, high], [y, y], color=colour, lw=5, alpha=0.45, solid_capstyle="butt")
            ax.plot([mid], [y], marker="|", color=colour, ms=11, mew=2)
            values += [mid, low, high]
        ax.set_yticks(range(len(recs)), [r["entry"] for r in recs], fontsize=8)
        ax.set_ylim(len(recs) - 0.5, -0.5)
        bounds = finite_range(values, [THRESHOLD_DEG])
        if bounds:
            ax.set_xlim(bounds[0] / 1.4, bounds[1] * 1.4)
        log_axis(ax, "x", most=4)
        ax.axvline(THRESHOLD_DEG, color="grey", lw=0.8, ls=":")
        held = " (held out)" if scenario in SCENARIOS and SCENARIOS[scenario].held_out else ""
        ax.set_title(scenario + held, fontsize=9)
        ax.tick_params(axis="x", labelsize=8)
        ax.grid(True, axis="x", alpha=0.25)
    for ax in list(axes.flat)[len(scenarios):]:
        ax.axis("off")
    for ax in axes[-1]:
        if ax.has_data():
            ax.set_xlabel(f"IQM E_RMS @{k} (deg)", fontsize=8)
    fig.tight_layout()
    handles = [Line2D([], [], color=c, lw=5, alpha=0.6, label=f) for f, c in FAMILIES.items() if f != "other"]
    handles.append(Line2D([], [], color="black", lw=5, alpha=0.6, label=REFERENCE))
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), fontsize=9, ncol=len(handles),
               frameon=False)
    fig.suptitle(f"E_RMS at iteration {k}: the best entry of each family and {REFERENCE} per scenario, IQM over "
                 f"seeds {list(protocol.seeds)} with 95 % bootstrap intervals\n(a deterministic cell: one run, "
                 "no interval; dotted: 2 deg; every entry: the heatmap and the tables)", fontsize=10, y=1.0,
                 va="bottom")
    path = folder / "fig_intervals.png"
    fig.savefig(path, dpi=100, bbox_inches="tight")
    plt.close(fig)
    return path


def heatmap(aggregates: list[dict], protocol, folder: Path) -> Path:
    """Entries x scenarios: the IQM of E_RMS @K on a log colour scale, its value in each cell."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    k = protocol.iterations
    scenarios = [s for s in protocol.scenarios if any(r["scenario"] == s for r in aggregates)]
    entries = [e for e in protocol.entries if any(r["entry"] == e for r in aggregates)]
    values = np.full((len(entries), len(scenarios)), np.nan)
    for r in aggregates:
        if r["entry"] in entries and r["scenario"] in scenarios:
            values[entries.index(r["entry"]), scenarios.index(r["scenario"])] = _final(r, k)[0]
    medians = [float(np.median(row[np.isfinite(row)])) if np.isfinite(row).any() else math.inf for row in values]
    order = np.argsort(medians, kind="stable")  # the best entries on top; an entry with no value last
    values, entries = values[order], [entries[i] for i in order]
    finite = values[np.isfinite(values) & (values > 0)]
    norm = LogNorm(vmin=max(finite.min(), 1e-3), vmax=finite.max()) if finite.size else None
    fig, ax = plt.subplots(figsize=(1.0 * len(scenarios) + 3, 0.3 * len(entries) + 1.8))
    image = ax.imshow(np.ma.masked_invalid(values), cmap="viridis_r", norm=norm, aspect="auto")
    for i in range(len(entries)):
        for j in range(len(scenarios)):
            v = values[i, j]
            text = "-" if not np.isfinite(v) else (f"{v:.2f}" if v < 10 else f"{v:.0f}")
            ax.text(j, i, text, ha="center", va="center", fontsize=6,
                    color="white" if np.isfinite(v) and norm is not None and norm(v) > 0.6 else "black")
    ax.set_xticks(range(len(scenarios)), scenarios, rotation=40, ha="right", fontsize=7)
    ax.set_yticks(range(len(entries)), entries, fontsize=7)
    fig.colorbar(image, ax=ax, label=f"IQM E_RMS @{k} (deg), log scale")
    ax.set_title(f"The whole board: IQM E_RMS at iteration {k} (-: the entry does not run there)", fontsize=9)
    fig.tight_layout()
    path = folder / "fig_heatmap.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def family_curves(aggregates: list[dict], protocol, folder: Path, scenario: str, name: str, title: str) -> Path | None:
    """The paper's figure (the three tuned ILC schemes), a panel per family, and the RL training curves."""
    import matplotlib.pyplot as plt


    recs = {r["entry"]: r for r in aggregates if r["scenario"] == scenario and r["mean_curve"]}
    if not recs:
        return None
    paper = [e for e in PAPER_SCHEMES if e in recs]
    panels = [("the paper's schemes (tuned)", paper)] if paper else []
    for fam in FAMILIES:
        members = [e for e in recs if family(e) == fam and "__seed" not in e]
        if members:
            panels.append((fam, members))
    # the RL training curves, a panel per RL family (the training-seed entries left out)
    training = [(fam, [e for e in recs if family(e) == fam and "__seed" not in e and rl_training_curve(e)])
                for fam in ("RL", "RL with memory")]
    training = [(fam, members) for fam, members in training if members]
    n = len(panels) + len(training)
    cols = 3
    fig, axes = plt.subplots(math.ceil(n / cols), cols, figsize=(15, 4 * math.ceil(n / cols)), squeeze=False)
    flat = list(axes.flat)
    for ax, (label, members) in zip(flat, panels, strict=False):
        for e in members:
            curve = recs[e]["mean_curve"]
            ax.plot(np.arange(1, len(curve) + 1), curve, marker=".", label=e)
        ax.set_title(label, fontsize=9)
        ax.set_yscale("log")
        ax.set_xlabel("iteration")
        ax.set_ylabel("E_RMS (deg)")
        ax.axhline(THRESHOLD_DEG, color="grey", lw=0.8, ls=":")
        ax.legend(fontsize=7)
    for ax, (label, members) in zip(flat[len(panels):], training, strict=False):
        for e in members:
            curve = rl_training_curve(e)
            ax.plot([max(c["steps"], 1) for c in curve], [c["rms_deg"] for c in curve], label=e)
        if "open_closed_ilc" in recs:
            ilc = recs["open_closed_ilc"]["mean_curve"]
            ax.plot(np.arange(1, len(ilc) + 1) * 160, ilc, "k--", label="open_closed_ilc, iteration k at k x 160")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.axhline(THRESHOLD_DEG, color="grey", lw=0.8, ls=":")
        ax.set_xlabel("environment steps")
        ax.set_ylabel("E_RMS during training (deg)")
        ax.set_title(f"{label}: training curves (their own evaluation seeds)", fontsize=9)
        ax.legend(fontsize=6)
    for ax in flat[n:]:
        ax.axis("off")
    fig.suptitle(f"{title}, mean over seeds {list(protocol.seeds)}, K = {protocol.iterations}")
    fig.tight_layout()
    path = folder / name
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def knee_tracking(protocol, out: Path, folder: Path) -> Path | None:
    """The paper's Fig. 2 from the saved arrays of the first open-closed (else any) nominal cell."""
    import matplotlib.pyplot as plt

    k = protocol.iterations
    entry = next((e for e in ("open_closed_ilc", *protocol.entries) if e in protocol.entries), None)
    npz = out / "cells" / f"{entry}__nominal__{protocol.seeds[0]}.npz"
    if entry is None or not npz.is_file():
        return None
    data = np.load(npz)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    for ax, which, label in zip(axes, ("first", "last"), ("iteration 1", f"iteration {k}"), strict=True):
        ax.plot(data[f"{which}_time"], np.degrees(data[f"{which}_reference"]), label="reference (master, delayed)")
        ax.plot(data[f"{which}_time"], np.degrees(data[f"{which}_knee"]), ls="--", label="bionic knee")
        ax.set_title(f"{entry}, {label}")
        ax.set_xlabel("t (s)")
    axes[0].set_ylabel("relative knee angle (deg)")
    axes[0].legend(fontsize=8)
    fig.suptitle("Fig. 2: tracking of the relative knee angle, nominal")
    fig.tight_layout()
    path = folder / "fig2_knee_tracking.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def profile_figure(result: dict, folder: Path) -> list[Path]:
    """Performance profiles of every entry, one panel per scenario set."""
    import matplotlib.pyplot as plt

    if not result:
        return []
    fig, axes = plt.subplots(1, len(result), figsize=(7 * len(result), 5), squeeze=False)
    colours = plt.cm.tab20(np.linspace(0, 1, 20))

    for ax, (name, res) in zip(axes[0], result.items(), strict=True):
        for i, e in enumerate(res["order"]):
            prof = res["profiles"][e]
            line, = ax.plot(prof["tau_deg"], prof["fraction"], label=e, color=colours[i % 20])
            ax.fill_between(prof["tau_deg"], prof["low"], prof["high"], color=line.get_color(), alpha=0.15)
        ax.set_xscale("log")
        ax.set_xlabel("tau: E_RMS threshold (deg)")
        ax.set_ylabel("fraction of runs x scenarios with E_RMS < tau")
        ax.set_title(f"{ACROSS_TITLES.get(name, name)} ({len(res['seeds'])} seeds x {len(res['scenarios'])})")
        ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    path = folder / "performance_profile.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def normalized_figure(result: dict, folder: Path) -> list[Path]:
    """Normalized IQM (a fraction of PD's error) with its 95 % interval per entry, one panel per scenario set.

    An entry left out of the comparisons (a learned agent with too few training seeds) is drawn hollow.
    """
    import matplotlib.pyplot as plt

    sets = {name: res for name, res in result.items() if res.get("normalized")}
    if not sets:
        return []
    n_entries = max(len(res["order"]) for res in sets.values())
    fig, axes = plt.subplots(1, len(sets), figsize=(6 * len(sets), 0.25 * n_entries + 1.5), squeeze=False)
    for ax, (name, res) in zip(axes[0], sets.items(), strict=True):
        order = sorted(res["order"], key=lambda e: res["normalized"][e]["iqm"])
        out_of = set(res.get("not_compared", []))
        for y, e in enumerate(order):
            a = res["normalized"][e]
            colour = FAMILIES[family(e)]
            ax.plot(a["iqm_ci95"], [y, y], color=colour, lw=4, alpha=0.45, solid_capstyle="butt")
            ax.plot([a["iqm"]], [y], marker="o", ms=5, color=colour,
                    markerfacecolor="white" if e in out_of else colour)
        ax.axvline(1.0, color="0.5", lw=0.8, ls="--")
        ax.set_yticks(range(len(order)), order, fontsize=7)
        ax.invert_yaxis()
        ax.set_xscale("log")
        ax.set_xlabel(f"IQM of E_RMS over {res.get('normalized_by') or 'pd'}'s (1 = PD; lower is better)")
        ax.set_title(f"{ACROSS_TITLES.get(name, name)} ({len(res['seeds'])} seeds x {len(res['scenarios'])})",
                     fontsize=9)
    fig.tight_layout()
    path = folder / "normalized_iqm.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def figures(aggregates: list[dict], protocol, out: Path, across_scenarios: dict | None = None,
            rows: list[dict] | None = None) -> list[Path]:
    """Every figure of the module docstring, in ``out/figures``; the paths written.

    ``rows``: the raw rows, for the curves over iterations (read from ``out/results.csv`` when not given).
    """
    try:
        import matplotlib
    except ImportError:
        print("brhl-bench: no figures: they need matplotlib (pip install 'brhl-gym[bench]')", file=sys.stderr)
        return []
    matplotlib.use("Agg")
    from brhl_benchmarks.report.aggregate_figures import curve_figures, headline_figure

    folder = out / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    across = across_scenarios or {}
    written = [headline_figure(across, folder, protocol.iterations) if across else None,
               interval_figure(aggregates, protocol, folder), heatmap(aggregates, protocol, folder)]
    for scenario, name, title in (("nominal", "fig3_rms_nominal.png", "Fig. 3: E_RMS, nominal"),
                                  ("white_noise", "fig4_rms_white_noise.png", "Fig. 4: E_RMS, white noise")):
        written.append(family_curves(aggregates, protocol, folder, scenario, name, title))
    written.append(knee_tracking(protocol, out, folder))
    written += profile_figure(across, folder)
    written += normalized_figure(across, folder)
    if across:
        if rows is None and (out / "results.csv").is_file():
            rows = parse_rows((out / "results.csv").read_text())
        written += curve_figures(rows or [], protocol, across, folder)
    return [p for p in written if p is not None]


__all__ = ["figures", "family_curves", "heatmap", "interval_figure", "knee_tracking", "normalized_figure",
           "profile_figure"]
