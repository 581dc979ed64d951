"""The package's layers, as an import contract: each layer imports only the ones below it, and no
two modules import each other (directly or round a loop), counting imports inside functions."""
import ast
import functools
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parent.parent / "src" / "sfaloc"

# What each layer may import (besides itself). The base modules sit beside every layer.
ALLOWED = {
    "base": set(),
    "world": {"base"},
    "sfa": {"base"},
    "localization": {"base", "world", "sfa"},
    "artefact": {"base", "world", "sfa", "localization"},
}


def _module(path: Path) -> str:
    parts = path.relative_to(PKG.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in ALLOWED) else "base"


def _imports(path: Path) -> set[str]:
    """The sfaloc modules a file imports, anywhere in it (relative imports resolved)."""
    me = _module(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("sfaloc")}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(anchor + ([base] if base else []))
            if not base.startswith("sfaloc"):
                continue
            for a in node.names:  # `from sfaloc.sfa import linear` imports a module, not a name
                sub = f"{base}.{a.name}"
                found.add(sub if _exists(sub) else base)
    return {m for m in found if m != me}


def _exists(module: str) -> bool:
    rel = Path(*module.split("."))
    return (PKG.parent / rel).with_suffix(".py").is_file() or (PKG.parent / rel / "__init__.py").is_file()


@functools.cache  # parsing every module takes ~0.5 s; the tests read the graph, none changes it
def _graph() -> dict[str, set[str]]:
    return {_module(p): _imports(p) for p in sorted(PKG.rglob("*.py"))}


def test_every_module_has_a_layer():
    graph = _graph()
    assert len(graph) > 20
    assert {_layer(m) for m in graph} == set(ALLOWED)


def test_layers_import_only_downwards():
    bad = [f"{m} ({_layer(m)}) imports {t} ({_layer(t)})"
           for m, targets in _graph().items() for t in sorted(targets)
           if _layer(t) != _layer(m) and _layer(t) not in ALLOWED[_layer(m)]]
    assert not bad, "imports against the layering (see ALLOWED):\n" + "\n".join(bad)


def test_no_import_circle():
    graph = _graph()
    state, circles = {}, []

    def visit(m, trail):
        state[m] = "open"
        for t in sorted(graph.get(m, ())):
            if state.get(t) == "open":
                circles.append(" -> ".join(trail[trail.index(t):] + [t]) if t in trail else f"{m} -> {t}")
            elif t not in state:
                visit(t, trail + [t])
        state[m] = "done"

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert not circles, "modules that import each other (a module inside a package imports its siblings, " \
                        "never its own package's __init__):\n" + "\n".join(circles)


@pytest.mark.parametrize("layer", ["world", "sfa", "localization", "artefact"])
def test_each_layer_is_a_package(layer):
    assert (PKG / layer / "__init__.py").is_file()
