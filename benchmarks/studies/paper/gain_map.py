"""The map of the ILC gains: iterations to settle below 2 deg and 0.5 deg over a grid of (Gamma, Gamma').

"Convergence speed is affected by gain of learning", says the paper; this draws how. Two families of the
open-closed law (Eq. 2), each over a log grid of its two gains and along each axis for the special cases
(Gamma' = 0: closed-loop ILC; Gamma = 0: open-loop ILC):

- ``paper``: the paper's law as written, u_k = u_{k-1} + Gamma e_k + Gamma' e_{k-1}, the same scalar gain on
  every joint (N m/deg), no D term, no lead, no Q-filter. Marked: the paper's Gamma = 1, Gamma' = 25 read
  in N m per degree and in N m per radian.
- ``tuned``: the tuned open-closed preset's structure (its joint ratios, D terms, lead, Q-filter and
  architecture) with G = a G0 and G' = b G0 (G0 = (10.5, 5.2, 1.05) N m/deg, D terms scaled alike).
  Marked: the tuned preset (a = 1, b = 0.5) and the designed gains (``open_closed_ilc_auto``), which lie
  outside this family (other joint ratios, a 30 Hz Q-filter) and are placed at the geometric means of
  their ratios to G0.

Every grid point is predicted by the lifted model of the nominal environment (:class:`~brhl_baselines.
analysis.LiftedILC`, saturation ignored); a dozen points spread over each map, and the marked points,
are also simulated (K = 30 iterations, nominal, seed 0) and drawn as circles in the measured colour
beside the predicted background. "Iterations to settle": the first iteration from which E_RMS stays
below the threshold to iteration K (a blown-up trial never counts as below). The figure and every
number go to ``benchmarks/results/gain_map/``.

    python benchmarks/studies/paper/gain_map.py [--points 17] [--iterations 30] [--workers 2]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from functools import lru_cache
from pathlib import Path

import numpy as np

from brhl_baselines.contract import evaluate
from brhl_baselines.ilc import OpenClosedILC
from brhl_baselines.ilc_config import ILCConfig
from brhl_baselines.lifted import LiftedILC
from brhl_baselines.lifted_cache import lifted_model
from brhl_baselines.presets import auto_config, paper_config, tuned_config
from brhl_benchmarks.metrics import settled_at
from brhl_benchmarks.provenance import save_json
from brhl_benchmarks.scenarios import make_env

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # benchmarks/studies, for common.py

G0 = np.array([10.5, 5.2, 1.05])
"""The tuned family's base P gain (N m/deg), hip, knee, ankle."""
THRESHOLDS = (2.0, 0.5)
AXES = {"paper": (1e-2, 1e2), "tuned": (0.03, 30.0)}
"""Each family's gain range: N m/deg for ``paper``, multiples of G0 for ``tuned``."""


def family_config(family: str, x: float, y: float) -> ILCConfig:
    """The configuration at (x, y) of ``family``: (Gamma, Gamma') in N m/deg, or (a, b) times G0."""
    if family == "paper":
        return ILCConfig(gamma=x, gamma_prime=y)
    tuned = tuned_config("open_closed")
    d0 = np.asarray(tuned.gamma_d) / (np.asarray(tuned.gamma) / G0)  # the D gains per unit a
    dp0 = np.asarray(tuned.gamma_prime_d) / (np.asarray(tuned.gamma_prime) / G0)
    return replace(tuned, gamma=tuple(x * G0), gamma_d=tuple(x * d0), gamma_prime=tuple(y * G0),
                   gamma_prime_d=tuple(y * dp0))


def marks() -> dict[str, list[dict]]:
    """The marked points of each family: name, coordinates and the configuration that runs there."""
    auto = auto_config()
    geo = lambda g: float(np.exp(np.mean(np.log(np.asarray(g) / G0))))  # noqa: E731
    paper_rad = paper_config("open_closed", "rad")
    return {
        "paper": [{"name": "paper (N m/deg)", "x": 1.0, "y": 25.0, "config": paper_config("open_closed")},
                  {"name": "paper (N m/rad)", "x": paper_rad.gamma, "y": paper_rad.gamma_prime, "config": paper_rad}],
        "tuned": [{"name": "tuned", "x": 1.0, "y": 0.5, "config": tuned_config("open_closed")},
                  {"name": "designed (auto)", "x": geo(auto.gamma), "y": geo(auto.gamma_prime), "config": auto}],
    }


