"""Tick marks of a log axis whose labels do not print over each other.

Matplotlib labels a log axis at its decades, and, where the axis spans less than one, at minor ticks in
scientific notation (``2 x 10^1``, ``3 x 10^1``, ...), which collide in a narrow panel. Here: over a
range of more than one decade, at most a few decades are labelled; over a narrower one, a few round values
(those of a linear axis over the same range); minor ticks stay unlabelled either way.
"""

from __future__ import annotations

import math

import numpy as np


def _label(value: float, _pos=None) -> str:
    """A tick's label: plain decimals from 0.001 to 1e5, a power of ten outside."""
    if value <= 0:
        return ""
    if 1e-3 <= value < 1e5:
        return f"{value:g}"
    return f"1e{round(math.log10(value))}" if math.isclose(10 ** round(math.log10(value)), value) else f"{value:.0e}"


def log_ticks(low: float, high: float, most: int = 4) -> list[float]:
    """At most ``most`` tick values on a log axis from ``low`` to ``high`` (both > 0)."""
    if not (math.isfinite(low) and math.isfinite(high)) or low <= 0 or high <= low:
        return []
    first, last = math.ceil(math.log10(low) - 1e-9), math.floor(math.log10(high) + 1e-9)
    if last - first >= 1:  # two decades or more inside: every step-th decade
        step = math.ceil((last - first + 1) / most)
        return [10.0 ** d for d in range(first, last + 1, step)]
    # about a decade: 1, 2 and 5 times its powers of ten
    values = [f * 10.0 ** d for d in range(first - 1, last + 1) for f in (1, 2, 5) if low <= f * 10.0 ** d <= high]
    if len(values) >= 3:
        return values[::math.ceil(len(values) / most)]
    from matplotlib.ticker import MaxNLocator

    values = MaxNLocator(nbins=most - 1, steps=[1, 2, 2.5, 5, 10]).tick_values(low, high)
    values = [float(v) for v in values if low <= v <= high and v > 0]
    # on a log axis the round values crowd at the top of a decade: drop those closer than a sixth of the span
    span, kept = math.log10(high / low), []
    for v in values:
        if not kept or math.log10(v / kept[-1]) >= span / 6:
            kept.append(v)
    return kept if len(kept) >= 2 else [float(f"{low:.2g}"), float(f"{high:.2g}")]


def log_axis(ax, which: str = "x", most: int = 4) -> None:
    """Put a log scale on ``ax``'s ``which`` axis with :func:`log_ticks` over its current limits."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullFormatter

    axis = ax.xaxis if which == "x" else ax.yaxis
    (ax.set_xscale if which == "x" else ax.set_yscale)("log")
    low, high = (ax.get_xlim() if which == "x" else ax.get_ylim())
    low, high = min(low, high), max(low, high)
    ticks = log_ticks(low, high, most)
    if ticks:
        axis.set_major_locator(FixedLocator(ticks))
        axis.set_major_formatter(FuncFormatter(_label))
    axis.set_minor_formatter(NullFormatter())
    (ax.set_xlim if which == "x" else ax.set_ylim)(low, high)


def finite_range(*arrays) -> tuple[float, float] | None:
    """The smallest and largest positive finite value among ``arrays`` (None if there is none)."""
    values = np.concatenate([np.ravel(np.asarray(a, dtype=float)) for a in arrays]) if arrays else np.array([])
    values = values[np.isfinite(values) & (values > 0)]
    return (float(values.min()), float(values.max())) if values.size else None


__all__ = ["finite_range", "log_axis", "log_ticks"]
