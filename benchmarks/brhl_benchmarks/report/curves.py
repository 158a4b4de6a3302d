"""Curves and distributions of the board's scores: IQM over iterations, settling, ranks, paired differences.

Computed from the raw rows (E_RMS of every entry, scenario, seed and iteration), for the few entries the
headline draws (:func:`best_per_family`), with rliable's stratified bootstrap (Agarwal et al. 2021,
``rliable.library.get_interval_estimates``: the runs resampled within each scenario, 95 % percentile
intervals) for an entry with one training seed, and a two-level bootstrap (training seeds, then
evaluation seeds within each, as :func:`brhl_benchmarks.report.intervals.two_level_intervals`) for an agent
with several. Arrays are ``(runs x scenarios x iterations)`` cubes, or with a leading training-seed axis.

- :func:`iqm_curves`: the IQM at each iteration of each group of scenarios (one scenario, or a set pooled
  as rliable's ``aggregate_iqm`` pools runs x scenarios), with pointwise bands;
- :func:`settled_curves`: the fraction of runs x scenarios settled below 2 deg by iteration k (settled: E_RMS
  below the threshold from some iteration on to K, :func:`brhl_benchmarks.metrics.settled_at`); censored at
  K: a run that has not settled by K counts as not settled at every k, and a trial that blew up never
  counts as below;
- :func:`rank_distributions`: rliable's rank plot: per scenario, one run drawn per entry, the entries
  ranked (ties broken at random); the probability of each rank, averaged over the scenarios;
- :func:`paired_differences`: per scenario the mean of A - B (deg) over the evaluation seeds, paired on
  seed, with its bootstrap interval.
"""

from __future__ import annotations

import warnings

import numpy as np

from brhl_benchmarks.entries import FAMILIES, base_entry, family
from brhl_benchmarks.metrics import THRESHOLD_DEG, settled_at
from brhl_benchmarks.report.intervals import score_matrices, training_seed_stacks

REPS = 1000
"""Bootstrap replications of every band and interval here (drawn, not tabulated: fewer than the tables')."""
RANK_DRAWS = 20000
"""Draws per scenario of the rank distributions."""


def best_per_family(result: dict, set_name: str = "track") -> list[tuple[str, str, bool]]:
    """(family, entry, compared) of the best entry of each family by normalized IQM on ``set_name``.

    In :data:`~brhl_benchmarks.entries.FAMILIES`' order; the IQM in degrees where nothing is normalized.
    ``compared`` is False for an entry the board leaves out of comparisons (too few training seeds).
    """
    res = result.get(set_name)
    if not res:
        return []
    key = res.get("normalized") or res["aggregates"]
    best: dict[str, str] = {}
    for e in sorted(res["order"], key=lambda e: key[e]["iqm"]):
        best.setdefault(family(e), e)
    out = set(res.get("not_compared", []))
    return [(f, best[f], best[f] not in out) for f in FAMILIES if f in best]


def score_cubes(rows: list[dict], scenarios: list[str], iterations: int, entries: list[str]
                ) -> tuple[dict[str, np.ndarray], list[str], list[int]]:
    """Entry -> E_RMS as a (seeds x scenarios x iterations) cube, on the scenarios all ``entries`` ran.

    Each iteration's slice is :func:`~brhl_benchmarks.report.intervals.score_matrices` of that iteration's
    rows; a scenario enters only if every entry has a score at every seed and iteration of it.
    """
    by_iteration: dict[int, list[dict]] = {}
    for r in rows:
        if r["entry"] in entries and r["scenario"] in scenarios:
            by_iteration.setdefault(r["iteration"], []).append(r)
    if any(k not in by_iteration for k in range(1, iterations + 1)):
        return {}, [], []
    slices = [score_matrices(by_iteration[k], scenarios, k, entries) for k in range(1, iterations + 1)]
    common = [s for s in scenarios if all(s in c for _, c, _ in slices)]
    seeds = slices[-1][2]
    cubes = {e: np.stack([m[e][:, [c.index(s) for s in common]] for m, c, _ in slices], axis=-1) for e in entries}
    return cubes, common, seeds


