"""The compiled per-step kernels (numba): compiled once for one signature, then loaded from the disk cache."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

KERNELS = {"brhl_gym.robot.dynamics": "rnea", "brhl_gym.sim": "_linkage_geometry",
           "brhl_gym.mr_damper": "_along_w"}

PROBE = f"""
import importlib, json
stats = {{}}
for module, name in {KERNELS!r}.items():
    kernel = getattr(importlib.import_module(module), name)
    stats[name] = [sum(kernel.stats.cache_hits.values()), sum(kernel.stats.cache_misses.values())]
print(json.dumps(stats))
"""


def test_a_new_process_loads_the_kernels_from_the_disk_cache() -> None:
    # the first process may compile (a fresh install); the second must find every kernel cached
    for _ in range(2):
        proc = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr[-2000:]
    stats = json.loads(proc.stdout.strip().splitlines()[-1])
    assert stats == {name: [1, 0] for name in KERNELS.values()}, stats


def test_the_kernels_keep_their_one_signature_through_trials(make_env) -> None:
    # an explicit signature: no call during a trial compiles another specialization (a pause mid-episode)
    import importlib

    env = make_env(knee_actuator="mr_damper", damper_model="bouc_wen")
    env.reset(seed=0)
    for action in np.random.default_rng(0).uniform(-0.5, 0.5, (40, 3)).astype(np.float32):
        env.step(action)
    for module, name in KERNELS.items():
        assert len(getattr(importlib.import_module(module), name).signatures) == 1, name