@lru_cache(maxsize=1)
def nominal_model():
    """The lifted model of the nominal environment (cached on disk, and here once per process)."""
    return lifted_model(make_env("nominal"))


def _finite(values) -> list[float | None]:
    """A curve for JSON: a diverged or blown-up value (inf, nan) becomes None."""
    return [float(v) if math.isfinite(v) else None for v in values]


def predict(job: tuple) -> dict:
    """The lifted model's prediction at one point: iterations to each threshold, rho, the curve."""
    family, x, y, iterations = job
    try:
        lifted = LiftedILC(nominal_model(), family_config(family, x, y))
    except np.linalg.LinAlgError:  # the closed inner loop is singular on the model: no prediction
        return {"x": x, "y": y, "rho": None, "curve": [None] * iterations, "singular": True,
                "iterations": {f"{t:g}": None for t in THRESHOLDS}}
    with np.errstate(all="ignore"):
        curve = lifted.predict_rms(iterations)
    curve = np.where(np.isfinite(curve), curve, np.inf)
    return {"x": x, "y": y, "rho": lifted.spectral_radius(), "curve": _finite(curve),
            "iterations": {f"{t:g}": settled_at(curve, t) for t in THRESHOLDS}}


def simulate(job: tuple) -> dict:
    """K iterations of the configuration in the simulator (nominal, seed 0)."""
    name, family, x, y, config, iterations = job
    env = make_env("nominal")
    records = evaluate(OpenClosedILC.for_env(env, config), env, iterations, seed=0)
    env.close()
    curve = [r.rms_deg if r.status == "ok" else math.inf for r in records]
    try:
        lifted = LiftedILC(nominal_model(), config)
        with np.errstate(all="ignore"):
            raw_prediction = lifted.predict_rms(iterations)
        predicted = np.where(np.isfinite(raw_prediction), raw_prediction, np.inf)
    except np.linalg.LinAlgError:
        predicted = np.full(iterations, np.inf)
    return {"name": name, "family": family, "x": x, "y": y, "config": asdict(config), "measured": _finite(curve),
            "terminated": sum(r.status != "ok" for r in records), "predicted": _finite(predicted),
            "iterations": {f"{t:g}": settled_at(curve, t) for t in THRESHOLDS},
            "predicted_iterations": {f"{t:g}": settled_at(predicted, t) for t in THRESHOLDS}}


def _show(value: float | None) -> str:
    return "blown up / diverged" if value is None else f"{value:.3g}"


def check_points(family: str, n_side: int = 4) -> list[tuple[float, float]]:
    """A dozen simulated points spread over ``family``'s map: a 4 x 3 grid inside its range (log spacing)."""
    lo, hi = np.log10(AXES[family])
    xs = np.logspace(lo + 0.15 * (hi - lo), hi - 0.15 * (hi - lo), n_side)
    ys = np.logspace(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo), 3)
    return [(float(x), float(y)) for x in xs for y in ys]


