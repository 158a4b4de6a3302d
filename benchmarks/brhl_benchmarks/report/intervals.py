"""Scores aggregated across scenarios, the rliable way, with training seeds as the unit of replication.

The score of a run is its E_RMS at iteration K (deg; lower is better). Per entry, the runs of every
scenario of a set form a matrix of runs x scenarios (run i = seed i of the protocol, the same disturbance
streams for every entry: common random numbers). From it, with rliable (Agarwal et al. 2021, "Deep RL at
the edge of the statistical precipice"):

- the IQM over all runs and scenarios and the median of the scenarios' mean scores (rliable's
  ``aggregate_iqm`` and ``aggregate_median``), each with a 95 % stratified bootstrap interval
  (``rliable.library.get_interval_estimates``: runs resampled within each scenario), in degrees and on
  normalized scores: each run's score divided by PD's (entry ``pd``) on the same scenario and seed, a
  fraction of PD's error (1 = PD, lower is better);
- for an RL agent with other training seeds (entries ``<agent>__seed<k>``), the same point estimates over
  all its runs, but the interval of a two-level bootstrap (:func:`two_level_intervals`): training seeds
  resampled, then evaluation seeds within each drawn training seed and scenario. A learned agent with
  fewer than :data:`MIN_TRAINING_SEEDS` training seeds is reported but enters no comparison;
- beside either, the task-level interval (:func:`task_level_intervals`): the scenarios resampled as well,
  then the runs within each drawn scenario, so that it speaks of tasks like these, not only of these;
- the performance profile: the fraction of runs x scenarios with E_RMS@K below tau, over a log grid of tau,
  with its bootstrap band;
- between the leading entries (the best by normalized IQM among those compared, picked on the data they
  are then compared on): rliable's probability of improvement P(A better than B) (per scenario the
  Mann-Whitney U of A's runs against B's over n m, averaged over scenarios; its stratified independent
  bootstrap interval), a one-sided p-value of P > 0.5 from the stratified Mann-Whitney normal
  approximation, Holm-Bonferroni adjusted over the pairs of the set; beside it the paired win fraction
  (the fraction of paired runs on which A is lower, ties half), with a Clopper-Pearson
  interval when it is a count of wins out of the paired runs; and the power statement
  (:mod:`brhl_benchmarks.report.power`): the paired seeds needed to detect the mean paired difference at
  80 % power with the number of tasks whose seeds vary at all, and the tasks needed with the task as the
  unit.

Scenarios that change the knee's actuator (:attr:`~brhl_benchmarks.scenarios.Scenario.actuator_change`)
form a set of their own, never pooled with the ideal-knee ones. A scenario enters an entry set's matrix
only if every entry of the set ran it on the same seeds; a deterministic scenario contributes the same
value in every row (one run, repeated: it adds no spread). Bootstrap draws use a fixed seed, so the
report reproduces.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy import stats

from brhl_benchmarks.entries import base_entry, in_sample, trained
from brhl_benchmarks.report.power import power_statement, seeds_for_power

REPS = 2000
"""Bootstrap replications."""
TAUS_DEG = np.geomspace(0.01, 100.0, 41)
"""The performance profile's thresholds (deg)."""
LEADERS = 4
"""Entries compared pairwise by the probability of improvement (the best by normalized aggregate IQM)."""
MIN_TRAINING_SEEDS = 5
"""A learned agent with fewer training seeds than this enters no comparison."""
REFERENCE = "pd"
"""The entry whose E_RMS@K, per scenario and seed, normalizes every score."""
COMPARED_SETS = ("track", "held_out")
"""The sets of scenarios on which the leaders are compared (not the actuator change, aggregated apart)."""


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
    stacks, counts = training_seed_stacks(matrices)
    return {e: st.reshape(-1, st.shape[-1]) for e, st in stacks.items()}, counts


def training_seed_stacks(matrices: dict[str, np.ndarray]) -> tuple[dict[str, np.ndarray], dict[str, int]]:
    """Entry -> its (training seeds x evaluation seeds x scenarios) array (seed 0 first); the training seeds."""
    out: dict[str, list[np.ndarray]] = {}
    for name in sorted(matrices, key=lambda n: (base_entry(n), n != base_entry(n), n)):
        base = base_entry(name)
        if base != name and base not in matrices:
            out[name] = [matrices[name]]  # a seed entry whose agent did not run: its own
        else:
            out.setdefault(base, []).append(matrices[name])
    return {e: np.stack(ms) for e, ms in out.items()}, {e: len(ms) for e, ms in out.items()}


