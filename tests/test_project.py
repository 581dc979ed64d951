"""Project hygiene a reviewer relies on: clean notebooks, profiles that match the notebooks'
defaults, pins that agree, and a Makefile plan that covers every notebook."""
import json
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import papermill
import pytest
import yaml

from sfaloc.paths import NOTEBOOKS, PARAMS, ROOT

NOTEBOOK_FILES = sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))


def test_there_are_notebooks():
    assert NOTEBOOK_FILES, "no numbered notebooks found"


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_notebook_committed_clean_with_one_parameters_cell(nb):
    data = nbformat.read(nb, as_version=4)
    for cell in data.cells:
        if cell.cell_type == "code":
            assert not cell.outputs and cell.execution_count is None, f"{nb.name} has outputs: run `make` once so that nbstripout, the git filter, strips them"
        assert "papermill" not in cell.metadata
    tagged = [c for c in data.cells if "parameters" in c.metadata.get("tags", [])]
    assert len(tagged) == 1, f"{nb.name}: exactly one cell must be tagged 'parameters'"
    assert data.metadata["kernelspec"]["name"] == "python3"
    # Every parameter is documented `name: type = default  # help`.
    lines = [l for l in tagged[0].source.splitlines() if l.strip() and not l.lstrip().startswith("#")]
    for line in lines:
        assert re.match(r"^\w+: \w+ = .+  # .+$", line), f"{nb.name}: parameter line without type/help: {line!r}"
    # papermill must parse every line (an '=' inside the help comment defeats its parser).
    assert len(papermill.inspect_notebook(str(nb))) == len(lines), f"{nb.name}: papermill cannot parse a parameter line"


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_quick_profile_equals_notebook_defaults(nb):
    """A reader opening a notebook and `make quick` must run the same thing."""
    from sfaloc.artefact.runbook import notebook_parameters

    declared = papermill.inspect_notebook(str(nb))
    defaults = {k: eval(v["default"]) for k, v in declared.items()}
    wanted = notebook_parameters(nb, "quick")
    for k, v in wanted.items():
        if nb.stem == "00-overview" and k == "profile" and defaults[k] == "":
            continue  # the overview shows whichever results exist (sfaloc.paths.results_profile): quick until make reproduce
        assert defaults[k] == v, f"{nb.name}: default {k}={defaults[k]!r} but params/quick.yaml says {v!r}"


@pytest.mark.parametrize("profile", ["quick", "paper"])
def test_profile_sections_are_declared(profile):
    from sfaloc.artefact.runbook import notebook_parameters

    data = yaml.safe_load((PARAMS / f"{profile}.yaml").read_text())
    stems = {p.stem for p in NOTEBOOK_FILES}
    assert set(data) - {"dataset", "datasets", "analysis", "model"} <= stems, "a section names no notebook"
    for nb in NOTEBOOK_FILES:
        notebook_parameters(nb, profile)  # raises on an undeclared key


def test_environment_yml_matches_lock():
    lock = {l.strip() for l in (ROOT / "requirements.lock").read_text().splitlines() if l.strip() and not l.startswith("#")}
    env = {l.strip()[2:] for l in (ROOT / "environment.yml").read_text().splitlines() if l.strip().startswith("- ") and "==" in l}
    assert lock == env
    assert "python=3.11" in (ROOT / "environment.yml").read_text()


def test_ci_runs_make_test():
    assert "make test" in (ROOT / ".ci" / "run").read_text()


def test_reproduce_plan_covers_every_notebook():
    plan = subprocess.run(["make", "-n", "-W", "params/paper.yaml", "reproduce"], cwd=ROOT, capture_output=True, text=True)
    assert plan.returncode == 0, plan.stderr
    for nb in NOTEBOOK_FILES:
        assert f"notebooks/{nb.name}" in plan.stdout, f"make reproduce does not run {nb.name}"


def _chain_notebooks(*targets: str) -> list[str]:
    """The notebooks a dry run of ``make targets`` on the paper profile would run, in make's order."""
    plan = subprocess.run(["make", "-n", "-W", "params/paper.yaml", *targets], cwd=ROOT, capture_output=True, text=True)
    assert plan.returncode == 0, plan.stderr
    return re.findall(r"sfaloc\.artefact\.runbook notebooks/(\d\d)-", plan.stdout)


