"""The evaluation protocol in one place: which splits are run, how a method's result is summed up
over them, and which words a comparison of two methods may use.

**Splits** (:func:`incremental_splits`). The paper trains on conditions 1..n and tests on condition
n + 1, in one order. We run the same protocol in ``R`` orders, each the natural order started at
another condition and wrapped around (a *rotation*). With as many rotations as conditions (the
default) every condition is the test condition exactly once at every n, and at the largest n the
splits are leave-one-condition-out: the splits at one n are distinct, and their test conditions
are balanced. With fewer rotations their starts are spread evenly, so the test conditions at one
n are still distinct. (Random permutations, which the project used before, repeat test conditions:
at n = 9 of 10 conditions they tested only 6 distinct ones.)

**Paired differences** (:func:`paired_comparison`). Two methods run on the same splits give one
difference of mean errors per split, ``d_i = mean_a_i - mean_b_i`` (negative: ``a`` errs less).
Their mean gets a two-sided Student-t confidence interval over the ``k`` distinct splits
(:data:`CONFIDENCE`, ``k - 1`` degrees of freedom). The words of a comparison follow from the
interval only:

- ``"<a>"`` or ``"<b>"`` (the ``better`` column names the better method) when the interval
  excludes zero;
- ``"equivalent within +-<m> m"`` when it lies inside ``(-m, m)``, with the margin ``m`` declared
  in the profile before the run (``analysis: equivalence_margin_m``, :class:`Protocol`);
- :data:`NOT_DISTINGUISHABLE` otherwise (the data allow either to be the better one by more
  than the margin).

The t interval treats the per-split differences as independent draws; splits share training
conditions, so the interval is if anything too narrow, which is why no weaker word than these
three is used.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: Two-sided confidence of every interval the artefact reports.
CONFIDENCE = 0.95
#: The ``better`` of a comparison whose interval neither excludes zero nor lies inside the margin.
NOT_DISTINGUISHABLE = "not distinguishable"
#: The prefix of the ``better`` of a comparison whose interval lies inside the margin.
EQUIVALENT = "equivalent within"
#: The margin when a profile declares none, metres: half the spacing of the paper's poses
#: (279 poses on a ~50 m loop, ~0.18 m apart), a difference a robot on the route would not notice.
DEFAULT_MARGIN_M = 0.10


def incremental_splits(n_recordings: int, n_repeats: int | None = None, max_n: int = 0) -> list[dict]:
    """The paper's splits in ``n_repeats`` rotated orders: train on the first n, test on the next.

    Repeat ``r`` uses the natural order of the recordings started at recording
    ``round(r * n_recordings / n_repeats)`` and wrapped around (repeat 0: the paper's order,
    condition 1, 2, ...). ``n_repeats=None`` means one repeat per recording: then every recording
    is the test condition exactly once at every n, and the splits at the largest n are
    leave-one-condition-out. ``max_n``: the largest n (0: all recordings but one).

    Returns a list of ``{"repeat", "n", "train": tuple, "test": int}`` dicts; at each n the test
    recordings of the repeats are distinct.
    """
    if n_recordings < 2:
        raise ValueError(f"the protocol needs at least 2 recordings (train on 1, test on 1), got {n_recordings}")
    n_repeats = n_recordings if n_repeats is None else n_repeats
    if isinstance(n_repeats, bool) or not isinstance(n_repeats, (int, np.integer)) or n_repeats < 1:
        raise ValueError(f"n_repeats must be an integer >= 1, got {n_repeats!r}")
    if n_repeats > n_recordings:
        raise ValueError(f"{n_repeats} orders of {n_recordings} recordings would test a condition twice at the "
                         f"same n; choose n_repeats <= {n_recordings} (= {n_recordings}: leave-one-condition-out)")
    last = n_recordings - 1 if max_n <= 0 else min(max_n, n_recordings - 1)
    splits = []
    for rep in range(int(n_repeats)):
        order = np.roll(np.arange(n_recordings), -int(round(rep * n_recordings / n_repeats)))
        for n in range(1, last + 1):
            splits.append({"repeat": rep, "n": n, "train": tuple(int(i) for i in order[:n]), "test": int(order[n])})
    return splits


def t_interval(d, confidence: float = CONFIDENCE) -> tuple[float, float, float]:
    """``(mean, low, high)`` of the values ``d`` (one per split) with a two-sided Student-t interval
    of ``confidence`` for their mean; ``low`` and ``high`` are NaN with fewer than two values."""
    from scipy.stats import t

    d = np.asarray(d, dtype=float).ravel()
    if d.size == 0:
        raise ValueError("no values: a comparison needs at least one split run by both methods")
    mean = float(d.mean())
    if d.size < 2:
        return mean, math.nan, math.nan
    half = float(t.ppf(0.5 + confidence / 2, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size))
    return mean, mean - half, mean + half


def verdict(a: str, b: str, low: float, high: float, margin_m: float) -> str:
    """The word for the interval ``[low, high]`` of the differences ``a - b`` (metres): the name of
    the better method when the interval excludes zero, ``"equivalent within +-m m"`` when it lies
    inside ``(-margin_m, margin_m)``, else :data:`NOT_DISTINGUISHABLE` (also for a NaN interval)."""
    if math.isnan(low) or math.isnan(high):
        return NOT_DISTINGUISHABLE
    if high < 0:
        return a
    if low > 0:
        return b
    if -margin_m < low and high < margin_m:
        return equivalence_word(margin_m)
    return NOT_DISTINGUISHABLE


def equivalence_word(margin_m: float) -> str:
    """``"equivalent within +-0.1 m"`` for a margin of 0.1 m."""
    return f"{EQUIVALENT} +-{margin_m:g} m"


def paired_comparison(a: str, b: str, va, vb, n: int, margin_m: float = DEFAULT_MARGIN_M,
                      confidence: float = CONFIDENCE) -> dict:
    """Compare the mean errors ``va`` of ``a`` and ``vb`` of ``b`` (metres, one per split, paired).

    Returns the row the notebooks tabulate and the claims read: ``a``, ``b``, ``n``, ``splits``
    (how many), ``mean_a_m``, ``mean_b_m``, ``diff_m`` (mean of ``a - b``, negative: ``a``
    better), ``ci_low_m`` and ``ci_high_m`` (its interval, :func:`t_interval`), ``margin_m`` and
    ``better`` (:func:`verdict`).
    """
    va, vb = np.asarray(va, dtype=float).ravel(), np.asarray(vb, dtype=float).ravel()
    if va.shape != vb.shape:
        raise ValueError(f"paired values need one of each per split: {va.size} of {a!r}, {vb.size} of {b!r}")
    mean, low, high = t_interval(va - vb, confidence)
    return {"a": a, "b": b, "n": int(n), "splits": int(va.size), "mean_a_m": float(va.mean()),
            "mean_b_m": float(vb.mean()), "diff_m": mean, "ci_low_m": low, "ci_high_m": high,
            "margin_m": float(margin_m), "better": verdict(a, b, low, high, margin_m)}


def better_side(row: dict) -> str | None:
    """``"a"`` or ``"b"``: the side of a :func:`paired_comparison` row whose interval says it is
    better, or ``None`` (equivalent or not distinguishable)."""
    return "a" if row["better"] == row["a"] else "b" if row["better"] == row["b"] else None


def is_equivalent(row: dict) -> bool:
    """Whether a :func:`paired_comparison` row's interval lies inside its margin."""
    return str(row["better"]).startswith(EQUIVALENT)


