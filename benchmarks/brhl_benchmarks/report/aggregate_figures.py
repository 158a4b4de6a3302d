"""The headline figure and the curves and distributions, for the best entry of each family.

The entries drawn are the best of each family (:data:`~brhl_benchmarks.entries.FAMILIES`) by normalized
IQM over every ideal-knee Track-v0 scenario (:func:`~brhl_benchmarks.report.curves.best_per_family`: the
set the board picks its leaders on), so that at most one row or line per family is drawn; PD, the
reference of the normalized scores, is drawn where it is not 1 by definition.

- ``fig_headline.png``: rliable's interval-estimate plot (``rliable.plot_utils.plot_interval_estimates``)
  of the normalized IQM and median (E_RMS@K over PD's on the same seed) with the board's 95 % intervals,
  on the held-out scenarios and on every ideal-knee Track-v0 scenario;
- ``fig_iqm_iterations.png``: the normalized IQM against the iteration over the held-out set, the Track
  set and the actuator change, with bootstrap bands (``rliable.plot_utils.plot_sample_efficiency_curve``);
- ``fig_iqm_iterations_scenarios.png``: the IQM of E_RMS (deg) against the iteration, a panel per scenario;
- ``fig_settled.png``: the fraction of runs x scenarios settled below 2 deg by iteration (censored at K);
- ``fig_ranks.png``: the probability of each rank, per scenario set;
- ``fig_paired_differences.png``: for each of the board's comparisons, A - B (deg) per scenario, paired on
  seed, with 95 % intervals.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from brhl_benchmarks.entries import FAMILIES, base_entry, family
from brhl_benchmarks.metrics import THRESHOLD_DEG
from brhl_benchmarks.report.curves import (
    best_per_family,
    blown_up,
    iqm_curves,
    paired_differences,
    rank_distributions,
    score_cubes,
    settled_by,
    settled_curves,
    stacks_of,
)
from brhl_benchmarks.report.intervals import REFERENCE, normalize
from brhl_benchmarks.report.ticks import finite_range, log_axis
from brhl_benchmarks.scenarios import SCENARIOS

SETS = ("held_out", "track", "actuator_change")
"""The scenario sets of the aggregates across scenarios, in the order the figures draw them."""
SHORT = {"held_out": "held-out scenarios", "track": "all ideal-knee Track scenarios",
         "actuator_change": "actuator change (MR damper)"}
"""Short panel titles of the sets."""
TITLE = {"held_out": "held out", "track": "all Track", "actuator_change": "MR damper"}
"""The headline's shortest titles of the sets."""
PD_STYLE = {"color": "black", "ls": "--"}


def _colour(entry: str) -> str:
    return PD_STYLE["color"] if entry == REFERENCE else FAMILIES[family(entry)]