def test_the_chain_starts_the_longest_notebooks_first_and_runs_06s_readers_after_it():
    """Two notebooks run at a time: the long ones first (09 the year, then 06), so that the last
    to finish are short; 10 and 11 read 06's networks from the cache, so neither runs beside it
    (each would wait there for the entries 06 computes, holding a slot) and asking for either one runs 06 first."""
    order = _chain_notebooks("reproduce")
    assert order[:2] == ["09", "06"] and order[-1] == "00", order
    # 07 times the models: after every other notebook, so that none runs beside it
    assert order[-2] == "07", order
    timing = _chain_notebooks("build/paper/" + next(nb.name for nb in NOTEBOOK_FILES if nb.name.startswith("07")))
    assert sorted(timing) == sorted(o for o in order if o != "00") and timing[-1] == "07", timing
    assert sorted(order) == sorted(nb.name[:2] for nb in NOTEBOOK_FILES)
    for reader in ("10", "11"):
        alone = _chain_notebooks("build/paper/" + next(nb.name for nb in NOTEBOOK_FILES if nb.name.startswith(reader)))
        assert alone[-1] == reader and "06" in alone, (reader, alone)


def _named_outputs(text: str) -> set[str]:
    return set(re.findall(r"\b((?:fig|table|results)-\d\d-[a-z0-9-]+)", text))


def test_every_output_named_in_readme_and_overview_is_written_by_a_notebook():
    sources = {nb.stem: "\n".join(c.source for c in nbformat.read(nb, as_version=4).cells) for nb in NOTEBOOK_FILES}
    def saved(text):  # (name, its notebook number) of each save_* call: the first output name after it
        out = []
        for m in re.finditer(r"\bsave_(?:figure|table|json)\(", text):
            hit = re.search(r"\"((?:fig|table|results)-(\d\d)-[a-z0-9-]+)\"", text[m.end():])
            if hit:
                out.append(hit.groups())
        return out

    written = {name for text in sources.values() for name, _ in saved(text)}
    named = _named_outputs((ROOT / "README.md").read_text()) | _named_outputs(sources["00-overview"])
    named |= _named_outputs((ROOT / "tools" / "update_readme.py").read_text())
    # README patterns such as `fig-01-*` name a family, not a file.
    named = {n for n in named if not n.endswith("-")}
    assert named, "README/overview name no output"
    missing = sorted(n for n in named if n not in written)
    assert not missing, f"named in README/overview but written by no notebook: {missing}"
    # Each output's number is the notebook that writes it.
    for stem, text in sources.items():
        for name, number in saved(text):
            assert number == stem[:2], f"{stem} writes {name}, whose number says another notebook"


def test_citation_names_the_package_version_and_the_paper():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    version = re.search(r'^version = "([^"]+)"', (ROOT / "pyproject.toml").read_text(), re.M).group(1)
    assert cff["version"] == version, "CITATION.cff and pyproject.toml disagree on the version"
    paper = cff["references"][0]
    assert paper["start"] == 714 and paper["year"] == 2019
    assert [a["family-names"] for a in paper["authors"]] == ["Haris", "Franzius", "Bauer-Wersing"]
    assert (ROOT / "LICENSE").read_text().count("CC BY 4.0") >= 1


def test_repository_stands_alone_without_shared():
    """A clone has no shared folder beside it: nothing tracked may cite it (the paper notes are
    docs/paper-notes.md)."""
    parent, folder = "../" + "shared", "shared" + "/paper"  # split, so that this file does not match itself
    hits = subprocess.run(["git", "grep", "-l", "-e", parent, "-e", folder, "--", ".", ":!*.lock"],
                          cwd=ROOT, capture_output=True, text=True).stdout.split()
    assert not hits, f"these files cite {parent}, which a clone does not have: {hits}"
    assert (ROOT / "docs" / "paper-notes.md").exists()