def draw(result: dict, out: Path) -> Path:
    """One figure: a row per family, a column per threshold; predicted background, measured circles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import BoundaryNorm

    k = result["iterations"]
    steps = [b for b in (0.5, 1.5, 2.5, 3.5, 5.5, 8.5, 12.5, 20.5) if b < k + 0.5]
    bounds = steps + [k + 0.5, k + 1.5]
    ticks = [math.ceil(b) for b in steps] + [k + 1]
    cmap = plt.get_cmap("viridis_r", len(bounds) - 1)
    norm = BoundaryNorm(bounds, cmap.N)
    fig, axes = plt.subplots(2, 2, figsize=(11, 9), constrained_layout=True)
    labels = {"paper": ("Gamma (N m/deg, every joint)", "Gamma' (N m/deg, every joint)"),
              "tuned": ("a: G = a G0 (feedback)", "b: G' = b G0 (learning)")}
    for row, family in enumerate(("paper", "tuned")):
        fam = result["families"][family]
        xs, ys = np.array(fam["x"]), np.array(fam["y"])
        for col, t in enumerate(f"{t:g}" for t in THRESHOLDS):
            ax = axes[row, col]
            grid = np.array([[p["iterations"][t] or k + 1 for p in line] for line in fam["grid"]], dtype=float)
            mesh = ax.pcolormesh(xs, ys, grid.T, cmap=cmap, norm=norm, shading="nearest")
            for p in fam["simulated"]:
                value = p["iterations"][t] or k + 1
                ax.scatter(p["x"], p["y"], c=[value], cmap=cmap, norm=norm, s=90, edgecolors="white",
                           linewidths=1.5, marker="o" if "name" not in p or p["name"] is None else "*",
                           zorder=3)
            for m in fam["marks"]:
                ax.annotate(m["name"], (m["x"], m["y"]), textcoords="offset points", xytext=(6, 6), fontsize=8,
                            color="white", weight="bold")
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(labels[family][0])
            ax.set_ylabel(labels[family][1])
            ax.set_title(f"{family} family: iterations to settle below {t} deg")
            cbar = fig.colorbar(mesh, ax=ax, ticks=ticks)
            cbar.ax.set_yticklabels([str(t) for t in ticks[:-1]] + ["never"])
    fig.suptitle("Gain map of the open-closed ILC (background: lifted model; circles and stars: simulation)")
    path = out / "fig_gain_map.png"
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description="the map of the ILC gains, predicted and simulated")
    parser.add_argument("--points", type=int, default=17, help="grid points per axis")
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/gain_map"))
    args = parser.parse_args(argv)
    if args.points < 2:
        parser.error(f"--points must be at least 2; got {args.points}")
    lifted_model(make_env("nominal"))  # identify once (cached) before the workers start
    start = time.perf_counter()
    result: dict = {"iterations": args.iterations, "thresholds_deg": THRESHOLDS, "families": {}}
    with ProcessPoolExecutor(args.workers) as pool:
        for family in ("paper", "tuned"):
            axis = np.logspace(*np.log10(AXES[family]), args.points)
            jobs = [(family, float(x), float(y), args.iterations) for x in axis for y in axis]
            # the special cases: along each axis, the other gain zero
            axes_jobs = [(family, float(x), 0.0, args.iterations) for x in axis]
            axes_jobs += [(family, 0.0, float(y), args.iterations) for y in axis]
            points = list(pool.map(predict, jobs + axes_jobs, chunksize=8))
            grid = [points[i * args.points:(i + 1) * args.points] for i in range(args.points)]
            special = points[len(jobs):]
            sims = [(None, family, x, y, family_config(family, x, y), args.iterations) for x, y in check_points(family)]
            sims += [(m["name"], family, m["x"], m["y"], m["config"], args.iterations) for m in marks()[family]]
            simulated = list(pool.map(simulate, sims))
            result["families"][family] = {
                "x": axis.tolist(), "y": axis.tolist(), "grid": grid,
                "closed_loop_axis": special[:args.points], "open_loop_axis": special[args.points:],
                "simulated": simulated,
                "marks": [{k: v for k, v in m.items() if k != "config"} for m in marks()[family]]}
            agree = [p for p in simulated
                     if (p["iterations"]["2"] or 99) == (p["predicted_iterations"]["2"] or 99)]
            print(f"{family}: {len(jobs) + len(axes_jobs)} points predicted, {len(simulated)} simulated "
                  f"({len(agree)} with the predicted iterations to 2 deg); {time.perf_counter() - start:.0f} s")
            for p in simulated:
                label = p["name"] or "check"
                print(f"  {label:18s} x={p['x']:.3g} y={p['y']:.3g}: iterations to settle <2 / <0.5 deg measured "
                      f"{p['iterations']['2']} / {p['iterations']['0.5']}, predicted "
                      f"{p['predicted_iterations']['2']} / {p['predicted_iterations']['0.5']}; E_RMS@{args.iterations} "
                      f"measured {_show(p['measured'][-1])}, predicted {_show(p['predicted'][-1])}"
                      + (f" ({p['terminated']} trials blew up)" if p["terminated"] else ""))
    args.out.mkdir(parents=True, exist_ok=True)
    save_json(args.out / "gain_map.json", result)
    figure = draw(result, args.out)
    print(f"wrote {figure} and {args.out / 'gain_map.json'}")
    return result


if __name__ == "__main__":
    main()