def _save(fig, path: Path, dpi: int = 100) -> Path:
    import matplotlib.pyplot as plt

    fig.savefig(path, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return path


def headline_figure(result: dict, folder: Path, iterations: int | None = None) -> Path | None:
    """The normalized IQM and median, best of each family, on two sets: rliable's interval-estimate panel."""
    from rliable import plot_utils

    chosen = best_per_family(result)
    sets = [s for s in ("held_out", "track") if s in result and result[s].get("normalized")]
    if not chosen or not sets:
        return None
    labels, points, intervals, colours, hollow = [], {}, {}, {}, set()
    for fam, e, compared in chosen:
        label = f"{e} ({fam})" if compared else f"{e} ({fam}) †"
        p, lo, hi = [], [], []
        for s in sets:
            n = result[s]["normalized"].get(e)
            for key in ("iqm", "median"):
                p.append(n[key] if n else math.nan)
                lo.append(n[f"{key}_ci95"][0] if n else math.nan)
                hi.append(n[f"{key}_ci95"][1] if n else math.nan)
        labels.append(label)
        points[label], intervals[label], colours[label] = np.array(p), np.array([lo, hi]), FAMILIES[fam]
        if not compared:
            hollow.add(label)
    # rliable draws the first algorithm at the bottom: the worst first, the best on top
    labels.sort(key=lambda lab: -points[lab][0] if math.isfinite(points[lab][0]) else -math.inf)
    names = [f"{m}, {TITLE[s]} ({len(result[s]['scenarios'])})" for s in sets for m in ("IQM", "median")]
    fig, axes = plot_utils.plot_interval_estimates(
        points, intervals, names, algorithms=labels, colors=colours, subfigure_width=2.7, row_height=0.5,
        xlabel_y_coordinate=-0.3 if len(labels) < 5 else -0.2,
        xlabel=f"E_RMS at iteration K over {REFERENCE}'s on the same scenario and seed (1 = {REFERENCE}, dashed; "
               "lower is better)")
    bounds = finite_range(*intervals.values(), *points.values(), [1.0])
    for i, ax in enumerate(np.ravel(axes)):
        ax.title.set_fontsize("x-large")
        ax.axvline(1.0, **PD_STYLE, lw=1)
        for y, lab in enumerate(labels):  # the point in the family's colour, hollow where not compared
            ax.plot([points[lab][i]], [y], marker="o", ms=6, color=colours[lab], mew=1.5,
                    markerfacecolor="white" if lab in hollow else colours[lab], zorder=3)
        if bounds:
            ax.set_xlim(bounds[0] / 1.5, bounds[1] * 1.5)
        log_axis(ax, "x", most=4)
        ax.tick_params(axis="x", labelsize="x-large")
    np.ravel(axes)[0].tick_params(axis="y", labelsize="x-large")
    seeds = result[sets[0]]["seeds"]
    at = f"iteration {iterations}" if iterations else "iteration K"
    note = (f"Normalized E_RMS at {at}: the best entry of each family (picked on all ideal-knee Track "
            f"scenarios), {len(seeds)} seeds\nbars: 95 % intervals (two-level for several training seeds)")
    if hollow:
        note += "; †, hollow: a learned agent with too few training seeds, not compared"
    fig.text(0.45, 1.0 + 0.9 / (0.5 * len(labels)), note, ha="center", va="bottom", fontsize="x-large")
    return _save(fig, folder / "fig_headline.png")


def _set_groups(result: dict) -> tuple[list[str], dict[str, list[int]]]:
    """The scenarios of the sets and, per set present, its columns among them."""
    scenarios = list(dict.fromkeys(s for name in SETS if name in result for s in result[name]["scenarios"]))
    groups = {name: [scenarios.index(s) for s in result[name]["scenarios"]] for name in SETS if name in result}
    return scenarios, groups


def _curve_panels(fig, axes, panels, k: int, ylabel: str, log: bool, key: str = "iqm") -> None:
    """Draw ``panels`` (title, {entry: curve record}) with rliable's sample-efficiency plot, one per axis."""
    from rliable import plot_utils

    frames = np.arange(1, k + 1)
    for ax, (title, recs) in zip(np.ravel(axes), panels, strict=False):
        points = {e: np.asarray(r[key]) for e, r in recs.items()}
        bands = {e: (np.asarray(r["low"]), np.asarray(r["high"])) for e, r in recs.items()}
        plot_utils.plot_sample_efficiency_curve(
            frames, points, bands, algorithms=list(recs), colors={e: _colour(e) for e in recs}, ax=ax,
            xlabel="iteration", ylabel=ylabel, labelsize="medium", ticklabelsize="medium", marker="", linewidth=1.8)
        for line in ax.get_lines():
            if line.get_label() == REFERENCE:
                line.set_linestyle("--")
        ax.set_title(title, fontsize="medium")
        if log:
            bounds = finite_range(*points.values(), *(b for pair in bands.values() for b in pair))
            if bounds:
                ax.set_ylim(bounds[0] / 1.3, bounds[1] * 1.3)
            log_axis(ax, "y", most=5)
    for ax in np.ravel(axes)[len(panels):]:
        ax.axis("off")


def _finish(fig, title: str, entries: list[str]) -> None:
    """Lay ``fig`` out, then its title above the panels and the legend of ``entries`` below them."""
    from matplotlib.lines import Line2D

    fig.tight_layout()
    handles = [Line2D([], [], color=_colour(e), lw=2, ls="--" if e == REFERENCE else "-",
                      label=e if e == REFERENCE else f"{e} ({family(e)})") for e in entries]
    fig.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=min(4, len(handles)),
               fontsize="medium", frameon=False)
    fig.suptitle(title, y=1.0, va="bottom", fontsize="large")


