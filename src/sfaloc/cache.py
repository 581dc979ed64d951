"""Cache keys: what a stored result depends on, as short hex digests.

Two kinds of code identity, for two uses:

- :func:`code_identity` hashes what the code *does*: the syntax tree of each module with its
  docstrings dropped (comments never reach the tree). A comment or docstring edit keeps every
  key; a changed line of code changes it. The experiment cache keys each method on the modules
  its path runs.
- :func:`source_hash` hashes the files' bytes. It is provenance only (which exact files made a
  dataset): a dataset stores it and a mismatch is reported as a warning, never as a reason to
  render again (the renderer's pixels are guarded by ``RENDER_VERSION`` and a golden render).
"""

from __future__ import annotations

import ast
import hashlib
import importlib.util
import json
import sys
import zipfile
from functools import lru_cache
from pathlib import Path


#: What reading a damaged cache file raises: truncated or bit-flipped ``.npz`` files raise
#: ``BadZipFile`` or ``EOFError``, an empty one ``ValueError``, a missing array ``KeyError``.
DAMAGED = (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile)


def discard_damaged(path: Path, err: BaseException) -> None:
    """Remove a cache file that could not be read, saying so in one line (it is computed again)."""
    print(f"note: cache file {path} could not be read ({type(err).__name__}: {err}); computing it again",
          file=sys.stderr, flush=True)
    Path(path).unlink(missing_ok=True)


def digest(obj, length: int = 64) -> str:
    """SHA-256 (hex, first ``length`` characters) of ``obj`` as canonical JSON (sorted keys).

    ``obj`` must be JSON-serialisable (dicts, lists, str, int, float, bool, None)."""
    blob = json.dumps(obj, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(blob.encode()).hexdigest()[:length]


def module_files(module: str) -> list[Path]:
    """The source files of a dotted module name: one file, or every ``.py`` of a package
    (sorted, recursively). Raises ValueError for a name that is not importable."""
    spec = importlib.util.find_spec(module)
    if spec is None or spec.origin is None:
        raise ValueError(f"{module!r} is not an importable module")
    origin = Path(spec.origin)
    if spec.submodule_search_locations:  # a package: all of it
        return sorted(origin.parent.rglob("*.py"))
    return [origin]


def _strip_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant) \
                    and isinstance(body[0].value.value, str):
                node.body = body[1:] or [ast.Pass()]
    return tree


#: Version of what :func:`_parsed` keeps of a parse; a new one leaves the old entries unread.
_PARSED_FORMAT = 1


@lru_cache(maxsize=None)
def _parsed(source: bytes) -> tuple[str, tuple[str, ...]]:
    """``(tree identity, imported names)`` of a module's bytes: :func:`_tree_identity` and
    :func:`_imports` from one parse.

    Parsing is most of what the code identities cost a fresh process (0.93 s for every method's
    result here, 0.24 s with the parses kept), and both facts follow from the bytes and the Python
    version alone. So they are kept in this process and, between processes, in
    ``build/code-facts/`` under the SHA-256 of both: a file edited while a kernel is open is seen
    at its next call. An entry that cannot be read is parsed again and rewritten; a folder that
    cannot be written keeps nothing."""
    from sfaloc import atomic

    path = _code_facts_path(source)
    try:
        kept = json.loads(path.read_text())
        ident, names = kept["tree"], kept["imports"]
        if isinstance(ident, str) and len(ident) == 64 and isinstance(names, list) \
                and all(isinstance(n, str) for n in names):
            return ident, tuple(names)
    except (OSError, ValueError, KeyError, TypeError):
        pass
    tree = ast.parse(source)
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and not node.level:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    tree = _strip_docstrings(tree)  # after the walk above: it edits the tree in place
    ident = hashlib.sha256(ast.dump(tree, include_attributes=False).encode()).hexdigest()
    try:
        atomic.write_json(path, {"tree": ident, "imports": sorted(names)})
    except OSError:
        pass
    return ident, tuple(sorted(names))


def _code_facts_folder() -> Path:
    """The folder of :func:`_parsed`'s kept parses (``build/code-facts/``)."""
    from sfaloc import paths

    return paths.BUILD / "code-facts"


def _code_facts_path(source: bytes) -> Path:
    """Where :func:`_parsed` keeps the facts of a module's bytes under this Python."""
    key = hashlib.sha256(f"{_PARSED_FORMAT}\0{sys.version}\0".encode() + source).hexdigest()
    return _code_facts_folder() / f"{key}.json"


def prune_code_facts(dry_run: bool = False) -> tuple[int, int]:
    """Delete the kept parses (``build/code-facts/``, :func:`_parsed`) that no module file of the
    package has today under this Python: one is left behind by every edited version of a file.
    Returns ``(files, bytes)`` removed (or, with ``dry_run``, that would be); a writer's temporary
    file (a dot file) is left alone."""
    live = {_code_facts_path(f.read_bytes()).name for f in Path(__file__).resolve().parent.rglob("*.py")}
    folder = _code_facts_folder()
    files = size = 0
    for f in sorted(folder.glob("*")) if folder.is_dir() else []:
        if f.is_file() and not f.name.startswith(".") and f.name not in live:
            files, size = files + 1, size + f.stat().st_size
            if not dry_run:
                f.unlink(missing_ok=True)
    return files, size


def _tree_identity(source: bytes) -> str:
    """SHA-256 of a module's syntax tree without its docstrings, from its bytes (:func:`_parsed`)."""
    return _parsed(source)[0]