def describe(row: dict) -> str:
    """A comparison in words, for evidence texts: ``"difference -0.52 m [95 % CI -0.70 to -0.34] over
    10 splits: a better"``."""
    side = better_side(row)
    word = f"{row[side]} better" if side else row["better"]
    ci = ("no interval" if math.isnan(row["ci_low_m"])
          else f"{100 * CONFIDENCE:.0f} % CI {row['ci_low_m']:+.2f} to {row['ci_high_m']:+.2f}")
    return f"difference {row['diff_m']:+.2f} m [{ci}] over {row['splits']} splits: {word}"


def split_means(results: dict, method: str, n: int, stat: str = "mean") -> dict[int, float]:
    """``{repeat: error}`` of ``method`` at ``n`` training conditions, from the
    ``{(method, repeat, n): RunResult}`` of :func:`sfaloc.localization.experiment.run_incremental`;
    ``stat``: which of the run's errors (``"mean"``, ``"median"``, ``"p95"``)."""
    return {rep: float(getattr(res, stat)) for (m, rep, nn), res in sorted(results.items(), key=lambda kv: kv[0][1])
            if m == method and nn == n}


def per_split(results: dict, methods, stat: str = "mean") -> dict:
    """``{method: {str(n): {str(repeat): error}}}`` for every n a method was run at (the
    ``per_split_m`` of :class:`sfaloc.localization.summary.IncrementalSummary`)."""
    ns = sorted({n for (_, _, n) in results})
    return {m: {str(n): {str(r): v for r, v in split_means(results, m, n, stat).items()}
                for n in ns if split_means(results, m, n, stat)} for m in methods}


