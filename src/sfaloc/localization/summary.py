"""The incremental experiment's summary: one type for what notebook 06 writes to
``results-06-incremental.json`` and what the claims report (:mod:`sfaloc.artefact.report`) and
the overview read from it, so that writer and readers cannot drift apart.

Errors are in metres. A method's mean (and median) error at ``n`` training conditions is the
mean over the splits (condition orders, :func:`sfaloc.localization.analysis.incremental_splits`)
of the per-run mean error on the unseen condition ``n + 1``; ``per_split_m`` keeps each split's,
from which the claims compute their intervals (:mod:`sfaloc.localization.analysis`).
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field


@dataclass(frozen=True)
class IncrementalSummary:
    """What the incremental experiment found.

    Attributes:
        ns: the numbers of training conditions, ascending (the paper: 1..9).
        chance_m: the chance level (mean distance of the test positions to the training centroid).
        mean_error_m: ``{method: {str(n): mean error}}``; a method not run at some n has no entry.
        comparisons: paired comparisons (:func:`sfaloc.localization.analysis.paired_comparison` rows:
            ``a``, ``b``, ``n``, ``splits``, ``mean_a_m``, ``mean_b_m``, ``diff_m``, ``ci_low_m``,
            ``ci_high_m``, ``margin_m``, ``better``).
        per_split_m: ``{method: {str(n): {str(repeat): mean error}}}``, each split's mean error.
        tests: ``{str(n): {str(repeat): test recording}}``, which condition each split tested.
        median_error_m: as ``mean_error_m``, of the per-run median errors.
        interleaved: the test between the training poses at the largest n (rows of method, n,
            same_poses_mean_m, interleaved_mean_m, repeats).
        dataset, dataset_checksum, profile, seed, n_repeats, params, n_test_images: provenance.
    """

    ns: list
    chance_m: float
    mean_error_m: dict
    comparisons: list
    median_error_m: dict = field(default_factory=dict)
    per_split_m: dict = field(default_factory=dict)
    tests: dict = field(default_factory=dict)
    interleaved: list = field(default_factory=list)
    dataset: str = ""
    dataset_checksum: str = ""
    profile: str = ""
    seed: int = 0
    n_repeats: int = 0
    params: dict = field(default_factory=dict)
    n_test_images: int = 0

    def __post_init__(self):
        if not isinstance(self.ns, list) or not all(isinstance(n, int) and not isinstance(n, bool) for n in self.ns) \
                or self.ns != sorted(set(self.ns)):
            raise ValueError(f"ns must be an ascending list of distinct integers, got {self.ns!r}")
        if isinstance(self.chance_m, bool) or not isinstance(self.chance_m, (int, float)) \
                or not math.isfinite(self.chance_m):
            raise ValueError(f"chance_m must be a finite number, got {self.chance_m!r}")
        for name in ("mean_error_m", "median_error_m", "per_split_m"):
            table = getattr(self, name)
            if not isinstance(table, dict) or not all(isinstance(v, dict) for v in table.values()):
                raise ValueError(f"{name} must map each method to {{str(n): error}}, got {table!r}")
        if not isinstance(self.comparisons, list) or not all(isinstance(c, dict) for c in self.comparisons):
            raise ValueError("comparisons must be a list of comparison rows")
        missing = [c for c in self.comparisons if not {"a", "b", "better", "ci_low_m", "ci_high_m"} <= set(c)]
        if missing:
            raise ValueError("a comparison row has no 'a', 'b', 'better' or interval (ci_low_m, ci_high_m) column "
                             f"(written by an older version of the notebook): {missing[0]!r}")

    def mean(self, method: str, n: int) -> float | None:
        """``method``'s mean error at ``n`` training conditions, or None if it was not run there."""
        return self.mean_error_m.get(method, {}).get(str(n))

    def split_values(self, method: str, n: int) -> dict[int, float]:
        """``{repeat: mean error}`` of ``method`` at ``n`` (empty if it was not run there)."""
        return {int(r): float(v) for r, v in self.per_split_m.get(method, {}).get(str(n), {}).items()}

    def comparison(self, a: str, b: str) -> dict | None:
        """The comparison row of ``a`` against ``b``, or None."""
        return next((c for c in self.comparisons if c["a"] == a and c["b"] == b), None)

    def to_dict(self) -> dict:
        """The JSON object of ``results-06-incremental.json``."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "IncrementalSummary":
        """Read a summary; ValueError saying which field is missing, unknown or malformed."""
        if not isinstance(data, dict):
            raise ValueError(f"expected a JSON object, got {type(data).__name__}")
        names = {f.name for f in dataclasses.fields(cls)}
        required = {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING
                    and f.default_factory is dataclasses.MISSING}
        missing, unknown = sorted(required - set(data)), sorted(set(data) - names)
        if missing:
            raise ValueError(f"has no {', '.join(repr(m) for m in missing)}")
        if unknown:
            raise ValueError(f"has unknown field(s) {', '.join(unknown)}")
        return cls(**data)
