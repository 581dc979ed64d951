"""Cache keys: what a result depends on. The code identity ignores comments and docstrings and
sees any change of code; the digest is canonical JSON."""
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
