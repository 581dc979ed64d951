"""Cache keys: what a result depends on. The code identity ignores comments and docstrings and
sees any change of code; the digest is canonical JSON."""
import functools
import json
from pathlib import Path

import pytest

from sfaloc import cache


def _module(tmp_path, monkeypatch, name, text):
    (tmp_path / f"{name}.py").write_text(text)
    monkeypatch.syspath_prepend(str(tmp_path))
    return name


def test_code_identity_ignores_comments_and_docstrings_but_not_code(tmp_path, monkeypatch):
    base = '"""Doc."""\n\ndef f(x):\n    """What f does."""\n    return x + 1  # one more\n'
    one = _module(tmp_path, monkeypatch, "m_one", base)
    first = cache.code_identity(one)
    for edit, same in (("# one more", True), ("What f does.", True), ("x + 1", False)):
        text = base.replace(edit, {"# one more": "# edited", "What f does.": "Edited.", "x + 1": "x - 1"}[edit])
        (tmp_path / "m_one.py").write_text(text)
        assert (cache.code_identity(one) == first) is same, edit
        (tmp_path / "m_one.py").write_text(base)
    assert cache.code_identity(one) == first


def test_source_hash_sees_every_byte(tmp_path, monkeypatch):
    one = _module(tmp_path, monkeypatch, "m_src", "x = 1\n")
    first = cache.source_hash(one)
    (tmp_path / "m_src.py").write_text("x = 1  # a comment\n")
    assert cache.source_hash(one) != first


def test_a_package_is_all_of_its_files():
    assert len(cache.module_files("sfaloc.sfa")) > 5
    assert cache.code_identity("sfaloc.sfa") != cache.code_identity("sfaloc.sfa.linear")


def test_digest_is_canonical_and_refuses_what_json_cannot_hold():
    assert cache.digest({"b": 1, "a": [1, 2]}) == cache.digest({"a": [1, 2], "b": 1})
    assert len(cache.digest({"a": 1}, 20)) == 20
    with pytest.raises(ValueError):
        cache.digest({"a": float("nan")})
    with pytest.raises(ValueError, match="not an importable module"):
        cache.module_files("sfaloc.nowhere")


def test_the_import_closure_follows_imports_inside_functions_and_packages():
    from sfaloc.localization import experiment

    closure = cache.import_closure(*experiment._RESULT_ENTRIES)
    # the drift sweep's odometry (the module the hand-kept list missed), the hierarchy (imported
    # inside a function), the readouts and the selection
    for m in ("sfaloc.world.dataset.spec", "sfaloc.world.trajectory", "sfaloc.sfa.hierarchy",
              "sfaloc.localization.readout", "sfaloc.localization.selection"):
        assert m in closure
    model = cache.import_closure(*experiment._MODEL_ENTRIES)
    assert "sfaloc.localization.readout" not in model and "sfaloc.localization.selection" not in model


def test_a_parse_is_kept_between_processes_by_the_files_bytes(tmp_path, monkeypatch):
    """What a module's parse gives (its identity, its imports) is read back from build/code-facts/ by
    a later process without parsing again; an entry that cannot be read is parsed again and
    replaced, an edit is a new entry, and a folder that cannot be written still gives the answer."""
    from sfaloc import paths

    monkeypatch.setattr(paths, "BUILD", tmp_path / "build")
    source = b'import os\nfrom sfaloc.sfa import linear\n\ndef f(x):\n    """Doc."""\n    return x\n'
    cache._parsed.cache_clear()
    first = cache._tree_identity(source), cache._imports(source)
    assert first[1] == ("os", "sfaloc.sfa", "sfaloc.sfa.linear")
    (entry,) = (tmp_path / "build" / "code-facts").iterdir()

    cache._parsed.cache_clear()  # as a new process finds it
    with monkeypatch.context() as m:
        m.setattr(cache.ast, "parse", lambda *a, **k: pytest.fail("parsed again"))
        assert (cache._tree_identity(source), cache._imports(source)) == first

    for damage in ("", '{"tree": 5, "imports": []}', "{not json"):
        entry.write_text(damage)
        cache._parsed.cache_clear()
        assert (cache._tree_identity(source), cache._imports(source)) == first
        assert json.loads(entry.read_text()) == {"tree": first[0], "imports": list(first[1])}

    edited = source.replace(b"return x", b"return x + 1")
    assert cache._tree_identity(edited) != first[0] and len(list(entry.parent.iterdir())) == 2

    (tmp_path / "a-file").write_text("")
    monkeypatch.setattr(paths, "BUILD", tmp_path / "a-file")  # no folder can be made there
    cache._parsed.cache_clear()
    assert cache._tree_identity(source) == first[0]
    cache._parsed.cache_clear()


def test_an_edit_to_any_module_a_result_imports_changes_its_key(monkeypatch):
    # each module of the closure in turn gets another syntax tree (as a code edit would): the
    # result's code identity must change every time, the model's only for the model's modules
    from sfaloc.localization import experiment

    before, model_before = experiment.code_hash("fourier-position"), experiment.code_hash("fourier-position", False)
    model_mods = set(cache.import_closure(*experiment._MODEL_ENTRIES)) | {"sfaloc.localization.experiment"}
    real = cache._tree_identity
    # the unedited files' identities, each computed once instead of once per edited module (a
    # function of the bytes alone: the same answers, a tenth of the syntax trees to parse)
    unedited = functools.cache(real)
    for name in cache.import_closure(*experiment._RESULT_ENTRIES):
        target = cache._module_file(name).read_bytes()
        monkeypatch.setattr(cache, "_tree_identity", lambda b, t=target: "edited" if b == t else unedited(b))
        assert experiment.code_hash("fourier-position") != before, f"an edit to {name} keeps the cached results"
        assert (experiment.code_hash("fourier-position", False) != model_before) == (name in model_mods), name
    monkeypatch.setattr(cache, "_tree_identity", real)
    assert experiment.code_hash("fourier-position") == before


