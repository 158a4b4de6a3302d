"""RL-warm-started ILC on the board: torque PPO runs the first trial, the tuned open-closed law learns from it."""

from __future__ import annotations

import pytest

from brhl_baselines.contract import evaluate
from brhl_benchmarks.entries import ENTRIES, SEED_MARK, applies, in_sample, in_sample_scenarios, trained
from brhl_benchmarks.scenarios import make_env

pytestmark = pytest.mark.integration

HYBRID = "ppo_warm_started_ilc"


def test_the_hybrid_has_a_seed_entry_per_training_seed_of_its_policy() -> None:
    policy_seeds = sorted(name.partition(SEED_MARK)[2] for name in ENTRIES if name.startswith(f"ppo{SEED_MARK}"))
    hybrid_seeds = sorted(name.partition(SEED_MARK)[2] for name in ENTRIES if name.startswith(f"{HYBRID}{SEED_MARK}"))
    assert policy_seeds and hybrid_seeds == policy_seeds
    assert all(ENTRIES[f"{HYBRID}{SEED_MARK}{k}"].training_seed_of == HYBRID for k in hybrid_seeds)
    # its replication unit is the policy's training seed; it is in-sample wherever either parent is
    assert trained(HYBRID) and trained(f"{HYBRID}{SEED_MARK}{hybrid_seeds[0]}") and not trained("open_closed_ilc")
    # what it borrows, among the scenarios it runs in (Track-v0's: the walking preset's are not its)
    lent = set(in_sample_scenarios("open_closed_ilc")) | set(in_sample_scenarios("ppo"))
    assert {s for s in lent if applies(HYBRID, s)} == set(in_sample_scenarios(HYBRID)) != lent
    assert in_sample(f"{HYBRID}{SEED_MARK}{hybrid_seeds[0]}", "nominal")


@pytest.mark.parametrize("suffix", ["", f"{SEED_MARK}1"])
def test_the_first_trial_is_the_policys_and_the_second_learns_from_it(suffix: str) -> None:
    env = make_env("mismatch")  # a plant the policy did not train on
    try:
        policy = evaluate(ENTRIES[f"ppo{suffix}"].make(env), env, 2, seed=3)
        law = evaluate(ENTRIES["open_closed_ilc"].make(env), env, 2, seed=3)
        hybrid = evaluate(ENTRIES[f"{HYBRID}{suffix}"].make(env), env, 2, seed=3)
    finally:
        env.close()
    # trial 1 is the policy's, bit for bit; trial 2 is the law's update of it, neither parent's trial
    assert hybrid[0].rms_deg == policy[0].rms_deg and (hybrid[0].trial["torque"] == policy[0].trial["torque"]).all()
    assert hybrid[1].rms_deg not in (policy[1].rms_deg, law[1].rms_deg)
    assert hybrid[1].rms_deg < law[1].rms_deg  # started from the policy's input, not from zero