@pytest.mark.parametrize("nb", NOTEBOOK_FILES, ids=lambda p: p.name)
def test_no_cell_ends_in_a_bare_save_call(nb):
    """A cell whose last statement is a save_* or set_context call would show its return value (a
    list of paths, a folder) under the figure or table: it ends in ';'."""
    import ast

    for cell in nbformat.read(nb, as_version=4).cells:
        if cell.cell_type != "code" or not cell.source.strip():
            continue
        last = ast.parse(cell.source).body[-1]
        if isinstance(last, ast.Expr) and isinstance(last.value, ast.Call) and getattr(last.value.func, "id", "") in (
                "save_figure", "save_table", "save_json", "set_context"):
            line = cell.source.splitlines()[last.end_lineno - 1]
            assert line[last.end_col_offset:].lstrip().startswith(";"), f"{nb.name}: end with ';': {line.strip()}"


def test_the_readme_is_a_short_front_door_whose_links_resolve():
    """At most 150 lines once its generated block is filled; every relative link leads to a file of the
    repository; no commit hash in its typed prose (the generated block names the run's commit)."""
    import re

    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150, f"README.md has {len(text.splitlines())} lines; move detail to docs/"
    links = re.findall(r"\]\(([^)#\s]+)\)", text)
    assert links, "the README links nothing"
    missing = [l for l in links if "://" not in l and not (ROOT / l).exists()]
    assert not missing, f"README links to missing files: {missing}"
    typed = text.split("<!-- results:start -->")[0] + text.split("<!-- results:end -->")[-1]
    assert not re.search(r"\b[0-9a-f]{7,40}\b", typed), "a commit hash in the README's typed prose"


def test_the_overview_shows_the_paper_results_once_they_exist(tmp_path, monkeypatch):
    # opened in Lab after make reproduce (no profile passed), the overview reads the paper's results
    from sfaloc import paths

    monkeypatch.setattr(paths, "FIGURES", tmp_path / "figures", raising=False)
    monkeypatch.setattr(paths, "figures_dir", lambda p: tmp_path / ("figures" if p == "paper" else p))
    assert paths.results_profile() == "quick"
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "claims.md").write_text("# claims\n")
    assert paths.results_profile() == "paper"


@pytest.mark.parametrize("profile", ["quick;touch INJECTED;", "quick;echo X", "../params/quick", "nosuch", "quick paper"])
def test_make_run_refuses_what_is_not_a_profile_before_any_shell_line(profile, tmp_path):
    plan = subprocess.run(["make", "-n", "run", f"PROFILE={profile}"], cwd=ROOT, capture_output=True, text=True)
    assert plan.returncode == 2 and "is not a profile; profiles: " in plan.stderr
    assert "mkdir" not in plan.stdout and not (ROOT / "INJECTED").exists()


#: The documents that report results: every number with a unit in their prose carries its source
#: (sfaloc.artefact.prose), checked here against the published reference results. (docs/choices.md
#: and docs/paper-notes.md state inputs, the settings we chose, not results.)
RESULT_DOCS = ("README.md", "docs/discussion.md", "docs/evidence.md")


@pytest.mark.parametrize("doc", RESULT_DOCS)
def test_no_typed_number_in_the_prose_of_a_result_document(doc):
    from sfaloc.artefact.prose import problems

    found = problems((ROOT / doc).read_text(encoding="utf-8"), ROOT / "reference" / "paper", ROOT, doc)
    assert not found, "\n".join(found)


@pytest.mark.parametrize("notebook", sorted(p.stem for p in (ROOT / "notebooks").glob("[0-9][0-9]-*.ipynb")))
def test_no_typed_number_in_a_notebook_s_prose(notebook):
    """A notebook's text says what its cells compute and print; a number with a unit in its
    Markdown would be a typed result, stale after the next run (the same check as the documents')."""
    import nbformat

    from sfaloc.artefact.prose import problems

    nb = nbformat.read(ROOT / "notebooks" / f"{notebook}.ipynb", as_version=4)
    found = [p for i, c in enumerate(nb.cells) if c.cell_type == "markdown"
             for p in problems(c.source, ROOT / "reference" / "paper", ROOT, f"{notebook}, cell {i}")]
    assert not found, "\n".join(found)


