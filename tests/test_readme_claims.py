"""The READMEs' headline numbers are the committed headline board's: every value is read back from its JSON."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
NUMBER = r"(-?\d+(?:\.\d+)?(?:e-?\d+)?)"


def _block(text: str, name: str) -> tuple[Path, list[str]]:
    """The table rows between ``<!-- name: path -->`` and ``<!-- /name -->``, and the JSON file named."""
    match = re.search(rf"<!-- {name}: (\S+) -->\n(.*?)<!-- /{name} -->", text, re.S)
    assert match, f"the README has no {name} block"
    rows = [line for line in match.group(2).splitlines() if line.startswith("| `")]
    return REPO / match.group(1), rows


def _close(shown: str, value: float) -> bool:
    """``shown`` is ``value`` as printed: the same to the digits shown (three or two decimals, or a p-value)."""
    digits = len(shown.split(".")[1]) if "." in shown and "e" not in shown else None
    if digits is not None:
        return abs(float(shown) - value) <= 0.5 * 10 ** -digits + 1e-12
    return abs(float(shown) - value) <= 0.01 * abs(value) + 1e-12


def test_the_headline_table_is_the_boards() -> None:
    path, rows = _block((REPO / "README.md").read_text(), "headline")
    board = json.loads(path.read_text())["across_scenarios"]
    assert len(rows) >= 4
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        entry = cells[0].strip("`").split("`")[0]
        for shown, where in zip((cells[2], cells[4]), ("held_out", "track"), strict=True):
            iqm, low, high = re.fullmatch(rf"{NUMBER} \[{NUMBER}, {NUMBER}\]", shown).groups()
            rec = board[where]["normalized"][entry]
            assert _close(iqm, rec["iqm"]) and _close(low, rec["iqm_ci95"][0]) and _close(high, rec["iqm_ci95"][1]), \
                (entry, where, shown, rec)
        # the held-out IQM's task-level interval: the tasks resampled too
        low, high = re.fullmatch(rf"\[{NUMBER}, {NUMBER}\]", cells[3]).groups()
        rec = board["held_out"]["normalized"][entry]
        assert _close(low, rec["iqm_ci95_tasks"][0]) and _close(high, rec["iqm_ci95_tasks"][1]), (entry, cells[3])


def test_the_headline_comparisons_are_the_boards() -> None:
    path, rows = _block((REPO / "benchmarks" / "README.md").read_text(), "comparisons")
    board = json.loads(path.read_text())["across_scenarios"]
    assert rows
    for row in rows:
        a, b, where, p, p_holm, wins, seeds, varying, lower, tasks = [c.strip() for c in row.strip("|").split("|")]
        pair = next(c for c in board[where]["probability_of_improvement"]
                    if (c["a"], c["b"]) == (a.strip("`"), b.strip("`")))
        value, low, high = re.fullmatch(rf"{NUMBER} \[{NUMBER}, {NUMBER}\]", p).groups()
        assert _close(value, pair["p_a_better"]) and _close(low, pair["p_ci95"][0]) and _close(high, pair["p_ci95"][1])
        assert _close(p_holm, pair["p_holm"])
        value, low, high = re.fullmatch(rf"{NUMBER} \[{NUMBER}, {NUMBER}\]", wins).groups()
        assert _close(value, pair["paired_win_fraction"]) and _close(low, pair["ci95"][0])
        assert (None if seeds == "-" else int(seeds)) == pair["seeds_for_power"]
        assert varying == f"{pair['tasks_with_seed_variance']} of {pair['scenarios']}"
        assert lower == f"{pair['tasks_a_lower']} of {pair['scenarios']}"
        assert (None if tasks == "-" else int(tasks)) == pair["tasks_for_power"]


def test_the_check_would_see_a_wrong_number() -> None:
    assert _close("0.443", 0.4432) and not _close("0.443", 0.4449)
    assert _close("3.53e-05", 3.53e-05) and not _close("3.53e-05", 4e-05)