def blown_up(rows: list[dict], scenarios: list[str], seeds: list[int], iterations: int,
             entries: list[str]) -> dict[str, np.ndarray]:
    """Entry -> a boolean cube like :func:`score_cubes`': True where the trial terminated (blew up)."""
    out = {e: np.zeros((len(seeds), len(scenarios), iterations), dtype=bool) for e in entries}
    for r in rows:
        if r["entry"] in out and r["scenario"] in scenarios and r["seed"] in seeds and r["status"] != "ok" \
                and not str(r["status"]).startswith("failed") and 1 <= r["iteration"] <= iterations:
            out[r["entry"]][seeds.index(r["seed"]), scenarios.index(r["scenario"]), r["iteration"] - 1] = True
    return out


def stacks_of(cubes: dict[str, np.ndarray], entries: list[str]) -> dict[str, np.ndarray]:
    """Entry of ``entries`` -> its (training seeds x ...) stack of the cubes of it and its training-seed entries."""
    stacks, _ = training_seed_stacks({e: c for e, c in cubes.items() if base_entry(e) in entries})
    return {e: stacks[e] for e in entries if e in stacks}


def _pooled_iqm(scores: np.ndarray, groups: list[np.ndarray]) -> np.ndarray:
    """IQM over runs x the group's scenarios at each iteration, per group: (groups x iterations).

    rliable's ``aggregate_iqm`` (scipy's ``trim_mean``, a quarter cut from each end) of each group, the
    groups of one scenario from a single sort of all the scenarios' runs.
    """
    n = scores.shape[0]
    cut = int(0.25 * n)
    single = np.sort(scores, axis=0)[cut:n - cut].mean(axis=0)
    out = []
    for g in groups:
        if len(g) == 1:
            out.append(single[g[0]])
            continue
        x = np.sort(scores[:, g].reshape(-1, scores.shape[-1]), axis=0)
        cut = int(0.25 * x.shape[0])
        out.append(x[cut:x.shape[0] - cut].mean(axis=0))
    return np.stack(out)


