"""The held-out suite is held out: no tuning, training or selection code can name its tasks, and no task
reuses the conditions of a scenario that tuned, trained or selected anything."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from brhl_benchmarks.entries import ENTRIES
from brhl_benchmarks.scenarios import HELD_OUT, HELD_OUT_SUITE, SCENARIOS

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
CHOOSERS = [*sorted((REPO / "benchmarks" / "studies" / "tuning").glob("*.py")),
            *sorted((REPO / "benchmarks" / "studies" / "rl").glob("*.py")),
            *sorted((REPO / "baselines" / "brhl_baselines").rglob("*.py")),
            *sorted((REPO / "baselines" / "brhl_baselines").rglob("*.y*ml")),
            *sorted((REPO / "baselines" / "brhl_baselines").glob("*.json")),
            *sorted((REPO / "baselines" / "brhl_baselines" / "models").rglob("*.json"))]
"""Everything that chooses something: the tuning and RL studies, the controllers, their presets, training
settings and the shipped models' records."""
USED_PERIODS = (0.7, 0.8, 1.0)
NAMED = re.compile(r"\b(" + "|".join(re.escape(n) for n in HELD_OUT) + r")\b")
"""A held-out task's name as a whole word."""
"""Gait periods (s) that the default environment, the old period scenario or a generalization run used."""


def test_the_suite_has_at_least_eight_tasks_and_is_what_held_out_names() -> None:
    assert len(HELD_OUT_SUITE) >= 8
    assert HELD_OUT == tuple(s.name for s in HELD_OUT_SUITE)
    assert all(SCENARIOS[s.name] is s for s in HELD_OUT_SUITE)


def test_no_task_reuses_a_condition_that_chose_anything() -> None:
    chose = {s for e in ENTRIES.values() for s in e.in_sample}
    assert chose, "the entries' records name where they were chosen"
    seen = {d for name in chose for d in SCENARIOS[name].disturbances}
    for task in HELD_OUT_SUITE:
        assert not set(task.disturbances) & seen, task.name
        assert task.env_kwargs.get("period", 0.8) not in USED_PERIODS or task.disturbances, task.name


def test_no_tuning_training_or_selection_code_names_a_held_out_task() -> None:
    assert len(CHOOSERS) > 20
    registries = re.compile(r"\b(HELD_OUT|HELD_OUT_SUITE|SCENARIOS)\b")
    for path in CHOOSERS:
        text = path.read_text(errors="replace")
        found = NAMED.findall(text)
        assert not found, f"{path.relative_to(REPO)} names held-out tasks {sorted(set(found))}"
        assert not registries.search(text), f"{path.relative_to(REPO)} reaches the scenario registry wholesale"


def test_the_check_would_see_a_name() -> None:
    assert NAMED.findall(f'runs = [("{HELD_OUT[0]}", 1000)]') == [HELD_OUT[0]]
    assert not NAMED.findall('runs = [("nominal", 1000)]')


def test_no_tuning_training_or_selection_code_uses_the_held_out_gaits() -> None:
    """The evaluation studies' gaits outside the training distribution (``studies/common.py``) choose nothing."""
    common = (REPO / "benchmarks" / "studies" / "common.py").read_text()
    assert "OUT_OF_DISTRIBUTION = {" in common and "def ood_curve(" in common
    for path in CHOOSERS:
        text = path.read_text(errors="replace")
        found = re.findall(r"\b(OUT_OF_DISTRIBUTION|ood_curve|OOD_PLANTS|OOD_SEEDS)\b", text)
        assert not found, f"{path.relative_to(REPO)} uses the held-out gaits: {sorted(set(found))}"
