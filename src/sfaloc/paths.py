"""Repository-root paths, so that no code depends on the current directory.

nbmake runs a notebook in its own folder and papermill in the caller's; every path in the
project is built from :data:`ROOT` instead of ``..``.

Two folders can be moved with environment variables (read once, at import): ``SFALOC_DATA``
for ``data/`` (the datasets and caches: a bigger disk) and ``SFALOC_PARAMS`` for ``params/``
(another set of profiles). The tests use them to run the command-line tools on a temporary
folder instead of the checkout's.
"""
from __future__ import annotations

import os
import re
from pathlib import Path

ROOT: Path = Path(__file__).resolve().parents[2]
DATA: Path = Path(os.environ.get("SFALOC_DATA") or ROOT / "data").resolve()
FIGURES: Path = ROOT / "figures"
BUILD: Path = ROOT / "build"
PARAMS: Path = Path(os.environ.get("SFALOC_PARAMS") or ROOT / "params").resolve()
NOTEBOOKS: Path = ROOT / "notebooks"

_PROFILE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")
_DATASET_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


def notebook_files() -> list[Path]:
    """The numbered notebooks, ``notebooks/NN-<name>.ipynb``, in their order."""
    return sorted(NOTEBOOKS.glob("[0-9][0-9]-*.ipynb"))


def profiles() -> list[str]:
    """The parameter profiles: one per ``params/<name>.yaml`` (``quick`` and ``paper`` are ours;
    a user adds one by copying a file there)."""
    return sorted(p.stem for p in PARAMS.glob("*.yaml"))


def check_profile(profile: str) -> str:
    """Return ``profile`` if ``params/<profile>.yaml`` exists, else raise ``ValueError`` naming
    the known ones and how to add one."""
    if not isinstance(profile, str) or not _PROFILE_NAME.match(profile) or not (PARAMS / f"{profile}.yaml").is_file():
        folder = shown(PARAMS)
        raise ValueError(f"unknown profile {profile!r}: there is no {folder}/{profile}.yaml; known: "
                         f"{', '.join(profiles()) or 'none'} (to add one, copy params/quick.yaml to "
                         f"{folder}/<name>.yaml and edit it)")
    return profile


def shown(path) -> str:
    """``path`` as a user should read it: relative to the repository root when it lies inside."""
    path = Path(path).resolve()
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


#: Names under data/ that are not datasets, and what they hold.
RESERVED_NAMES = {"cache": "every profile's experiment cache", "readme.md": "the data folder's README"}


def check_dataset_name(name) -> str:
    """Return ``name`` if it is a plain folder name for ``data/<name>/`` (letters, digits, ``-``,
    ``_``, ``.``; not starting with ``.``), else raise ValueError saying so."""
    if not isinstance(name, str) or not _DATASET_NAME.match(name):
        raise ValueError(f"a dataset name must be a plain folder name (letters, digits, '-', '_' or '.', "
                         f"not starting with '.'), got {name!r}")
    if name.lower() in RESERVED_NAMES:
        raise ValueError(f"{name!r} cannot name a dataset: data/{name}/ holds {RESERVED_NAMES[name.lower()]}; "
                         "choose another name in the profile")
    return name


def dataset_dir(name: str) -> Path:
    """Folder of the dataset called ``name`` (e.g. ``'quick'``, ``'paper'``) under ``data/``."""
    return DATA / name


def cache_dir(profile: str) -> Path:
    """Folder for cached expensive results (trained models, predictions) of a profile."""
    return DATA / "cache" / check_profile(profile)


def results_profile() -> str:
    """The profile whose results a reader most likely wants: ``"paper"`` once ``make reproduce``
    has written its claims (``figures/claims.md``), else ``"quick"`` (the overview's default)."""
    return "paper" if (figures_dir("paper") / "claims.md").is_file() else "quick"


def figures_dir(profile: str, create: bool = True) -> Path:
    """Where figures and tables of a profile go.

    The paper profile writes the artefact's figures to ``figures/``; every other profile to
    ``build/<profile>/figures/``, so that a quick run never overwrites the real results. A
    notebook run with parameters other than its profile's writes elsewhere
    (:func:`sfaloc.artefact.plotting.set_context`). ``create=False``: the path only, nothing made
    (for a reader that must not leave a folder behind).
    """
    check_profile(profile)
    out = FIGURES if profile == "paper" else BUILD / profile / "figures"
    if create:
        out.mkdir(parents=True, exist_ok=True)
    return out
