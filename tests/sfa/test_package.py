"""The shape of the sfaloc.sfa package: its modules import one way, and its face exports the API."""
from __future__ import annotations

import ast
from pathlib import Path

import sfaloc.sfa

SFA = Path(sfaloc.sfa.__file__).parent

# Bottom to top: a module may import only the modules before it (mdp_compat stands apart).
ORDER = ["base", "moments", "solver", "expansion", "linear", "hierarchy", "models"]


def _sfa_imports(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("sfaloc.sfa"):
            rest = node.module.split(".")[2:]
            found |= {rest[0]} if rest else {a.name for a in node.names}
        elif isinstance(node, ast.Import):
            found |= {a.name.split(".")[2] for a in node.names if a.name.startswith("sfaloc.sfa.")}
    return found


def test_every_module_is_placed():
    assert {p.stem for p in SFA.glob("*.py")} == set(ORDER) | {"__init__", "mdp_compat"}


def test_modules_import_only_those_below_them():
    bad = [f"{m} imports {t}" for i, m in enumerate(ORDER)
           for t in sorted(_sfa_imports(SFA / f"{m}.py")) if t not in ORDER[:i]]
    assert not bad, "imports against the order " + " < ".join(ORDER) + ":\n" + "\n".join(bad)


def test_package_face_exports_the_public_api():
    from sfaloc.sfa import (FORMAT_VERSION, LinearSFA, QuadraticSFA, TwoStepSFA, expanded_dim,  # noqa: F401
                            load_model, quadratic_expansion)
    from sfaloc.sfa.hierarchy import HierarchicalSFA, HierarchyConfig  # noqa: F401

    for name in sfaloc.sfa.__all__:
        assert hasattr(sfaloc.sfa, name), name
    assert {"SFAModel", "MomentAccumulator", "solve_sfa", "load_model"} <= set(sfaloc.sfa.__all__)
    assert all(issubclass(c, sfaloc.sfa.SFAModel) for c in (LinearSFA, QuadraticSFA, TwoStepSFA, HierarchicalSFA))
