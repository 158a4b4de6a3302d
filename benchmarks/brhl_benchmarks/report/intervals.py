"""Scores aggregated across scenarios, the rliable way: stratified bootstrap intervals, profiles, paired wins.

The score of a run is its E_RMS at iteration K (deg; lower is better). Per entry, the runs of every
scenario of a set form a matrix of runs x scenarios (run i = seed i of the protocol, the same disturbance
streams for every entry: common random numbers). From it, with rliable (Agarwal et al. 2021, "Deep RL at
the edge of the statistical precipice"):

- the IQM over all runs and scenarios and the median of the scenarios' mean scores (rliable's
  ``aggregate_iqm`` and ``aggregate_median``), each with a 95 % stratified bootstrap interval
  (``rliable.library.get_interval_estimates``: runs resampled within each scenario);
- the performance profile: the fraction of runs x scenarios with E_RMS@K below tau, over a log grid of tau,
  with its bootstrap band;
- the paired probability of improvement P(A < B) between the leading entries: for each scenario, the
  fraction of seeds on which A's E_RMS@K is lower than B's (ties count half), averaged over scenarios,
  with a 95 % interval from resampling the seeds of each scenario jointly for A and B (paired, so the
  common random numbers cancel; rliable's own ``probability_of_improvement`` compares unpaired runs).

A scenario enters an entry set's matrix only if every entry of the set ran it on the same seeds; a
deterministic scenario contributes the same value in every row (one run, repeated: it adds no spread).
An RL agent's other training seeds (entries ``<agent>__seed<k>``) are more runs of that agent: their rows
are stacked under its own, so its intervals cover the spread over training runs as well as over
evaluation seeds; a paired comparison pairs each of its runs with the other entry's run of the same
evaluation seed.
Bootstrap draws use a fixed seed, so the report reproduces.
"""

from __future__ import annotations

import warnings

import numpy as np

from brhl_benchmarks.entries import base_entry

REPS = 2000
"""Bootstrap replications."""
TAUS_DEG = np.geomspace(0.01, 100.0, 41)
"""The performance profile's thresholds (deg)."""
LEADERS = 4
"""Entries compared pairwise by the probability of improvement (the best by aggregate IQM)."""


def score_matrices(rows: list[dict], scenarios: list[str], iterations: int,
                   entries: list[str] | None = None) -> tuple[dict[str, np.ndarray], list[str], list[int]]:
    """Entry -> E_RMS@K as a (seeds x scenarios) matrix over the scenarios every entry ran on the same seeds.

    A run whose cell failed has no score; its entry keeps only the scenarios where every seed has one.
    """
    at: dict[tuple[str, str, int], float] = {}
    for r in rows:
        if r["iteration"] == iterations and r["status"] != "failed" and not str(r["status"]).startswith("failed"):
            at[(r["entry"], r["scenario"], r["seed"])] = float(r["rms_deg"])
    seeds = sorted({r["seed"] for r in rows})
    entries = entries or sorted({e for e, _, _ in at})
    common = [s for s in scenarios if all((e, s, seed) in at for e in entries for seed in seeds)]
    matrices = {e: np.array([[at[(e, s, seed)] for s in common] for seed in seeds]) for e in entries}
    return matrices, common, seeds


def _interval_estimates(rly, matrices: dict, func, reps: int, seed: int):
    """The ``get_interval_estimates`` of rliable, reproducible: its resampling draws from NumPy's global RNG.

    rliable's ``StratifiedBootstrap`` picks its indices with ``np.random.choice`` (its ``random_state``
    argument does not reach them), so the global RNG is seeded for the call and restored after it.
    """
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="random_state is deprecated", category=FutureWarning)
            return rly.get_interval_estimates(matrices, func, reps=reps)
    finally:
        np.random.set_state(state)