def normalize(matrices: dict[str, np.ndarray], reference: str = REFERENCE) -> dict[str, np.ndarray] | None:
    """Each score over the reference entry's on the same scenario and seed (None without the reference)."""
    if reference not in matrices:
        return None
    ref = matrices[reference]
    return {e: m / ref for e, m in matrices.items()}


def _iqm_median(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """IQM over all runs and median of the scenario means, per leading index of (reps, runs..., scenarios)."""
    reps, scen = samples.shape[0], samples.shape[-1]
    flat = samples.reshape(reps, -1)
    iqm = stats.trim_mean(flat, 0.25, axis=1)
    means = samples.reshape(reps, -1, scen).mean(axis=1)
    return iqm, np.median(means, axis=1)


def resampled(stack: np.ndarray, reps: int = REPS, seed: int = 0, tasks: bool = False) -> np.ndarray:
    """Bootstrap samples (reps x training seeds x evaluation seeds x scenarios) of a (t x n x m) stack.

    Drawn in this order from one generator: the training seeds (when there are several), the evaluation
    seeds of each drawn training seed and scenario slot, then, with ``tasks``, the scenario of each slot.
    The evaluation draws are the same with or without ``tasks``: on a stack whose scenarios are identical,
    the task-level samples are the two-level ones.
    """
    t, n, m = stack.shape
    rng = np.random.default_rng(seed)
    trained = rng.integers(0, t, size=(reps, t, 1, 1)) if t > 1 else np.zeros((reps, 1, 1, 1), dtype=int)
    evaluated = rng.integers(0, n, size=(reps, t, n, m))
    columns = rng.integers(0, m, size=(reps, 1, 1, m)) if tasks else np.arange(m)
    return stack[trained, evaluated, columns]


def _intervals(stack: np.ndarray, samples: np.ndarray, level: float) -> dict:
    iqm, med = _iqm_median(samples)
    q = [50 * (1 - level), 50 * (1 + level)]
    point_iqm, point_med = _iqm_median(stack[None])
    return {"iqm": float(point_iqm[0]), "iqm_ci95": np.percentile(iqm, q).tolist(),
            "median": float(point_med[0]), "median_ci95": np.percentile(med, q).tolist()}


def two_level_intervals(stack: np.ndarray, reps: int = REPS, seed: int = 0, level: float = 0.95) -> dict:
    """IQM and median of a (training seeds x evaluation seeds x scenarios) array, with two-level intervals.

    Each replication draws the training seeds with replacement, then, for each drawn training seed and each
    scenario, its evaluation seeds with replacement (percentile intervals). With one training seed it is
    the stratified bootstrap of the evaluation seeds.
    """
    return _intervals(stack, resampled(stack, reps, seed, tasks=False), level)


def task_level_intervals(stack: np.ndarray, reps: int = REPS, seed: int = 0, level: float = 0.95) -> dict:
    """IQM and median of a (training seeds x evaluation seeds x scenarios) array, with task-level intervals.

    Each replication draws the scenarios (tasks) with replacement, as many as there are, and within the
    drawn set resamples as :func:`two_level_intervals` does: the training seeds, then each drawn training
    seed's evaluation seeds in each drawn task (a task drawn twice is resampled twice). The scenarios are
    treated as a sample of tasks like them, so the interval holds for such tasks, not only for these
    (the hierarchical bootstrap of Davison & Hinkley 1997, sec. 3.8, with the task as the top level).
    With one run per task it is the plain bootstrap of the task scores; with identical tasks, the
    two-level interval.
    """
    return _intervals(stack, resampled(stack, reps, seed, tasks=True), level)


def aggregate_intervals(matrices: dict[str, np.ndarray], reps: int = REPS, seed: int = 0) -> dict[str, dict]:
    """Entry -> IQM and median of its matrix with their 95 % stratified bootstrap intervals (rliable)."""
    from rliable import library as rly

    def both(scores: np.ndarray) -> np.ndarray:
        # rliable's aggregate_iqm (scipy's trim_mean of all scores, a quarter cut from each end) and
        # aggregate_median (the median of the scenarios' means), without scipy's per-call overhead
        x = np.sort(scores, axis=None)
        cut = int(0.25 * x.size)
        return np.array([x[cut:x.size - cut].mean(), np.median(scores.mean(axis=0))])

    points, cis = _interval_estimates(rly, matrices, both, reps, seed)
    return {e: {"iqm": float(points[e][0]), "iqm_ci95": [float(cis[e][0, 0]), float(cis[e][1, 0])],
                "median": float(points[e][1]), "median_ci95": [float(cis[e][0, 1]), float(cis[e][1, 1])],
                "runs": int(m.shape[0]), "scenarios": int(m.shape[1])} for e, m in matrices.items()}


def replicated_intervals(stacks: dict[str, np.ndarray], reps: int = REPS, seed: int = 0) -> dict[str, dict]:
    """Entry -> aggregates: rliable's stratified bootstrap for one training seed, the two-level one for more.

    An entry with several training seeds also keeps the interval of its runs stacked as if independent
    (``iqm_ci95_stacked``), for comparison. Every entry also has the task-level intervals
    (``iqm_ci95_tasks``, ``median_ci95_tasks``, :func:`task_level_intervals`): scenarios resampled too.
    """
    flat = {e: st.reshape(-1, st.shape[-1]) for e, st in stacks.items()}
    out = aggregate_intervals(flat, reps, seed)
    for e, st in stacks.items():
        out[e]["training_seeds"] = int(st.shape[0])
        tasks = task_level_intervals(st, reps, seed)
        out[e] |= {"iqm_ci95_tasks": tasks["iqm_ci95"], "median_ci95_tasks": tasks["median_ci95"]}
        if st.shape[0] > 1:
            two = two_level_intervals(st, reps, seed)
            out[e] |= {"iqm_ci95_stacked": out[e]["iqm_ci95"], "median_ci95_stacked": out[e]["median_ci95"],
                       "iqm_ci95": two["iqm_ci95"], "median_ci95": two["median_ci95"], "interval": "two-level"}
        else:
            out[e]["interval"] = "stratified"
    return out


def performance_profiles(matrices: dict[str, np.ndarray], taus=TAUS_DEG, reps: int = REPS,
                         seed: int = 0) -> dict[str, dict]:
    """Entry -> the fraction of runs x scenarios with E_RMS@K < tau at each tau, with its 95 % band (rliable)."""
    from rliable import library as rly

    taus = np.asarray(taus, dtype=float)
    # rliable counts scores above tau; an error below tau is a negated error above -tau
    negated = {e: -m for e, m in matrices.items()}
    # rliable's score_distributions (the fraction of runs x scenarios above each threshold), at once for all
    def above(s: np.ndarray) -> np.ndarray:
        return (s.reshape(-1, 1) > -taus).mean(axis=0)

    points, cis = _interval_estimates(rly, negated, above, reps, seed)
    return {e: {"tau_deg": taus.tolist(), "fraction": points[e].tolist(), "low": cis[e][0].tolist(),
                "high": cis[e][1].tolist()} for e in matrices}


def paired_improvement(a: np.ndarray, b: np.ndarray) -> float:
    """P(A < B): per scenario (column), the fraction of seeds (rows) where A is lower (ties half), averaged."""
    wins = (a < b).astype(float) + 0.5 * (a == b)
    return float(wins.mean(axis=0).mean())


def mann_whitney_improvement(x: np.ndarray, y: np.ndarray) -> float:
    """The probability of improvement of rliable (higher scores x over y), computed at once for all scenarios.

    Per scenario, U / (n m) with U = #(x > y) + #(x = y) / 2 (scipy's Mann-Whitney U), averaged over
    scenarios; the same value as rliable's function, which loops over scenarios and calls scipy.
    """
    gt = (x[:, None, :] > y[None, :, :]).mean(axis=(0, 1))
    eq = (x[:, None, :] == y[None, :, :]).mean(axis=(0, 1))
    return float(np.mean(gt + 0.5 * eq))


def mann_whitney_p_value(a: np.ndarray, b: np.ndarray) -> float:
    """One-sided p-value of P(A < B) > 0.5: the scenarios' Mann-Whitney statistics, normal approximation.

    Under the null (A's and B's runs exchangeable within every scenario), each scenario's U / (n m) has
    mean 1/2 and the tie-corrected variance of scipy's Mann-Whitney test; their average is referred to a
    normal distribution. A scenario where both entries are deterministic counts as one run of each.
    """
    point, var = 0.0, 0.0
    for j in range(a.shape[1]):
        x, y = a[:, j], b[:, j]
        if np.ptp(x) == 0.0 and np.ptp(y) == 0.0:  # a deterministic scenario: one run of each, not n
            x, y = x[:1], y[:1]
        n, m = x.size, y.size
        point += float(np.mean((x[:, None] < y[None, :]) + 0.5 * (x[:, None] == y[None, :])))
        _, counts = np.unique(np.concatenate([x, y]), return_counts=True)
        ties = float(np.sum(counts ** 3 - counts)) / ((n + m) * (n + m - 1))
        var += (n + m + 1 - ties) / (12.0 * n * m)
    point, sd = point / a.shape[1], np.sqrt(var) / a.shape[1]
    if sd == 0.0:
        return 1.0
    return float(stats.norm.sf((point - 0.5) / sd))


def holm(p_values: list[float]) -> list[float]:
    """Holm-Bonferroni adjusted p-values (step-down, monotone, capped at 1), in the given order."""
    order = np.argsort(p_values)
    k = len(p_values)
    adjusted = np.empty(k)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (k - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted.tolist()


def clopper_pearson(wins: int, n: int, level: float = 0.95) -> list[float]:
    """The exact (Clopper-Pearson) interval of a binomial proportion, scipy's ``binomtest``."""
    ci = stats.binomtest(wins, n).proportion_ci(confidence_level=level, method="exact")
    return [float(ci.low), float(ci.high)]


def probability_of_improvement(matrices: dict[str, np.ndarray], pairs: list[tuple[str, str]], reps: int = REPS,
                               seed: int = 0, normalized: dict[str, np.ndarray] | None = None,
                               tasks: list[str] | None = None) -> list[dict]:
    """Per pair: rliable's P(A better than B) with its interval and a Holm-adjusted p-value; the paired wins.

    The paired win fraction: A's wins (ties half) over the paired runs, a scenario where both entries are
    deterministic counting as one run; its interval is Clopper-Pearson where it is a count of wins (no
    ties), else the percentile interval from resampling each scenario's seeds jointly for A and B.
    Also the power statement of :func:`~brhl_benchmarks.report.power.power_statement`: the mean paired
    difference (deg, per seed averaged over scenarios), its std, the seeds for power and the tasks whose
    seeds vary; the per-task differences (on ``normalized`` scores where given) and the tasks for power.
    ``tasks``: the scenarios' names, the columns of the matrices.
    """
    from rliable import library as rly

    rng = np.random.default_rng(seed)
    out = []
    for x, y in pairs:
        a, b = matrices[x], matrices[y]
        na, nb = (normalized[x], normalized[y]) if normalized is not None else (None, None)
        # rliable's P(X > Y) is for higher scores: a lower error is a higher negated error
        points, cis = _interval_estimates(rly, {"pair": (-a, -b)}, mann_whitney_improvement, reps, seed)
        if a.shape[0] != b.shape[0]:  # training seeds x evaluation seeds against evaluation seeds: pair by the latter
            rows = np.lcm(a.shape[0], b.shape[0])
            a, b = np.tile(a, (rows // a.shape[0], 1)), np.tile(b, (rows // b.shape[0], 1))
            if na is not None:
                na, nb = np.tile(na, (rows // na.shape[0], 1)), np.tile(nb, (rows // nb.shape[0], 1))
        n, m = a.shape
        # a scenario where both are deterministic is one paired run, not n copies of it
        once = (np.ptp(a, axis=0) == 0.0) & (np.ptp(b, axis=0) == 0.0)
        weight = np.where(once, 1.0 / n, 1.0)
        trials = int(round(weight.sum() * n))
        wins = float((((a < b) + 0.5 * (a == b)) * weight).sum())
        if not np.any(a == b):
            ci, method = clopper_pearson(int(round(wins)), trials), "clopper-pearson"
        else:
            draws = rng.integers(0, n, size=(reps, n, m))  # seeds resampled within each scenario
            cols = np.arange(m)
            boot = [float((((a[d, cols] < b[d, cols]) + 0.5 * (a[d, cols] == b[d, cols])) * weight).sum()) / trials
                    for d in draws]
            ci, method = [float(v) for v in np.percentile(boot, [2.5, 97.5])], "paired bootstrap"
        out.append({"a": x, "b": y, "p_a_better": float(points["pair"]),
                    "p_ci95": [float(v) for v in np.ravel(cis["pair"])],
                    "p_value": mann_whitney_p_value(matrices[x], matrices[y]),
                    "paired_win_fraction": wins / trials, "paired_wins": wins, "paired_runs": trials,
                    "ci95": ci, "ci95_method": method}
                   | power_statement(a, b, tasks, na, nb) | {
                    "runs": n, "scenarios": m})
    for c, adjusted in zip(out, holm([c["p_value"] for c in out]), strict=True):
        c["p_holm"] = adjusted
    return out


def comparable(entry: str, training_seeds: int) -> bool:
    """Whether an entry enters comparisons: not a trained one with fewer than MIN_TRAINING_SEEDS seeds."""
    return not trained(entry) or training_seeds >= MIN_TRAINING_SEEDS


def scenario_sets(track: list[str], scenarios: dict) -> dict[str, list[str]]:
    """Track-v0's ideal-knee scenarios, the held-out ones among them, and those that change the actuator."""
    ideal = [s for s in track if not scenarios[s].actuator_change]
    return {"track": ideal, "held_out": [s for s in ideal if scenarios[s].held_out],
            "actuator_change": [s for s in track if scenarios[s].actuator_change]}


def across_scenarios(rows: list[dict], scenario_sets: dict[str, list[str]], iterations: int,
                     entries: list[str]) -> dict[str, dict]:
    """Set name -> per-entry aggregates (deg and normalized), profiles and the leaders' comparisons.

    The leaders are picked once, on the first set (by normalized IQM where the reference ran, else in
    degrees), among the entries compared, and compared on the sets of :data:`COMPARED_SETS`.
    """
    out: dict[str, dict] = {}
    pairs: list[tuple[str, str]] | None = None
    for name, scenarios in scenario_sets.items():
        if not scenarios:
            continue
        matrices, common, seeds = score_matrices(rows, scenarios, iterations, entries)
        if not common:
            continue
        stacks, training_seeds = training_seed_stacks(matrices)
        flat = {e: st.reshape(-1, st.shape[-1]) for e, st in stacks.items()}
        agg = replicated_intervals(stacks)
        normalized = normalize(matrices)
        norm_agg = norm_flat = None
        if normalized is not None:
            norm_stacks, _ = training_seed_stacks(normalized)
            norm_agg = replicated_intervals(norm_stacks)
            norm_flat = {e: st.reshape(-1, st.shape[-1]) for e, st in norm_stacks.items()}
        key = norm_agg or agg
        order = sorted(agg, key=lambda e: key[e]["iqm"])
        compared = [e for e in order if comparable(e, training_seeds[e])]
        if pairs is None:
            leaders = compared[:LEADERS]
            pairs = [(x, y) for i, x in enumerate(leaders) for y in leaders[i + 1:]]
        here = [(x, y) for x, y in pairs if x in flat and y in flat] if name in COMPARED_SETS else []
        comparisons = probability_of_improvement(flat, here, normalized=norm_flat, tasks=common)
        for c in comparisons:
            c["in_sample"] = [s for s in common if in_sample(c["a"], s) or in_sample(c["b"], s)]
        out[name] = {"scenarios": common, "seeds": seeds, "order": order, "aggregates": agg,
                     "normalized_by": REFERENCE if norm_agg else None, "normalized": norm_agg,
                     "training_seeds": training_seeds,
                     "not_compared": [e for e in order if e not in compared],
                     "correction": "holm", "profiles": performance_profiles(flat),
                     "probability_of_improvement": comparisons}
    return out


__all__ = ["across_scenarios", "aggregate_intervals", "clopper_pearson", "comparable", "holm",
           "mann_whitney_improvement", "mann_whitney_p_value", "merge_training_seeds", "normalize",
           "paired_improvement", "performance_profiles", "probability_of_improvement", "replicated_intervals",
           "scenario_sets", "score_matrices", "seeds_for_power", "task_level_intervals", "training_seed_stacks",
           "two_level_intervals"]
