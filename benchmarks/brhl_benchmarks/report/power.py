"""How many seeds, and how many tasks, a paired difference between two entries would take to detect.

Two units of replication answer two questions. Seeds: would more evaluation seeds on *these* tasks show
the difference? The per-seed difference (A - B, averaged over the tasks) has a spread only from the tasks
where the paired difference varies over seeds; a deterministic task (the same run on every seed) adds
none, so where few tasks vary, the seed count speaks of those few, and where none vary it is undefined.
Tasks: would more tasks *like these* show it? Each task contributes one value, the mean over seeds of
A's score minus B's as a fraction of the reference entry's (PD's) on the same seed, so that tasks of
different scales weigh alike; the count is that of tasks drawn from the same spread.

Both counts use the normal approximation of a two-sided paired test (:func:`units_for_power`).
"""

from __future__ import annotations

import numpy as np
from scipy import stats

POWER, ALPHA = 0.80, 0.05
"""The power statement's target power and two-sided level."""


def units_for_power(differences, power: float = POWER, alpha: float = ALPHA) -> int | None:
    """Paired units needed to detect the observed mean difference at ``power``, two-sided level ``alpha``.

    The normal approximation n = ((z_{1-alpha/2} + z_power) sd / mean)^2, from the mean and sample std of
    the per-unit differences, at least 2. None where the mean difference is 0 (nothing to detect) or
    the differences do not vary (no spread to power against: the formula would return its floor).
    """
    d = np.asarray(differences, dtype=float)
    delta, sd = float(np.mean(d)), float(np.std(d, ddof=1)) if d.size > 1 else 0.0
    if delta == 0.0 or sd == 0.0:
        return None
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(power)
    return max(2, int(np.ceil((z * sd / delta) ** 2)))


seeds_for_power = units_for_power
"""The seeds version: the unit is the evaluation seed (the per-seed difference, averaged over tasks)."""


def power_statement(a: np.ndarray, b: np.ndarray, tasks: list[str] | None = None,
                    a_normalized: np.ndarray | None = None, b_normalized: np.ndarray | None = None) -> dict:
    """The seed-level and task-level power of the paired difference of two (seeds x tasks) score matrices.

    ``a`` and ``b``: the scores (deg), paired by row (seed) and column (task); ``a_normalized`` and
    ``b_normalized``: the same as fractions of the reference's, for the task-level unit (without them the
    task-level differences are in degrees). Returns:

    - ``mean_difference_deg``, ``sd_difference_deg``, ``seeds_for_power``: the per-seed difference averaged
      over tasks, its sample std over seeds, and the seeds needed (None without seed variance);
    - ``tasks_with_seed_variance``: how many tasks' paired differences vary over seeds (the only source
      of the seed std), and ``largest_seed_variance_share`` with ``largest_seed_variance_task``: the share
      of the summed per-task variances that the most variable task holds (None without any);
    - ``task_differences``, ``task_difference_unit``, ``mean_task_difference``, ``sd_task_difference``,
      ``tasks_a_lower``, ``tasks_for_power``: per task the mean paired difference over seeds (a fraction of
      the reference's, or deg), their mean and sample std over tasks, the tasks where A is lower, and the
      tasks needed at the same power and level (None where the tasks do not vary or agree to zero).
    """
    n, m = a.shape
    tasks = tasks if tasks is not None else [str(j) for j in range(m)]
    diff = (a - b).mean(axis=1)
    per_task_var = (a - b).var(axis=0, ddof=1) if n > 1 else np.zeros(m)
    varying = int(np.sum(np.ptp(a - b, axis=0) > 0.0))
    total = float(per_task_var.sum())
    largest = int(np.argmax(per_task_var))
    normalized = a_normalized is not None and b_normalized is not None
    task_diff = ((a_normalized - b_normalized) if normalized else (a - b)).mean(axis=0)
    return {"mean_difference_deg": float(diff.mean()),
            "sd_difference_deg": float(diff.std(ddof=1)) if n > 1 else 0.0,
            "seeds_for_power": units_for_power(diff) if n > 1 else None,
            "tasks_with_seed_variance": varying,
            "largest_seed_variance_share": float(per_task_var[largest] / total) if total > 0.0 else None,
            "largest_seed_variance_task": tasks[largest] if total > 0.0 else None,
            "task_differences": dict(zip(tasks, task_diff.tolist(), strict=True)),
            "task_difference_unit": "fraction of the reference" if normalized else "deg",
            "mean_task_difference": float(task_diff.mean()),
            "sd_task_difference": float(task_diff.std(ddof=1)) if m > 1 else 0.0,
            "tasks_a_lower": int(np.sum(task_diff < 0.0)),
            "tasks_for_power": units_for_power(task_diff) if m > 1 else None}


__all__ = ["ALPHA", "POWER", "power_statement", "seeds_for_power", "units_for_power"]