def curve_figures(rows: list[dict], protocol, result: dict, folder: Path) -> list[Path]:
    """The figures of the module docstring after the headline, from the raw rows; the paths written."""
    import matplotlib.pyplot as plt

    k = protocol.iterations
    chosen = [e for _, e, _ in best_per_family(result)]
    if not chosen or not rows:
        return []
    drawn = [*chosen, REFERENCE] if REFERENCE not in chosen else chosen
    comps = (result.get("held_out") or result.get("track") or {}).get("probability_of_improvement") or []
    pairs = [(c["a"], c["b"]) for c in comps]
    every = list(dict.fromkeys([*drawn, *(e for p in pairs for e in p)]))
    with_seeds = [e for e in protocol.entries if base_entry(e) in every]
    written = []

    # across the sets: normalized IQM and the fraction settled, per iteration
    scenarios, groups = _set_groups(result)
    cubes, common, seeds = score_cubes(rows, scenarios, k, with_seeds)
    if common == scenarios and REFERENCE in cubes:
        stacks = stacks_of(normalize(cubes), chosen)
        norm = iqm_curves(stacks, groups)
        blown = blown_up(rows, common, seeds, k, with_seeds)
        settled = settled_curves(stacks_of({e: settled_by(cubes[e], blown[e]) for e in cubes}, drawn),
                                    groups)
        fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.6), squeeze=False)
        _curve_panels(fig, axes, [(f"{SHORT[g]} ({len(groups[g])})", {e: norm[e][g] for e in chosen})
                                  for g in groups], k, f"IQM of E_RMS over {REFERENCE}'s", log=True)
        for ax in axes.flat:
            ax.axhline(1.0, **PD_STYLE, lw=1)
        _finish(fig, f"Normalized IQM against the iteration (1 = {REFERENCE} at the same iteration and seed, "
                f"dashed), pointwise 95 % bootstrap bands, {len(seeds)} seeds", chosen)
        written.append(_save(fig, folder / "fig_iqm_iterations.png"))
        ideal = [g for g in groups if g != "actuator_change"]  # on the damper nothing settles below 2 deg
        fig, axes = plt.subplots(1, len(ideal), figsize=(5.0 * len(ideal), 3.6), squeeze=False)
        _curve_panels(fig, axes, [(f"{SHORT[g]} ({len(groups[g])})", {e: settled[e][g] for e in drawn})
                                  for g in ideal], k, f"fraction settled < {THRESHOLD_DEG:g}°", log=False,
                      key="fraction")
        for ax in axes.flat:
            ax.set_ylim(-0.03, 1.03)
        _finish(fig, f"Fraction of runs x scenarios settled below {THRESHOLD_DEG:g}° by iteration k\n(E_RMS "
                f"stays below from k to K = {k}; a run not settled by K counts as never), 95 % bands", drawn)
        written.append(_save(fig, folder / "fig_settled.png"))

    written.append(scenario_curves(rows, protocol, drawn, folder))
    written.append(rank_figure(rows, protocol, result, chosen, folder))
    written.append(difference_figure(rows, protocol, result, pairs, folder))
    return [p for p in written if p is not None]


