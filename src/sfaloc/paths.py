"""Repository-root paths, so that no code depends on the current directory.

nbmake runs a notebook in its own folder and papermill in the caller's; every path in the
project is built from :data:`ROOT` instead of ``..``.
"""
from __future__ import annotations

from pathlib import Path

ROOT: Path = Path(__file__).resolve().parents[2]
DATA: Path = ROOT / "data"
FIGURES: Path = ROOT / "figures"
BUILD: Path = ROOT / "build"
PARAMS: Path = ROOT / "params"
NOTEBOOKS: Path = ROOT / "notebooks"

PROFILES = ("quick", "paper")


def check_profile(profile: str) -> str:
    """Return ``profile`` if it is known, else raise ``ValueError`` naming the known ones."""
    if profile not in PROFILES:
        raise ValueError(f"unknown profile {profile!r}; choose one of {', '.join(PROFILES)}")
    return profile


def dataset_dir(name: str) -> Path:
    """Folder of the dataset called ``name`` (e.g. ``'quick'``, ``'paper'``) under ``data/``."""
    return DATA / name


def cache_dir(profile: str) -> Path:
    """Folder for cached expensive results (trained models, predictions) of a profile."""
    return DATA / "cache" / check_profile(profile)


def figures_dir(profile: str) -> Path:
    """Where figures and tables of a profile go.

    The paper profile writes the artefact's figures to ``figures/``; the quick profile writes
    to ``build/quick/figures/`` so that a quick run never overwrites the real results.
    """
    check_profile(profile)
    out = FIGURES if profile == "paper" else BUILD / "quick" / "figures"
    out.mkdir(parents=True, exist_ok=True)
    return out