def _bootstrap(stack: np.ndarray, func, reps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Point estimate and (2 x ...) percentile interval of ``func`` over a (training seeds x runs x ...) stack.

    One training seed: rliable's stratified bootstrap of the runs within each scenario. Several: each
    replication draws the training seeds, then the runs of each drawn training seed within each scenario.
    """
    t = stack.shape[0]
    if t == 1:
        from rliable import library as rly

        state = np.random.get_state()  # rliable draws from NumPy's global generator: seeded, then restored
        np.random.seed(seed)
        try:
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", category=FutureWarning)
                points, cis = rly.get_interval_estimates({"x": stack[0]}, func, reps=reps)
        finally:
            np.random.set_state(state)
        return points["x"], cis["x"]
    rng = np.random.default_rng(seed)
    _, n, m = stack.shape[:3]
    samples = []
    for _ in range(reps):
        trained = rng.integers(0, t, size=(t, 1, 1))
        evaluated = rng.integers(0, n, size=(t, n, m))
        samples.append(func(stack[trained, evaluated, np.arange(m)].reshape(t * n, *stack.shape[2:])))
    point = func(stack.reshape(t * stack.shape[1], *stack.shape[2:]))
    return point, np.percentile(np.stack(samples), [2.5, 97.5], axis=0)


def iqm_curves(stacks: dict[str, np.ndarray], groups: dict[str, list[int]], reps: int = REPS,
               seed: int = 0) -> dict[str, dict[str, dict]]:
    """Entry -> group -> {"iqm", "low", "high"}: lists over iterations 1..K.

    ``stacks``: entry -> (training seeds x runs x scenarios x iterations); ``groups``: name -> the scenario
    columns it pools (one column: that scenario's IQM over its runs).
    """
    names, cols = list(groups), [np.asarray(groups[g]) for g in groups]
    out = {}
    for e, st in stacks.items():
        k = st.shape[-1]
        point, ci = _bootstrap(st, lambda s, cols=cols, k=k: _pooled_iqm(s, cols).ravel(), reps, seed)
        point, ci = point.reshape(len(names), k), ci.reshape(2, len(names), k)
        out[e] = {g: {"iqm": point[i].tolist(), "low": ci[0, i].tolist(), "high": ci[1, i].tolist()}
                  for i, g in enumerate(names)}
    return out


def settled_by(scores: np.ndarray, blown: np.ndarray, threshold: float = THRESHOLD_DEG) -> np.ndarray:
    """A boolean cube: run i of scenario j has settled below ``threshold`` by iteration k (censored at K).

    Settled by k: :func:`~brhl_benchmarks.metrics.settled_at` of its curve is at most k (E_RMS stays below
    the threshold from then on to K); a run that never settles is False everywhere; a blown-up trial's
    iteration is never below.
    """
    curves = np.where(blown, np.inf, scores)
    out = np.zeros(scores.shape, dtype=bool)
    for idx in np.ndindex(*scores.shape[:-1]):
        at = settled_at(curves[idx].tolist(), threshold)
        if at is not None:
            out[idx][at - 1:] = True
    return out


def settled_curves(stacks: dict[str, np.ndarray], groups: dict[str, list[int]], reps: int = REPS,
                   seed: int = 0) -> dict[str, dict[str, dict]]:
    """Entry -> group -> {"fraction", "low", "high"} over iterations: the fraction settled by k, with its band.

    ``stacks``: entry -> (training seeds x runs x scenarios x iterations) booleans of :func:`settled_by`.
    """
    names, cols = list(groups), [np.asarray(groups[g]) for g in groups]
    out = {}
    for e, st in stacks.items():
        k = st.shape[-1]
        x = st.astype(float)
        point, ci = _bootstrap(x, lambda s, cols=cols: np.stack([s[:, c].mean(axis=(0, 1)) for c in cols]).ravel(),
                               reps, seed)
        point, ci = point.reshape(len(names), k), ci.reshape(2, len(names), k)
        out[e] = {g: {"fraction": point[i].tolist(), "low": ci[0, i].tolist(), "high": ci[1, i].tolist()}
                  for i, g in enumerate(names)}
    return out


def rank_distributions(matrices: dict[str, np.ndarray], draws: int = RANK_DRAWS, seed: int = 0) -> dict[str, list]:
    """Entry -> P(rank r) for r = 1..len(matrices): rank 1 the lowest E_RMS, averaged over scenarios.

    ``matrices``: entry -> (runs x scenarios) E_RMS at K (an agent's training seeds stacked: a uniform draw
    of its runs draws a training seed, then an evaluation seed). Per scenario and draw, each entry's score
    is one of its runs drawn at random; ties are broken at random.
    """
    names = list(matrices)
    rng = np.random.default_rng(seed)
    m = next(iter(matrices.values())).shape[1]
    counts = np.zeros((len(names), len(names)))
    for j in range(m):
        scores = np.stack([matrices[e][rng.integers(0, matrices[e].shape[0], size=draws), j] for e in names])
        order = np.lexsort((rng.random(scores.shape), scores), axis=0)  # order[r, d]: the entry ranked r
        for r in range(len(names)):
            counts[:, r] += np.bincount(order[r], minlength=len(names))
    probs = counts / (draws * m)
    return {e: probs[i].tolist() for i, e in enumerate(names)}


def paired_differences(a: np.ndarray, b: np.ndarray, reps: int = REPS, seed: int = 0) -> dict[str, list]:
    """Per scenario: the mean of A - B over evaluation seeds (paired on seed) with its 95 % interval.

    ``a``, ``b``: (training seeds x evaluation seeds x scenarios) E_RMS at K. Each replication draws each
    side's training seeds (with several), averages each evaluation seed over them, then draws the
    evaluation seeds of each scenario, the same for A and B; with one training seed each it is rliable's
    stratified bootstrap of the paired differences.
    """
    if a.shape[0] == b.shape[0] == 1:
        point, ci = _bootstrap((a - b)[:1], lambda d: d.mean(axis=0), reps, seed)
        return {"mean": point.tolist(), "low": ci[0].tolist(), "high": ci[1].tolist()}
    rng = np.random.default_rng(seed)
    _, n, m = a.shape
    samples = np.empty((reps, m))
    for i in range(reps):
        da = a[rng.integers(0, a.shape[0], size=a.shape[0])].mean(axis=0)
        db = b[rng.integers(0, b.shape[0], size=b.shape[0])].mean(axis=0)
        samples[i] = np.take_along_axis(da - db, rng.integers(0, n, size=(n, m)), axis=0).mean(axis=0)
    low, high = np.percentile(samples, [2.5, 97.5], axis=0)
    return {"mean": (a.mean(axis=0) - b.mean(axis=0)).mean(axis=0).tolist(), "low": low.tolist(),
            "high": high.tolist()}


__all__ = ["best_per_family", "blown_up", "iqm_curves", "paired_differences", "rank_distributions",
           "score_cubes", "settled_by", "settled_curves", "stacks_of"]