@lru_cache(maxsize=None)
def _package_name(path: Path) -> str:
    """A module file's name for a key: relative to the folder that holds the package (so the
    same tree gives the same key wherever it is checked out), else its bare name."""
    root = Path(__file__).resolve().parent.parent
    f = path.resolve()
    return f.relative_to(root).as_posix() if f.is_relative_to(root) else f.name


def _hash_modules(modules: tuple[str, ...], content) -> str:
    """SHA-256 over (package-relative name, ``content(path)``) of every file of ``modules``."""
    h = hashlib.sha256()
    for module in modules:
        for f in module_files(module):
            h.update(_package_name(f).encode() + b"\0" + content(f))
    return h.hexdigest()


def _module_file(name: str) -> Path | None:
    """The file that runs when ``name`` is imported: a module's ``.py``, a package's ``__init__.py``;
    None for a name that is not a module (an attribute imported from one)."""
    try:
        spec = importlib.util.find_spec(name)
    except (ImportError, ValueError):
        return None
    return Path(spec.origin) if spec is not None and spec.origin and spec.origin.endswith(".py") else None


def _imports(source: bytes) -> tuple[str, ...]:
    """The absolute module names a module's bytes import, anywhere in it (also inside functions),
    and for ``from a import b`` both ``a`` and ``a.b`` (which may be a submodule) (:func:`_parsed`)."""
    return _parsed(source)[1]


def _closure_sources(modules: tuple[str, ...], package: str) -> dict[str, tuple[Path, bytes]]:
    """name -> (file, its bytes) of every module in :func:`import_closure` ``(*modules)``, each
    file read once."""
    seen: dict[str, tuple[Path, bytes]] = {}
    not_modules: set[str] = set()  # attributes imported from a module: asked for once per call
    todo = list(modules)
    while todo:
        name = todo.pop()
        if name in seen or name in not_modules or not (name == package or name.startswith(package + ".")):
            continue
        parent = seen.get(name.rpartition(".")[0])
        # only a package has submodules: a name inside a plain module is one of its attributes
        path = None if parent is not None and parent[0].name != "__init__.py" else _module_file(name)
        if path is None:
            not_modules.add(name)
            continue
        source = path.read_bytes()
        seen[name] = (path, source)
        parts = name.split(".")
        todo += [".".join(parts[:i]) for i in range(1, len(parts))]  # importing a.b.c runs a and a.b
        todo += _imports(source)
    return seen


def import_closure(*modules: str, package: str = "sfaloc") -> tuple[str, ...]:
    """Every module of ``package`` that importing ``modules`` runs: the modules, and transitively
    each module of the package that one of them imports (a package stands for its ``__init__``).
    Derived from the source, not kept by hand: a new import is seen at once."""
    return tuple(sorted(_closure_sources(modules, package)))


def closure_identity(*modules: str) -> str:
    """:func:`code_identity` of :func:`import_closure` ``(*modules)``, file by file (a package
    counts with its ``__init__`` only: its other modules count where they are imported).

    Every call finds and reads the files again, once each (an edit made while a kernel is open is
    seen at its next call); kept between calls are only what a file's parse gives, by its bytes
    (:func:`_parsed`, also between processes), and where a file lies inside the package, by its path."""
    h = hashlib.sha256()
    for name, (path, source) in sorted(_closure_sources(modules, "sfaloc").items()):
        h.update(_package_name(path).encode() + b"\0" + _tree_identity(source).encode())
    return h.hexdigest()


def code_identity(*modules: str) -> str:
    """SHA-256 over what the given modules do: their syntax trees without docstrings.

    Invariant to comments, docstrings, blank lines and formatting; changed by any edit to code.
    ``modules`` are dotted names (``"sfaloc.sfa"`` takes the whole package)."""
    return _hash_modules(modules, lambda f: _tree_identity(f.read_bytes()).encode())


def source_hash(*modules: str) -> str:
    """SHA-256 over the bytes of the given modules' files (provenance, not a cache key)."""
    return _hash_modules(modules, lambda f: f.read_bytes())


def git_revision(root: Path | None = None, timeout: float = 120) -> dict | None:
    """The checkout's commit and whether it has uncommitted changes to tracked files, for
    provenance: ``{"commit": <40 hex>, "dirty": bool}``; None outside a git checkout (a tarball,
    or no git). When the commit is known but git cannot say whether the tree is clean (its status
    fails, or takes more than ``timeout`` seconds: it runs the notebooks' clean filter on any file
    whose recorded stat it cannot trust, as in a fresh clone), ``"dirty"`` is None and ``"error"``
    says why, rather than losing the commit too."""
    import subprocess

    root = Path(__file__).resolve().parents[2] if root is None else Path(root)
    git = ["git", "-C", str(root)]
    try:
        head = subprocess.run(git + ["rev-parse", "HEAD"], capture_output=True, text=True, timeout=30, check=False)
    except (OSError, subprocess.TimeoutExpired):
        return None
    if head.returncode != 0:
        return None
    out = {"commit": head.stdout.strip(), "dirty": None}
    try:
        status = subprocess.run(git + ["status", "--porcelain", "--untracked-files=no"], capture_output=True,
                                text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        return {**out, "error": f"git status took more than {timeout:g} s"}
    except OSError as err:
        return {**out, "error": f"git status failed: {err}"}
    if status.returncode != 0:
        last = (status.stderr.strip().splitlines() or [f"exit status {status.returncode}"])[-1]
        return {**out, "error": f"git status failed: {last}"}
    return {**out, "dirty": bool(status.stdout.strip())}
