"""The claims verdicts are computed from result files: each rule gives the verdict it promises."""
import pytest

from sfaloc.report import _incremental_claims, is_clear, paired_comparison, seeds_check, timing_claim

CHANCE = 7.0


def summary(fp: dict, concat_diff: float = -1.0, concat_clear: str = "yes", n_diff: float = -5.0,
            n_clear: str = "yes", hier: dict | None = None) -> dict:
    """A results-06 summary with Fourier-position errors ``fp`` ({n: metres})."""
    ns = sorted(fp)
    first, last = ns[0], ns[-1]
    means = {"fourier-position": {str(n): v for n, v in fp.items()}}
    if hier:
        means["hierarchical-position"] = {str(n): v for n, v in hier.items()}
    return {"ns": ns, "chance_m": CHANCE, "mean_error_m": means, "comparisons": [
        {"a": f"fourier-position n={last}", "b": f"fourier-position n={first}", "diff_m": n_diff,
         "clear": n_clear, "spread_m": 0.5},
        {"a": "fourier-position", "b": "fourier-concatenated", "diff_m": concat_diff, "clear": concat_clear,
         "mean_a_m": fp[last], "mean_b_m": fp[last] - concat_diff, "n": last, "spread_m": 0.3}]}


def verdicts(s: dict) -> dict:
    return {c: v for c, v, _ in _incremental_claims(s)}


def test_all_supported_when_errors_fall_and_reordering_wins():
    v = verdicts(summary({1: 6.0, 5: 1.0}, hier={1: 5.0, 5: 2.0}))
    assert v == {"C1": "supported", "C2": "supported", "C3": "supported", "C4": "supported"}


def test_c3_partly_or_not_supported():
    assert verdicts(summary({1: 6.0, 5: 1.0}, concat_diff=+0.2, concat_clear="no"))["C3"] == "partly supported"
    assert verdicts(summary({1: 6.0, 5: 5.0}, n_diff=-0.1, n_clear="no", concat_diff=0.5,
                            concat_clear="no"))["C3"] == "not supported"


def test_c1_needs_half_chance_and_c4_untestable_without_hierarchy():
    v = verdicts(summary({1: 6.0, 5: 0.6 * CHANCE}))
    assert v["C1"] == "not supported"
    assert v["C4"] == "not testable here"


def test_no_results_is_not_testable():
    assert set(verdicts({"ns": []}).values()) == {"not testable here"}
    assert timing_claim(None)[1] == "not testable here"


def test_timing_claim_needs_both_ratios_above_ten():
    t = {"exec_ratio": 80.0, "train_ratio": 90.0, "fourier_per_frame_ms": 0.2,
         "fourier_agreement": {"median_diff_m": 0.2, "mean_error_robot_m": 0.84, "mean_error_experiment_m": 0.85}}
    cid, verdict, evidence = timing_claim(t)
    assert (cid, verdict) == ("C5", "supported")
    assert "0.84 m vs 0.85 m" in evidence
    assert timing_claim(dict(t, train_ratio=5.0))[1] == "not supported"


def test_seed_worlds_downgrade_c3_only_when_a_world_disagrees():
    def seeds(better_in, worlds=3):
        return {"ns": [1, 9], "comparisons": [
            {"n": 9, "a": "fourier-position", "b": "fourier-concatenated", "a_better_in": better_in,
             "worlds": worlds, "diff_m": -0.5, "clear": "yes" if better_in == worlds else "no"}]}

    v, ev = seeds_check("supported", "06 evidence", seeds(3))
    assert v == "supported" and "in 3 at n=9" in ev and "beyond the spread" in ev
    assert seeds_check("supported", "e", seeds(2))[0] == "partly supported"
    assert seeds_check("not supported", "e", seeds(3))[0] == "not supported"
    assert seeds_check("supported", "e", {"ns": [1], "comparisons": []}) == ("supported", "e")


def test_clear_needs_one_sign_three_repeats_and_two_standard_errors():
    assert is_clear([-1.0, -1.1, -0.9])
    assert not is_clear([-1.0, -1.1])  # two repeats are too few
    assert not is_clear([-1.0, 0.1, -0.9])  # one repeat disagrees
    assert not is_clear([-0.1, -5.0, -0.1])  # one sign, but the mean is within 2 standard errors
    row = paired_comparison("a", "b", [1.0, 1.0, 1.0], [2.0, 2.1, 1.9], 9)
    assert row["diff_m"] == pytest.approx(-1.0) and row["clear"] == "yes" and row["n"] == 9
