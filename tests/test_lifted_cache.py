"""The lifted-model cache's key: the code it covers is found from module objects, never from file names."""

from __future__ import annotations

import ast
import importlib
import inspect
import sys

import pytest

import brhl_baselines.lifted_cache as lifted_cache
import brhl_gym  # noqa: F401  (registers BRHL/Track-v0)
import brhl_gym.sim

pytestmark = pytest.mark.integration

ENV_ID = "BRHL/Track-v0"


def _roots():
    return [sys.modules[f.__module__] for f in lifted_cache.MODEL_PRODUCERS] + [lifted_cache]


def test_the_key_covers_the_producers_the_evaluator_and_the_simulator() -> None:
    names = {m.__name__ for m in lifted_cache.model_modules(_roots() + [lifted_cache.entry_point_module(ENV_ID)])}
    assert {"brhl_baselines.lifted", "brhl_baselines.lifted_cache", "brhl_baselines.contract",
            "brhl_baselines.feedback", "brhl_baselines.ilc_config", "brhl_gym", "brhl_gym.sim",
            "brhl_gym.envs.track", "brhl_gym.robot.dynamics", "brhl_gym.robot.knee_stop"} <= names
    assert not {n for n in names if n.partition(".")[0] not in ("brhl_baselines", "brhl_gym")}, names


def test_the_key_changes_when_a_modules_source_changes(monkeypatch) -> None:
    before = lifted_cache.model_key(ENV_ID, {})
    assert lifted_cache.model_key(ENV_ID, {}) == before  # deterministic
    getsource = lifted_cache._module_source

    def edited(module):
        return getsource(module) + ("\n# edited\n" if module is brhl_gym.sim else "")

    monkeypatch.setattr(lifted_cache, "_module_source", edited)
    assert lifted_cache.model_key(ENV_ID, {}) != before


def test_a_moved_producer_takes_its_new_module_into_the_key(tmp_path, monkeypatch) -> None:
    """A producer in a module of its own, which imports another inside a function: both are hashed."""
    package = tmp_path / "moved_pkg"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "producer.py").write_text("def produce():\n    from moved_pkg import helper\n    return helper.X\n")
    (package / "helper.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    producer = importlib.import_module("moved_pkg.producer")
    monkeypatch.setattr(lifted_cache, "MODEL_PRODUCERS", (*lifted_cache.MODEL_PRODUCERS, producer.produce))
    assert {"moved_pkg.producer", "moved_pkg.helper"} <= {m.__name__ for m in lifted_cache.model_modules([producer])}
    before = lifted_cache.model_key(ENV_ID, {})
    (package / "helper.py").write_text("X = 2  # another value\n")
    assert lifted_cache.model_key(ENV_ID, {}) != before
    for name in ("moved_pkg.helper", "moved_pkg.producer", "moved_pkg"):
        sys.modules.pop(name, None)


def test_the_cache_names_no_source_file() -> None:
    tree = ast.parse(inspect.getsource(lifted_cache))
    strings = [n.value for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str)]
    assert not [s for s in strings if s.endswith((".py", ".urdf", ".csv"))], strings


@pytest.mark.parametrize("level, module, expected", [(1, "lifted", "pkg.sub.lifted"), (2, None, "pkg"),
                                                     (1, None, "pkg.sub")])
def test_relative_imports_are_made_absolute(level, module, expected) -> None:
    source = f"from {'.' * level}{module or ''} import x\n"
    assert lifted_cache._imported_names("pkg.sub", source) == ((expected, "x"),)
