"""``brhl_baselines.presets.write_preset``: the one way the tuning scripts write the preset files."""

from __future__ import annotations

import json

import pytest

from brhl_baselines import presets
from brhl_gym.errors import ArgumentError

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("kind", sorted(presets.PRESET_FILES))
def test_rewriting_a_committed_preset_gives_the_same_bytes(kind, tmp_path) -> None:
    committed = presets.PRESET_FILES[kind]
    if not committed.is_file():
        pytest.skip(f"{committed.name} is missing")
    out = presets.write_preset(kind, json.loads(committed.read_text()), tmp_path / committed.name)
    assert out == tmp_path / committed.name and out.read_bytes() == committed.read_bytes()
    assert [p.name for p in tmp_path.iterdir()] == [committed.name]  # no temporary file left


def test_the_written_file_is_what_the_readers_read(tmp_path, monkeypatch) -> None:
    data = json.loads(presets.AUTO_PATH.read_text())
    data["best"]["config"]["lead"] = 2
    monkeypatch.setattr(presets, "AUTO_PATH", tmp_path / "ilc_auto.json")
    presets.write_preset("auto", data, presets.AUTO_PATH)
    assert presets.auto_config().lead == 2


@pytest.mark.parametrize("kind, payload, match", [
    ("best", {}, "kind must be one of"),
    ("auto", {"best": {}}, "KeyError"),
    ("auto", {"best": {"config": {"gamma": -1.0}}}, "positive definite"),
    ("norm_optimal", {"best": {"q_filter_hz": 30.0, "r_weight": 0.0}}, "r_weight"),
    ("tuned", {"schemes": {}}, "KeyError"),
])
def test_a_preset_the_readers_would_refuse_is_not_written(kind, payload, match, tmp_path) -> None:
    with pytest.raises(ArgumentError, match=match):
        presets.write_preset(kind, payload, tmp_path / "preset.json")
    assert not list(tmp_path.iterdir())


def test_tuned_presets_must_start_from_their_files_first_input(tmp_path) -> None:
    data = json.loads(presets.TUNED_PATH.read_text())
    with pytest.raises(ArgumentError, match="initial_input"):
        presets.write_preset("tuned_model_input", data, tmp_path / "x.json")
    with pytest.raises(ArgumentError, match="not JSON|TypeError"):
        presets.write_preset("tuned", {**data, "extra": object()}, tmp_path / "x.json")


def test_the_walking_preset_has_its_own_file_and_refuses_a_model_input() -> None:
    assert presets.tuned_path(ground=True) == presets.TUNED_WALK_PATH != presets.tuned_path()
    with pytest.raises(ArgumentError, match="initial_input"):
        presets.tuned_path("model", ground=True)
    with pytest.raises(ArgumentError, match="ground"):
        presets.tuned_path(ground="yes")
    if presets.TUNED_WALK_PATH.is_file():
        walking, rig = presets.tuned_config("open_closed", ground=True), presets.tuned_config("open_closed")
        assert walking.initial_input == rig.initial_input == "zero"