def test_one_run_reads_the_code_once_and_the_next_run_sees_an_edit(monkeypatch):
    # a run and the runs nested in it (a selection's validation runs) key their results on one
    # code identity, read once; an edit made after the run is seen by the next one
    from sfaloc.localization import experiment

    reads, seen = [], []
    real = experiment.closure_identity
    monkeypatch.setattr(experiment, "closure_identity", lambda *m: reads.append(m) or real(*m))

    def fake_run(method, ds, train, test, params, seed, profile, use_cache):
        seen.append((experiment.code_hash(method), experiment.code_hash(method, readout=False)))
        if len(train) > 1:
            experiment.run_method(method, ds, train[1:], test, params, seed, profile, use_cache)
        return seen[-1]

    monkeypatch.setattr(experiment, "_run_method", fake_run)
    experiment.run_method("nn-fourier", None, (0, 1, 2), 3)
    assert len(seen) == 3 and len(set(seen)) == 1
    assert len(reads) == 2  # the result's closure and the model's, once each
    monkeypatch.setattr(cache, "_tree_identity", lambda source: "edited")  # every file, between two runs
    experiment.run_method("nn-fourier", None, (0,), 3)
    assert seen[-1][0] != seen[0][0] and seen[-1][1] != seen[0][1]
    assert len(reads) == 4


def test_prune_removes_the_kept_parses_of_file_versions_that_are_gone(tmp_path, monkeypatch, capsys):
    """`make prune-cache` (no --profile) also removes build/code-facts/ entries that no module
    file of today's package has (each edit leaves one behind); today's and a writer's temporary
    stay; with --profile it leaves the folder alone."""
    from sfaloc import paths
    from sfaloc.localization import prune

    monkeypatch.setattr(paths, "BUILD", tmp_path / "build")
    monkeypatch.setattr(paths, "DATA", tmp_path / "data")
    cache._parsed.cache_clear()
    today = Path(cache.__file__).read_bytes()
    cache._tree_identity(today)
    cache._tree_identity(today + b"\n# an edit since undone\n")
    folder = tmp_path / "build" / "code-facts"
    live = cache._code_facts_path(today)
    stale = [f for f in folder.iterdir() if f != live]
    assert live.exists() and len(stale) == 1
    (folder / ".x.json.tmp-1").write_text("{}")  # a writer's, mid-rename
    size = stale[0].stat().st_size

    assert cache.prune_code_facts(dry_run=True) == (1, size) and stale[0].exists()
    assert prune.main(["--profile", "quick"]) == 0 and stale[0].exists()
    assert "0 of them kept parses" in capsys.readouterr().out
    assert prune.main([]) == 0
    out = capsys.readouterr().out
    assert "removed 1 file(s)" in out and "(1 of them kept parses" in out
    # (the experiment cache's pruning parsed today's modules, so their entries are there too)
    assert not stale[0].exists() and live.exists() and (folder / ".x.json.tmp-1").exists()
    assert cache.prune_code_facts() == (0, 0)


def test_prune_keeps_what_todays_code_reaches_and_says_the_bytes(tmp_path, monkeypatch):
    from sfaloc import paths
    from sfaloc.localization import experiment

    monkeypatch.setattr(paths, "DATA", tmp_path)
    folder = tmp_path / "cache" / "quick"
    folder.mkdir(parents=True)
    code, model = experiment.code_hash("nn-fourier")[:10], experiment.code_hash("fourier-position", False)[:10]
    keep = [f"nn-fourier-{code}-{'a' * 20}.npz", f"fourier-position-{model}-{'b' * 20}.model.npz",
            f"nn-fourier-choice-{code}-{'c' * 20}.json", ".fourier-position-x.tmp-123"]
    drop = [f"nn-fourier-{'0' * 10}-{'a' * 20}.npz", f"fourier-position-{'d' * 20}.npz", "stray.txt"]
    for name in keep + drop:
        (folder / name).write_bytes(b"x" * 10)
    assert experiment.prune_cache(["quick"], dry_run=True) == (3, 30)
    assert sorted(p.name for p in folder.iterdir()) == sorted(keep + drop)
    assert experiment.prune_cache(["quick"]) == (3, 30)
    assert sorted(p.name for p in folder.iterdir()) == sorted(keep)


def test_git_revision_names_the_commit_and_whether_the_tree_is_clean(tmp_path, monkeypatch):
    import subprocess

    from sfaloc.cache import git_revision

    assert git_revision(tmp_path) is None  # not a checkout (a tarball)
    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(git + ["init", "-q"], check=True)
    (tmp_path / "a.py").write_text("x = 1\n")
    subprocess.run(git + ["add", "a.py"], check=True)
    subprocess.run(git + ["commit", "-qm", "a"], check=True)
    commit = subprocess.run(git + ["rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    assert git_revision(tmp_path) == {"commit": commit, "dirty": False}
    (tmp_path / "a.py").write_text("x = 2\n")
    assert git_revision(tmp_path) == {"commit": commit, "dirty": True}
    # git status too slow (a fresh clone's notebooks through their clean filter): the commit stays, and why not the rest
    real = subprocess.run

    def slow_status(cmd, *a, **k):
        if "status" in cmd:
            raise subprocess.TimeoutExpired(cmd, k.get("timeout"))
        return real(cmd, *a, **k)

    monkeypatch.setattr(subprocess, "run", slow_status)
    assert git_revision(tmp_path, timeout=5) == {"commit": commit, "dirty": None, "error": "git status took more than 5 s"}