def test_the_prose_check_catches_a_typed_and_a_stale_number(tmp_path):
    from sfaloc.artefact.prose import problems, refresh

    (tmp_path / "t.csv").write_text("n,mean_m\n1,5.71\n9,0.87\n")
    good = "falls to <!--=t:n=9:mean_m-->0.87 m"
    assert problems(good, tmp_path, ROOT) == []
    assert "0.93 but t:n=9:mean_m says 0.87" in problems(good.replace("0.87", "0.93"), tmp_path, ROOT)[0]
    assert "0.55 m has no source" in problems("the map errs 0.55 m here", tmp_path, ROOT)[0]
    assert "has no row" in problems("<!--=t:n=4:mean_m-->1.00 m", tmp_path, ROOT)[0]
    assert refresh("<!--=t:n=1:mean_m-->9.9 m and `0.5 m` in code", tmp_path, ROOT) == \
        "<!--=t:n=1:mean_m-->5.7 m and `0.5 m` in code"


#: Packages `make lock` leaves out on purpose (the Makefile's lock target says why: an import that
#: costs every process that imports nbformat about 2 s) although an extra of a locked package names
#: them: read from the lock target's own filter, so that the list is written once.
LEFT_OUT = set(re.search(r"grep -v -E '\^\(([^)]*)\)=='", (ROOT / "Makefile").read_text()).group(1).split("|"))


def test_the_lock_is_the_whole_environment():
    """`make venv` installs the lock with --no-deps, so the lock must hold every dependency of
    every package in it (markers evaluated for this interpreter, extras followed), apart from the
    ones left out on purpose, which it must not hold."""
    from importlib.metadata import PackageNotFoundError, distribution

    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    pins = {canonicalize_name(l.split("==")[0]): l.split("==")[1].strip()
            for l in (ROOT / "requirements.lock").read_text().splitlines() if "==" in l}
    assert not LEFT_OUT & set(pins)
    missing, todo, seen = [], [(name, frozenset()) for name in pins], set()
    while todo:
        name, extras = todo.pop()
        if (name, extras) in seen:
            continue
        seen.add((name, extras))
        try:
            requires = distribution(name).requires or []
        except PackageNotFoundError:
            missing.append(f"{name} (locked, not installed)")
            continue
        for text in requires:
            req = Requirement(text)
            env_ok = [not req.marker or req.marker.evaluate({"extra": e}) for e in (extras or {""})]
            if not any(env_ok):
                continue
            dep = canonicalize_name(req.name)
            if dep in LEFT_OUT:
                continue
            if dep not in pins:
                missing.append(f"{dep} (needed by {name})")
            else:
                todo.append((dep, frozenset(req.extras)))
    assert missing == []


def test_importing_nbformat_compiles_no_grammar():
    """Every notebook run and command-line tool imports nbformat (and so jsonschema): it must not
    pull in the IRI grammar that the lock leaves out."""
    out = subprocess.run([sys.executable, "-c", "import sys, nbformat, jsonschema; "
                          "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rfc3987_syntax', 'lark')))"],
                         capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


@pytest.mark.parametrize("script", sorted(p.name for p in (ROOT / "benchmarks").glob("bench_*.py")))
def test_a_benchmark_imports_sfaloc_before_numpy(script):
    """The numeric pins are set when sfaloc is imported and numpy reads them when it loads: a
    benchmark that imports numpy first times the machine's own kernels, not the published ones."""
    import ast

    tree = ast.parse((ROOT / "benchmarks" / script).read_text(encoding="utf-8"))
    order = []
    for node in tree.body:  # the module's own imports, in order
        if isinstance(node, ast.Import):
            order += [a.name.split(".")[0] for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            order.append(node.module.split(".")[0])
    if "numpy" in order:
        assert "sfaloc" in order and order.index("sfaloc") < order.index("numpy"), f"{script}: {order}"


def test_make_test_renders_the_quick_world_before_the_notebooks_run_side_by_side():
    """The notebooks run TEST_JOBS at a time: the quick world must be there before the first of
    them starts, or several find it missing and start to render it at once (one fails)."""
    plan = subprocess.run(["make", "-n", "-W", "params/quick.yaml", "test-notebooks"], cwd=ROOT, capture_output=True,
                          text=True)
    assert plan.returncode == 0, plan.stderr
    lines = plan.stdout.splitlines()
    dataset = next(i for i, l in enumerate(lines) if "sfaloc.world.dataset --profile quick" in l)
    notebooks = next(i for i, l in enumerate(lines) if "--nbmake" in l)
    assert dataset < notebooks