def merge_training_seeds(matrices: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """Stack each ``<agent>__seed<k>`` matrix under its agent's (seed 0 first); also the training seeds per entry."""
    out: dict[str, list[np.ndarray]] = {}
    for name in sorted(matrices, key=lambda n: (base_entry(n), n != base_entry(n), n)):
        base = base_entry(name)
        if base != name and base not in matrices:
            out[name] = [matrices[name]]  # a seed entry whose agent did not run: its own
        else:
            out.setdefault(base, []).append(matrices[name])
    return {e: np.vstack(ms) for e, ms in out.items()}, {e: len(ms) for e, ms in out.items()}


def aggregate_intervals(matrices: dict[str, np.ndarray], reps: int = REPS, seed: int = 0) -> dict[str, dict]:
    """Entry -> IQM and median of its matrix with their 95 % stratified bootstrap intervals (rliable)."""
    from rliable import library as rly
    from rliable import metrics

    def both(scores: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(scores), metrics.aggregate_median(scores)])

    points, cis = _interval_estimates(rly, matrices, both, reps, seed)
    return {e: {"iqm": float(points[e][0]), "iqm_ci95": [float(cis[e][0, 0]), float(cis[e][1, 0])],
                "median": float(points[e][1]), "median_ci95": [float(cis[e][0, 1]), float(cis[e][1, 1])],
                "runs": int(m.shape[0]), "scenarios": int(m.shape[1])} for e, m in matrices.items()}


def performance_profiles(matrices: dict[str, np.ndarray], taus=TAUS_DEG, reps: int = REPS,
                         seed: int = 0) -> dict[str, dict]:
    """Entry -> the fraction of runs x scenarios with E_RMS@K < tau at each tau, with its 95 % band (rliable)."""
    from rliable import library as rly

    taus = np.asarray(taus, dtype=float)
    # rliable counts scores above tau; an error below tau is a negated error above -tau
    negated = {e: -m for e, m in matrices.items()}
    points, cis = _interval_estimates(rly, negated, lambda s: rly.score_distributions(s, -taus), reps, seed)
    return {e: {"tau_deg": taus.tolist(), "fraction": points[e].tolist(), "low": cis[e][0].tolist(),
                "high": cis[e][1].tolist()} for e in matrices}


def paired_improvement(a: np.ndarray, b: np.ndarray) -> float:
    """P(A < B): per scenario (column), the fraction of seeds (rows) where A is lower (ties half), averaged."""
    wins = (a < b).astype(float) + 0.5 * (a == b)
    return float(wins.mean(axis=0).mean())


def probability_of_improvement(matrices: dict[str, np.ndarray], pairs: list[tuple[str, str]], reps: int = REPS,
                               seed: int = 0) -> list[dict]:
    """Paired P(A < B) with a 95 % interval from resampling each scenario's seeds jointly for A and B."""
    rng = np.random.default_rng(seed)
    out = []
    for x, y in pairs:
        a, b = matrices[x], matrices[y]
        if a.shape[0] != b.shape[0]:  # training seeds x evaluation seeds against evaluation seeds: pair by the latter
            rows = np.lcm(a.shape[0], b.shape[0])
            a, b = np.tile(a, (rows // a.shape[0], 1)), np.tile(b, (rows // b.shape[0], 1))
        n, m = a.shape
        draws = rng.integers(0, n, size=(reps, n, m))  # seeds resampled within each scenario
        cols = np.arange(m)
        boot = [paired_improvement(a[d, cols], b[d, cols]) for d in draws]
        low, high = np.percentile(boot, [2.5, 97.5])
        out.append({"a": x, "b": y, "p_a_better": paired_improvement(a, b), "ci95": [float(low), float(high)],
                    "runs": n, "scenarios": m})
    return out


def across_scenarios(rows: list[dict], scenario_sets: dict[str, list[str]], iterations: int,
                     entries: list[str]) -> dict[str, dict]:
    """Set name -> per-entry aggregates, profiles and the leaders' paired probabilities of improvement."""
    out = {}
    for name, scenarios in scenario_sets.items():
        matrices, common, seeds = score_matrices(rows, scenarios, iterations, entries)
        if not common:
            continue
        matrices, training_seeds = merge_training_seeds(matrices)
        agg = aggregate_intervals(matrices)
        for e in agg:
            agg[e]["training_seeds"] = training_seeds[e]
        order = sorted(agg, key=lambda e: agg[e]["iqm"])
        leaders = order[:LEADERS]
        pairs = [(x, y) for i, x in enumerate(leaders) for y in leaders[i + 1:]]
        out[name] = {"scenarios": common, "seeds": seeds, "order": order, "aggregates": agg,
                     "profiles": performance_profiles(matrices),
                     "probability_of_improvement": probability_of_improvement(matrices, pairs)}
    return out


__all__ = ["across_scenarios", "aggregate_intervals", "merge_training_seeds", "paired_improvement",
           "performance_profiles", "probability_of_improvement", "score_matrices"]
