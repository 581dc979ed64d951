"""Fill the README's results section from the paper profile's generated files.

    .venv/bin/python tools/update_readme.py        (make readme, after make reproduce)

Replaces the text between ``<!-- results:start -->`` and ``<!-- results:end -->`` with the
generated tables (error per n, comparisons, timing ratios, claims) and copies the key figures
to ``docs/`` so that the README shows them in a fresh clone. Nothing in the section is typed.
"""
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "figures"
DOCS = ROOT / "docs"
START, END = "<!-- results:start -->", "<!-- results:end -->"
TABLES = [
    ("table-06-error-per-n.md", "Mean localization error on the unseen condition (m), by number of training conditions n; std over condition orders"),
    ("table-06-comparisons.md", "Paired differences at the largest n over condition orders (clear: the same sign in every order and more than twice its standard error)"),
    ("table-07-timing-ratios.md", "Computation time, hierarchical vs Fourier model"),
    ("table-08-error-over-seeds.md", "The same experiment in other seeded worlds (notebook 08; smaller datasets, see there): mean, min and max over the worlds (m)"),
    ("table-08-differences-largest-n.md", "Differences between methods at the largest n across the seeded worlds (a_minus_b_m < 0: a better; separated: the ranges over the worlds do not overlap)"),
]
FIGURES = ["fig-06-error-vs-conditions.png", "fig-06-predicted-vs-true.png", "fig-01-dataset-overview.png"]


def main() -> int:
    missing = [n for n, _ in TABLES if not (FIG / n).exists()] + [f for f in FIGURES if not (FIG / f).exists()]
    if missing or not (FIG / "claims.md").exists():
        print(f"error: run `make reproduce` first; missing in figures/: {', '.join(missing) or 'claims.md'}", file=sys.stderr)
        return 2
    DOCS.mkdir(exist_ok=True)
    parts = [START, ""]
    for f in FIGURES:
        shutil.copyfile(FIG / f, DOCS / f)
    parts += [f"![error vs conditions](docs/{FIGURES[0]})", ""]
    for name, caption in TABLES:
        parts += [f"**{caption}** (`figures/{name}`)", "", (FIG / name).read_text().strip(), ""]
    claims = (FIG / "claims.md").read_text().strip().splitlines()
    parts += ["**The paper's claims and our verdicts** (`figures/claims.md`)", ""] + claims[2:] + [""]
    parts += [f"![predicted vs true](docs/{FIGURES[1]})", "", END]
    readme = (ROOT / "README.md").read_text()
    if START not in readme or END not in readme:
        print("error: README.md lacks the results markers", file=sys.stderr)
        return 2
    head, rest = readme.split(START, 1)
    _, tail = rest.split(END, 1)
    (ROOT / "README.md").write_text(head + "\n".join(parts) + tail)
    print("README.md results section updated from figures/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