def split_tests(results: dict, method: str) -> dict:
    """``{str(n): {str(repeat): test recording}}``: which condition each split of ``method`` tested."""
    out: dict = {}
    for (m, rep, n), res in sorted(results.items(), key=lambda kv: (kv[0][2], kv[0][1])):
        if m == method:
            out.setdefault(str(n), {})[str(rep)] = int(res.test)
    return out


def summarise(results: dict, method: str, n: int, confidence: float = CONFIDENCE) -> dict | None:
    """``method``'s mean error at ``n`` over its splits: ``{"mean_m", "ci_low_m", "ci_high_m",
    "std_m", "splits", "test_conditions"}``, or ``None`` if it was not run at ``n``."""
    per = split_means(results, method, n)
    if not per:
        return None
    v = np.array(list(per.values()))
    mean, low, high = t_interval(v, confidence)
    tests = sorted({res.test for (m, _, nn), res in results.items() if m == method and nn == n})
    return {"mean_m": mean, "ci_low_m": low, "ci_high_m": high, "std_m": float(v.std()), "splits": int(v.size),
            "test_conditions": len(tests)}


@dataclass(frozen=True)
class Protocol:
    """How a profile's comparisons are worded: the confidence of the intervals and the margin
    within which two methods are called equivalent, declared before the run (``analysis:``
    section of ``params/<profile>.yaml``; :data:`DEFAULT_MARGIN_M` when absent)."""

    margin_m: float = DEFAULT_MARGIN_M
    confidence: float = CONFIDENCE

    def __post_init__(self):
        if isinstance(self.margin_m, bool) or not isinstance(self.margin_m, (int, float)) \
                or not math.isfinite(self.margin_m) or self.margin_m <= 0:
            raise ValueError(f"analysis: equivalence_margin_m must be a positive number of metres, got {self.margin_m!r}")
        if isinstance(self.confidence, bool) or not isinstance(self.confidence, float) or not 0 < self.confidence < 1:
            raise ValueError(f"the confidence must be a number between 0 and 1, got {self.confidence!r}")

    @classmethod
    def of_profile(cls, profile: str) -> "Protocol":
        """The protocol ``params/<profile>.yaml`` declares."""
        from sfaloc.profiles import analysis_section

        return cls(margin_m=analysis_section(profile).get("equivalence_margin_m", DEFAULT_MARGIN_M))

    def compare(self, a: str, b: str, va, vb, n: int) -> dict:
        """:func:`paired_comparison` with this protocol's margin and confidence."""
        return paired_comparison(a, b, va, vb, n, margin_m=self.margin_m, confidence=self.confidence)

    def compare_results(self, results: dict, a: str, b: str, n: int, n_b: int | None = None,
                        label_a: str | None = None, label_b: str | None = None) -> dict | None:
        """Compare ``a`` at ``n`` with ``b`` at ``n_b`` (default ``n``) on the repeats both ran
        (``results`` as :func:`split_means` reads them); ``None`` when they share none."""
        ea, eb = split_means(results, a, n), split_means(results, b, n if n_b is None else n_b)
        reps = sorted(set(ea) & set(eb))
        if not reps:
            return None
        return self.compare(label_a or a, label_b or b, [ea[r] for r in reps], [eb[r] for r in reps], n)


def trend(per_split: dict, confidence: float = CONFIDENCE) -> dict | None:
    """How a method's error changes with the number of training conditions, over the splits.

    ``per_split``: ``{n: {repeat: mean error}}`` (metres). For every repeat run at every n, the
    least-squares slope of its error against n (metres per added condition); returns ``{"slope_m",
    "ci_low_m", "ci_high_m", "splits", "ns"}`` (:func:`t_interval` over the repeats: a falling error
    has an interval below zero), or ``None`` with fewer than two n or no repeat run at all of them.
    """
    ns = sorted(int(n) for n in per_split)
    if len(ns) < 2:
        return None
    reps = sorted(set.intersection(*(set(per_split[n]) for n in ns)))
    if not reps:
        return None
    x = np.array(ns, dtype=float)
    slopes = [float(np.polyfit(x, [per_split[n][r] for n in ns], 1)[0]) for r in reps]
    mean, low, high = t_interval(slopes, confidence)
    return {"slope_m": mean, "ci_low_m": low, "ci_high_m": high, "splits": len(reps), "ns": ns}
