"""The studies (``benchmarks/studies/``, not installed) as the tests reach them: a script's path, or its module."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

STUDIES = Path(__file__).resolve().parents[1] / "benchmarks" / "studies"


def script(name: str) -> Path:
    """The path of study ``name`` (``"perf/step_cost"``), as a user runs it: ``python <path>``."""
    path = STUDIES / f"{name}.py"
    if not path.is_file():
        raise FileNotFoundError(f"no study {name!r}: {path} does not exist")
    return path


def load(name: str) -> ModuleType:
    """Study ``name`` imported as a module (its ``main`` guarded, so nothing runs), for its functions."""
    key = "study_" + name.replace("/", "_")
    if key in sys.modules:
        return sys.modules[key]
    spec = importlib.util.spec_from_file_location(key, script(name))
    module = importlib.util.module_from_spec(spec)
    sys.modules[key] = module
    spec.loader.exec_module(module)
    return module
