"""Write environment.yml from requirements.lock, so that the conda description carries the
same exact pins as the venv that `make` builds (`make lock` calls this)."""
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
pins = [l.strip() for l in (ROOT / "requirements.lock").read_text().splitlines() if l.strip() and not l.startswith("#")]
text = (
    "# Conda description of the same environment. The pins are those of requirements.lock\n"
    "# (written by tools/write_environment_yml.py via `make lock`; a test checks they agree).\n"
    "# `make` itself builds a plain venv from requirements.lock.\n"
    "name: sfaloc\nchannels:\n  - conda-forge\ndependencies:\n  - python=3.11\n  - pip\n  - pip:\n"
    + "".join(f"      - {p}\n" for p in pins)
    + "      - -e .\n"
)
(ROOT / "environment.yml").write_text(text)