def scenario_curves(rows: list[dict], protocol, drawn: list[str], folder: Path) -> Path | None:
    """The IQM of E_RMS (deg) against the iteration, a panel per scenario, for ``drawn`` where they ran."""
    import matplotlib.pyplot as plt

    k = protocol.iterations
    per_entry: dict[str, dict[str, dict]] = {}
    for e in drawn:
        cubes, common, _ = score_cubes(rows, list(protocol.scenarios), k,
                                          [x for x in protocol.entries if base_entry(x) == e])
        if common:
            stacks = stacks_of(cubes, [e])
            per_entry[e] = iqm_curves(stacks, {s: [i] for i, s in enumerate(common)})[e]
    panels = [(s, {e: per_entry[e][s] for e in drawn if e in per_entry and s in per_entry[e]})
              for s in protocol.scenarios]
    panels = [(s, recs) for s, recs in panels if recs]
    if not panels:
        return None
    cols = min(4, len(panels))
    nrows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(3.1 * cols, 2.6 * nrows), squeeze=False)
    titled = [(s + (" (held out)" if s in SCENARIOS and SCENARIOS[s].held_out else ""), r) for s, r in panels]
    _curve_panels(fig, axes, titled, k, "IQM E_RMS (deg)", log=True)
    for ax in axes.flat:
        if ax.has_data():
            ax.axhline(THRESHOLD_DEG, color="0.6", lw=0.8, ls=":")
    _finish(fig, "IQM of E_RMS against the iteration, per scenario, pointwise 95 % bootstrap bands; dotted: "
            f"{THRESHOLD_DEG:g}°", drawn)
    return _save(fig, folder / "fig_iqm_iterations_scenarios.png")


def rank_figure(rows: list[dict], protocol, result: dict, chosen: list[str], folder: Path) -> Path | None:
    """Stacked bars: the probability of each rank of the best of each family, per scenario set."""
    import matplotlib.pyplot as plt

    k = protocol.iterations
    sets = [s for s in SETS if s in result and s != "actuator_change"]
    if len(chosen) < 2 or not sets:
        return None
    with_seeds = [e for e in protocol.entries if base_entry(e) in chosen]
    ranks = {}
    for s in sets:
        cubes, common, _ = score_cubes(rows, result[s]["scenarios"], k, with_seeds)
        if common:
            stacks = stacks_of({e: c[..., -1] for e, c in cubes.items()}, chosen)
            ranks[s] = rank_distributions({e: st.reshape(-1, st.shape[-1]) for e, st in stacks.items()})
    if not ranks:
        return None
    n = len(chosen)
    shades = plt.cm.viridis(np.linspace(0.0, 0.9, n))
    fig, axes = plt.subplots(1, len(ranks), figsize=(6.0 * len(ranks), 0.5 * n + 1.6), squeeze=False)
    for ax, (s, probs) in zip(axes[0], ranks.items(), strict=True):
        order = sorted(chosen, key=lambda e: -sum((r + 1) * p for r, p in enumerate(probs[e])))
        for y, e in enumerate(order):
            left = 0.0
            for r, p in enumerate(probs[e]):
                ax.barh(y, p, left=left, color=shades[r], height=0.7, label=f"rank {r + 1}" if y == 0 else None)
                if p >= 0.08:
                    ax.text(left + p / 2, y, f"{p:.0%}", ha="center", va="center", fontsize=8,
                            color="white" if r < n / 2 else "black")
                left += p
        ax.set_yticks(range(n), [f"{e} ({family(e)})" for e in order], fontsize=9)
        ax.set_xlim(0, 1)
        ax.set_xlabel("probability of the rank (1: lowest E_RMS)", fontsize=9)
        ax.set_title(f"{SHORT[s]} ({len(result[s]['scenarios'])})", fontsize=10)
    fig.tight_layout()
    handles, names = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, names, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=n, fontsize=9, frameon=False)
    fig.suptitle(f"Rank distributions at iteration {k}: per scenario, one run of each entry drawn and ranked "
                 "(ties at random), averaged over the scenarios", fontsize=11, y=1.0, va="bottom")
    return _save(fig, folder / "fig_ranks.png")


