"""The identified lifted model of an environment's nominal plant, cached on disk.

A cached model is keyed on the arguments of the nominal plant and on the code that identifies it. That
code is found from the objects that produce the model, not from file names: the modules that define
:func:`~brhl_baselines.lifted.identify`, :func:`~brhl_baselines.lifted.nominal_input`, this module and
the environment's registered entry point, and every module of their packages that those import, directly
or transitively, at module level or inside a function (:func:`model_modules`). Moving or renaming a file
therefore changes the key instead of keeping a stale model.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import importlib.util
import os
import sys
import tempfile
from collections.abc import Iterable
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from types import ModuleType

import gymnasium as gym
import numpy as np
import pybullet as pb

from brhl_baselines.lifted import LiftedModel, identify, nominal_input
from brhl_gym.errors import ArgumentError
from brhl_gym.gait import winter_gait_path

CACHE_ENV = "BRHL_GYM_CACHE"
"""Environment variable naming the cache directory (default ``~/.cache/brhl_gym``)."""
_IGNORED_KWARGS = ("disturbances", "render_mode", "knee_actuator", "damper_model", "tracking_weight",
                   "effort_weight")
"""What the nominal model leaves out: disturbances, rendering, the reward's weights (which do not change
the plant) and the MR damper, whose internal state a saved PyBullet state cannot hold; a controller
knows the rigid-body plant with an ideal knee drive."""
_MODEL_ARRAYS = ("p", "pv", "u0", "y0", "v0", "r", "rv", "grid")
"""The arrays of a :class:`~brhl_baselines.lifted.LiftedModel` saved beside its ``control_dt``."""
MODEL_PRODUCERS = (identify, nominal_input)
"""The functions whose code produces a cached model; their modules root :func:`model_modules`."""


def cache_dir() -> Path:
    """Where identified models are kept: ``$BRHL_GYM_CACHE`` or ``~/.cache/brhl_gym``."""
    return Path(os.environ.get(CACHE_ENV) or Path.home() / ".cache" / "brhl_gym")


def _module_source(module: ModuleType) -> str:
    """The source code of ``module`` as it is on disk now, read by the loader that imported it.

    Raises:
        ArgumentError: the module has no source (a compiled extension or a frozen module).
    """
    source = module.__spec__.loader.get_source(module.__name__)
    if source is None:
        raise ArgumentError(f"module {module.__name__} has no source code to key the lifted-model cache on")
    return source


@functools.lru_cache(maxsize=256)
def _imported_names(package: str, source: str) -> tuple[tuple[str, str | None], ...]:
    """(module name, imported attribute or None) of every import statement of ``source``, made absolute.

    Args:
        package: the package that relative imports of ``source`` start from.
        source: a module's source code (the cache key: parsing is the slow part of :func:`model_modules`).
    """
    names = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            names += [(alias.name, None) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{anchor}.{base}" if base else anchor
            names += [(base, alias.name) for alias in node.names]
    return tuple(names)


def model_modules(roots: Iterable[ModuleType]) -> list[ModuleType]:
    """``roots`` and every module of their top-level packages that they import, transitively, by name.

    Imports are read from each module's source (module level and inside functions), so the set does not
    depend on what else a process happens to have imported. A ``from a import b`` counts ``a``, and
    ``a.b`` too when ``b`` is a submodule; ``import a.b`` counts ``a`` and ``a.b``, whose code an import
    runs. Modules outside the roots' packages (NumPy, PyBullet, ...) are left out; PyBullet enters the key
    through its version in :func:`code_digest`.
    """
    todo = list(roots)
    packages = {m.__name__.partition(".")[0] for m in todo}
    seen: dict[str, ModuleType] = {}
    while todo:
        module = todo.pop()
        if module.__name__ in seen:
            continue
        seen[module.__name__] = module
        package = module.__name__ if hasattr(module, "__path__") else module.__name__.rpartition(".")[0]
        for name, attribute in _imported_names(package, _module_source(module)):
            if name.partition(".")[0] not in packages:
                continue
            parts = name.split(".")
            found = [importlib.import_module(".".join(parts[:i])) for i in range(1, len(parts) + 1)]
            todo += found
            if attribute and hasattr(found[-1], "__path__") and importlib.util.find_spec(f"{name}.{attribute}"):
                todo.append(importlib.import_module(f"{name}.{attribute}"))  # a submodule, imported or not yet
    return [seen[name] for name in sorted(seen)]


def entry_point_module(env_id: str) -> ModuleType:
    """The module of the class or function that ``gym.make(env_id)`` calls (its registered entry point)."""
    entry = gym.spec(env_id).entry_point
    if callable(entry):
        return sys.modules[entry.__module__]
    return importlib.import_module(entry.partition(":")[0])


def code_digest(modules: Iterable[ModuleType]) -> str:
    """A digest of PyBullet's version and each module's name and source; a cached model is stale when any changes.

    Args:
        modules: the modules whose code identifies the model (see :func:`model_modules`).
    """
    try:
        h = hashlib.sha256(version("pybullet").encode())
    except PackageNotFoundError:
        h = hashlib.sha256(str(pb.getAPIVersion()).encode())
    for module in sorted(modules, key=lambda m: m.__name__):
        h.update(module.__name__.encode())
        h.update(_module_source(module).encode())
    return h.hexdigest()


def nominal_kwargs(env) -> tuple[str, dict]:
    """The registered id and the ``gym.make`` keyword arguments of ``env``'s nominal plant (see below)."""
    spec = env.unwrapped.spec if env.spec is None else env.spec
    if spec is None:
        raise ArgumentError("env must be made with gym.make (its spec names the nominal environment to identify)")
    return spec.id, {k: v for k, v in spec.kwargs.items() if k not in _IGNORED_KWARGS}


