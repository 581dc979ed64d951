"""The project's tools (``tools/*.py``: scripts, not a package) loaded as modules for their tests."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

TOOLS = Path(__file__).resolve().parents[1] / "tools"


def load_tool(name: str, alias: str | None = None, root: Path | None = None):
    """``tools/<name>.py`` (of the checkout, or of ``root``) as a new module called ``alias``
    (default ``name``), registered in ``sys.modules`` first: its dataclasses look their module up
    there."""
    spec = importlib.util.spec_from_file_location(alias or name, (root / "tools" if root else TOOLS) / f"{name}.py")
    tool = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = tool
    spec.loader.exec_module(tool)
    return tool
