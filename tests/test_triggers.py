"""EveryN: due once per multiple of n reached or crossed, counted in steps (not calls); ``first`` fires at once."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from landscape_gym.common.triggers import EveryN


def _fired(trigger: EveryN, steps) -> list[int]:
    return [int(s) for s in steps if trigger.due(s)]


def test_vectorized_step_jumps_fire_once_per_multiple_crossed():
    # 4 envs: num_timesteps goes 4, 8, 12, ...; each multiple of 10 fires at the first step past it.
    assert _fired(EveryN(10), range(4, 61, 4)) == [12, 20, 32, 40, 52, 60]


def test_a_jump_over_several_multiples_fires_once_and_waits_for_the_next():
    t = EveryN(10)
    assert _fired(t, [5, 37, 39, 40, 41]) == [37, 40]
    assert t.next_at == 50


def test_reaching_a_multiple_exactly_fires():
    assert _fired(EveryN(64), [63, 64, 127, 128, 192]) == [64, 128, 192]


def test_first_call_fires_whatever_its_step():
    assert _fired(EveryN(10, first=True), [3, 7, 10, 12, 20]) == [3, 10, 20]
    assert _fired(EveryN(10, first=True), [0, 1, 10]) == [0, 10]
    assert _fired(EveryN(10), [3, 7, 10]) == [10]


def test_resume_counts_from_a_later_step():
    t = EveryN(64)
    t.resume(100)
    assert t.next_at == 128
    assert _fired(t, [120, 128, 130]) == [128]
    t.resume(0)  # training restarted from zero
    assert _fired(t, [32, 64]) == [64]


@pytest.mark.parametrize("k", [1, 2, 3, 5, 7])
def test_generations_with_first_match_generation_one_and_every_multiple(k):
    assert _fired(EveryN(k, first=True), range(1, 101)) == [g for g in range(1, 101) if g == 1 or g % k == 0]


@pytest.mark.parametrize("every", [1, 50, 333])
def test_matches_the_crossing_rule_on_random_step_sequences(every):
    steps = np.cumsum(np.random.default_rng(every).integers(1, 200, size=300))
    expected, next_at = [], 0  # at the first call, then each time the steps cross a multiple of `every`
    for s in steps:
        if s >= next_at:
            next_at = (s // every + 1) * every
            expected.append(int(s))
    assert _fired(EveryN(every, first=True), steps) == expected


def test_plain_data_round_trip_goes_on_identically():
    t = EveryN(10)
    _fired(t, [4, 12, 16])
    copy = EveryN(**dataclasses.asdict(t))
    assert copy == t
    assert _fired(copy, [18, 20, 33]) == _fired(t, [18, 20, 33]) == [20, 33]


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(n=0), r"`n` should be an int >= 1. Received 0"),
    (dict(n=2.5), r"`n` should be an int >= 1"),
    (dict(n=True), r"`n` should be an int"),
    (dict(n=5, next_at=-1), r"`next_at` should be an int >= 0"),
])
def test_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EveryN(**kwargs)
