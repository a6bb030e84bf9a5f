"""The suite's scheduling plugin (tests/schedule.py): longest units first, dealt across workers."""

from __future__ import annotations

from schedule import DEFAULT_S, order


def test_longest_units_first_dealt_round_robin_and_units_kept_whole():
    ids = ["a", "b", "c", "d", "e", "f"]
    units = ["a", "m", "c", "m", "e", "f"]  # b and d share a module fixture
    dur = {"a": 1.0, "b": 5.0, "c": 30.0, "d": 4.0, "e": 20.0}  # f: DEFAULT_S
    got = [ids[i] for i in order(ids, units, dur, 2)]
    # ranked: c (30), e (20), m = b + d (9), a (1), f (0.5); worker 0 gets c, m, f; worker 1 e, a
    assert got == ["c", "b", "d", "f", "e", "a"]
    assert DEFAULT_S < 1.0
    assert order(ids, units, dur, 1) == list(range(6))  # no xdist: file order
    assert sorted(order(ids, ids, {}, 3)) == list(range(6))  # a permutation whatever the file holds
