"""The protocol's one room (sfaloc.localization.analysis): independent, balanced splits; intervals
with known answers; the three words of a comparison, and nothing weaker read as a difference."""
import math

import numpy as np
import pytest
from scipy import stats

from sfaloc.localization.analysis import (NOT_DISTINGUISHABLE, Protocol, better_side, describe, incremental_splits,
                                          is_equivalent, paired_comparison, summarise, t_interval, trend)


@pytest.mark.parametrize("n_rec", [4, 10, 24])
def test_one_order_per_condition_tests_every_condition_once_at_every_n(n_rec):
    splits = incremental_splits(n_rec)
    for n in range(1, n_rec):
        at_n = [s for s in splits if s["n"] == n]
        assert sorted(s["test"] for s in at_n) == list(range(n_rec))  # balanced: each condition once
        assert len({s["train"] for s in at_n}) == n_rec  # distinct splits
    last = [s for s in splits if s["n"] == n_rec - 1]
    for s in last:  # leave-one-condition-out
        assert sorted(s["train"] + (s["test"],)) == list(range(n_rec))


def test_repeat_zero_is_the_papers_order_and_orders_are_nested():
    splits = incremental_splits(10)
    for s in (s for s in splits if s["repeat"] == 0):
        assert s["train"] == tuple(range(s["n"])) and s["test"] == s["n"]  # train 1..n, test n+1
    for rep in range(10):
        mine = sorted((s for s in splits if s["repeat"] == rep), key=lambda s: s["n"])
        for a, b in zip(mine, mine[1:]):  # each order adds the condition it was just tested on
            assert b["train"] == a["train"] + (a["test"],)
    for s in splits:
        assert s["test"] not in s["train"] and len(s["train"]) == s["n"]


def test_fewer_orders_start_evenly_and_still_test_distinct_conditions():
    splits = incremental_splits(8, n_repeats=4)
    assert {s["repeat"]: s["train"][0] for s in splits if s["n"] == 1} == {0: 0, 1: 2, 2: 4, 3: 6}
    last = [s for s in splits if s["repeat"] == 3 and s["n"] == 7][0]
    assert last["train"] == (6, 7, 0, 1, 2, 3, 4) and last["test"] == 5
    for n in range(1, 8):
        assert len({s["test"] for s in splits if s["n"] == n}) == 4
    assert max(s["n"] for s in incremental_splits(8, 2, max_n=3)) == 3


@pytest.mark.parametrize("args, match", [((1,), "at least 2 recordings"), ((3, 4), "test a condition twice"),
                                         ((5, 0), "n_repeats must be an integer >= 1"),
                                         ((5, 2.5), "n_repeats must be an integer")])
def test_splits_refuse_what_the_protocol_cannot_do(args, match):
    with pytest.raises(ValueError, match=match):
        incremental_splits(*args)


def test_t_interval_known_answer():
    d = [1.0, 2.0, 3.0, 4.0]
    mean, low, high = t_interval(d)
    half = stats.t.ppf(0.975, 3) * np.std(d, ddof=1) / 2  # 3.182 * 1.291 / 2
    assert mean == 2.5 and low == pytest.approx(2.5 - half) and high == pytest.approx(2.5 + half)
    assert half == pytest.approx(2.054, abs=1e-3)
    assert math.isnan(t_interval([1.0])[1])
    with pytest.raises(ValueError, match="no values"):
        t_interval([])


def test_the_three_words():
    better = paired_comparison("reordered", "concatenated", [1.0, 1.2, 0.9, 1.1], [2.0, 2.1, 1.9, 2.0], 9)
    assert better["better"] == "reordered" and better_side(better) == "a" and better["ci_high_m"] < 0
    worse = paired_comparison("reordered", "concatenated", [3.0, 3.1, 2.9], [2.0, 2.1, 1.9], 9)
    assert worse["better"] == "concatenated" and better_side(worse) == "b"
    same = paired_comparison("codebook", "map", [0.50, 0.52, 0.49, 0.51], [0.51, 0.50, 0.50, 0.52], 9, margin_m=0.1)
    assert same["better"] == "equivalent within +-0.1 m" and is_equivalent(same) and better_side(same) is None
    # the case: a mean difference of -0.006 m whose splits spread by 0.043 m does not make the two
    # equivalent within a few centimetres; it is not distinguishable
    rng = np.random.default_rng(0)
    d = rng.normal(0, 1, 10)
    d = -0.006 + 0.043 * (d - d.mean()) / d.std()
    wide = paired_comparison("codebook", "map", 0.07 + d, np.full(10, 0.07), 9, margin_m=0.02)
    assert wide["better"] == NOT_DISTINGUISHABLE and not is_equivalent(wide)
    assert wide["diff_m"] == pytest.approx(-0.006)
    one = paired_comparison("a", "b", [1.0], [2.0], 9)  # one split: no interval, no word but this
    assert one["better"] == NOT_DISTINGUISHABLE and one["splits"] == 1
    assert list(better) == ["a", "b", "n", "splits", "mean_a_m", "mean_b_m", "diff_m", "ci_low_m", "ci_high_m",
                            "margin_m", "better"]
    assert "over 4 splits: reordered better" in describe(better)
    with pytest.raises(ValueError, match="one of each per split"):
        paired_comparison("a", "b", [1.0, 2.0], [1.0], 9)


def test_protocol_reads_the_margin_the_profile_declares():
    assert Protocol.of_profile("paper").margin_m == 0.10
    with pytest.raises(ValueError, match="positive number of metres"):
        Protocol(margin_m=-1.0)
    row = Protocol(margin_m=0.5).compare("a", "b", [1.0, 1.1, 1.2], [1.0, 1.2, 1.1], 3)
    assert row["margin_m"] == 0.5 and row["better"] == "equivalent within +-0.5 m"


class _Run:
    def __init__(self, mean, test):
        self.mean, self.test = mean, test


def test_summaries_and_comparisons_pair_on_the_splits_both_ran():
    results = {("a", r, 3): _Run(1.0 + 0.1 * r, r) for r in range(4)}
    results.update({("b", r, 3): _Run(2.0 + 0.1 * r, r) for r in range(2)})  # b ran on two splits only
    sm = summarise(results, "a", 3)
    assert sm["splits"] == 4 and sm["test_conditions"] == 4 and sm["mean_m"] == pytest.approx(1.15)
    assert summarise(results, "a", 5) is None
    row = Protocol().compare_results(results, "a", "b", 3)
    assert row["splits"] == 2 and row["diff_m"] == pytest.approx(-1.0)
    assert Protocol().compare_results(results, "a", "c", 3) is None


def test_trend_is_a_slope_per_split_with_its_interval():
    falling = {1: {0: 5.0, 1: 5.5, 2: 4.5}, 5: {0: 3.0, 1: 3.2, 2: 2.9}, 9: {0: 1.0, 1: 1.1, 2: 0.8}}
    t = trend(falling)
    assert t["slope_m"] == pytest.approx(np.mean([-0.5, -0.55, -0.4625]))
    assert t["ci_high_m"] < 0 and t["splits"] == 3 and t["ns"] == [1, 5, 9]
    flat = {1: {0: 1.0, 1: 2.0, 2: 1.5}, 9: {0: 2.0, 1: 1.0, 2: 1.5}}
    assert trend(flat)["ci_low_m"] < 0 < trend(flat)["ci_high_m"]
    assert trend({1: {0: 1.0}}) is None