def model_key(env_id: str, kwargs: dict) -> str:
    """The cache key (20 hex digits) of the nominal plant ``gym.make(env_id, **kwargs)``'s lifted model.

    A digest of the arguments, of the code (:func:`code_digest` of :func:`model_modules` rooted at
    :data:`MODEL_PRODUCERS`, this module and the entry point) and of the gait file's contents (the
    bundled gait unless ``gait`` names a file).
    """
    gait = kwargs.get("gait")
    gait_file = Path(gait) if isinstance(gait, str | Path) and Path(gait).is_file() else winter_gait_path()
    gait_bytes = gait_file.read_bytes() if gait_file.is_file() else b""
    roots = [sys.modules[f.__module__] for f in MODEL_PRODUCERS]
    roots += [sys.modules[__name__], entry_point_module(env_id)]
    digest = code_digest(model_modules(roots))
    key = hashlib.sha256(repr((env_id, sorted(kwargs.items()), digest, gait_bytes)).encode())
    return key.hexdigest()[:20]


def lifted_model(env, directory: Path | None = None) -> LiftedModel:
    """The lifted model of ``env``'s nominal plant, identified about the computed-torque input, cached.

    The nominal plant is ``env``'s registered environment with the same arguments but no disturbances
    and an ideal knee drive: what a controller may know. The first call identifies it
    (:func:`~brhl_baselines.lifted.identify`) and saves it in ``directory`` (default :func:`cache_dir`)
    under :func:`model_key`; later calls, in any process, load it.
    """
    env_id, kwargs = nominal_kwargs(env)
    directory = Path(directory) if directory is not None else cache_dir()
    path = directory / f"lifted_{model_key(env_id, kwargs)}.npz"
    if path.is_file():
        with np.load(path) as data:
            return LiftedModel(**{k: data[k] for k in _MODEL_ARRAYS}, control_dt=float(data["control_dt"]))
    spec = env.unwrapped.spec if env.spec is None else env.spec
    nominal = gym.make(env_id, max_episode_steps=spec.max_episode_steps, **kwargs)  # the same trial length
    try:
        model = identify(nominal, nominal_input(nominal))
    finally:
        nominal.close()
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix=".npz", dir=directory)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, control_dt=model.control_dt, **{k: getattr(model, k) for k in _MODEL_ARRAYS})
        os.replace(tmp, path)  # atomic: concurrent workers never read a partial file
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return model