def difference_figure(rows: list[dict], protocol, result: dict, pairs: list[tuple[str, str]],
                      folder: Path) -> Path | None:
    """A panel per compared pair: A - B (deg) at K per Track scenario, paired on seed, with 95 % intervals."""
    import matplotlib.pyplot as plt

    if not pairs or "track" not in result:
        return None
    k = protocol.iterations
    names = list(dict.fromkeys(e for p in pairs for e in p))
    cubes, common, _ = score_cubes(rows, result["track"]["scenarios"], k,
                                      [e for e in protocol.entries if base_entry(e) in names])
    if not common:
        return None
    stacks = stacks_of({e: c[..., -1] for e, c in cubes.items()}, names)
    diffs = {(a, b): paired_differences(stacks[a], stacks[b]) for a, b in pairs if a in stacks and b in stacks}
    cols = min(3, len(diffs))
    nrows = math.ceil(len(diffs) / cols)
    fig, axes = plt.subplots(nrows, cols, figsize=(4.3 * cols, 0.24 * len(common) * nrows + 1.2 * nrows),
                             squeeze=False, sharey=True)
    held = [s in SCENARIOS and SCENARIOS[s].held_out for s in common]
    scale = max(float(np.nanmax(np.abs([d[x] for x in ("low", "high")]))) for d in diffs.values()) or 1.0
    ticks = [t for d in range(-3, 4) for t in (-(10.0 ** d), 10.0 ** d) if 0.9 <= abs(t) <= scale * 1.5]
    for ax, ((a, b), d) in zip(axes.flat, diffs.items(), strict=False):
        mean, low, high = (np.asarray(d[x]) for x in ("mean", "low", "high"))
        for y in range(len(common)):
            colour = "tab:green" if high[y] < 0 else "tab:red" if low[y] > 0 else "0.45"
            ax.plot([low[y], high[y]], [y, y], color=colour, lw=4, alpha=0.5, solid_capstyle="butt")
            ax.plot([mean[y]], [y], marker="|", color=colour, ms=10, mew=2)
        ax.axvline(0.0, color="black", lw=0.8)
        # symmetric log: linear within 0.1 deg of 0, labels at 0 and the powers of ten from 1 deg
        ax.set_xscale("symlog", linthresh=0.1, linscale=0.5)
        ax.set_xlim(-scale * 1.5, scale * 1.5)
        ax.set_xticks(sorted([0.0, *ticks]), [f"{t:g}" for t in sorted([0.0, *ticks])])
        ax.grid(True, axis="x", alpha=0.25)
        ax.set_title(f"{a} − {b}", fontsize=9)
        ax.tick_params(axis="x", labelsize=8)
        ax.set_xlabel("A − B (deg); < 0: A lower", fontsize=8)
    for ax in axes[:, 0]:
        ax.set_yticks(range(len(common)), [s + (" *" if h else "") for s, h in zip(common, held, strict=True)],
                      fontsize=8)
    axes[0, 0].invert_yaxis()  # the axes share y: once for all
    for ax in list(axes.flat)[len(diffs):]:
        ax.axis("off")
    fig.tight_layout()
    fig.suptitle(f"Paired differences of E_RMS at iteration {k} per scenario: mean over seeds with its 95 % "
                 "bootstrap interval\n(green: A lower, red: B lower, grey: the interval spans 0); * held out",
                 fontsize=10, y=1.0, va="bottom")
    return _save(fig, folder / "fig_paired_differences.png")


__all__ = ["curve_figures", "difference_figure", "headline_figure", "rank_figure", "scenario_curves"]
