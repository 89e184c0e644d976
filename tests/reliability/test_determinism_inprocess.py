"""Determinism in-process: the same seed gives the same episode, metric for metric and step for
step, for a baseline and the shipped PPO policy — on a fresh env and on one that ran other
episodes before — and another seed gives another episode."""

from __future__ import annotations

import pytest
from determinism_runs import inprocess_episodes as episodes

pytestmark = pytest.mark.slow

SEED, OTHER_SEED = 11, 12


def test_baseline_same_seed_same_episode_other_seed_another():
    first, other, again = episodes("logical", [SEED, OTHER_SEED, SEED])
    (fresh,) = episodes("logical", [SEED])
    assert first == again == fresh  # summaries (failures, replans, contacts, min separation...)
    assert first[1], "an episode has steps"
    assert other != first
    assert other[0].min_separation != first[0].min_separation


def test_ppo_same_seed_same_episode():
    (first,) = episodes("ppo", [SEED])
    (second,) = episodes("ppo", [SEED])
    assert first == second
    print(f"\nppo seed {SEED}: {first[0]}")
