"""An archive-ready release: a source archive, ``SHA256SUMS``, and ``.zenodo.json`` from ``CITATION.cff``.

    .venv/bin/python tools/release.py            (make release) -> build/release/
    .venv/bin/python tools/release.py --zenodo   write .zenodo.json from CITATION.cff (then commit it)

``make release`` writes, into ``build/release/``:

- ``sfaloc-<version>.tar.gz``: ``git archive`` of the committed tree (HEAD), with the files' times
  set to the commit's and no gzip time stamp, so that one commit always gives the same bytes;
- ``SHA256SUMS`` (``sha256sum -c`` reads it): the archive, every committed file of the code, the
  notebooks, the profiles, the lock and the published reference results, and the manifest of each
  dataset present under ``data/`` (the datasets themselves are rebuilt, not archived);
- ``.zenodo.json``: the deposit's metadata, the same as the committed one.

Depositing for a DOI then needs only an upload (Zenodo reads ``.zenodo.json`` from the archive's
root; its GitHub integration from the repository's). The committed ``.zenodo.json`` is made from
``CITATION.cff`` by ``--zenodo`` and a test keeps them in agreement; a release refuses a tree with
uncommitted changes (the archive would not be what the sums describe) or a ``.zenodo.json`` that
no longer agrees with ``CITATION.cff``: one line ``error: ...``, exit 2, nothing written.
"""
from __future__ import annotations

import gzip
import hashlib
import io
import json
import subprocess
import sys
from pathlib import Path

import yaml

from sfaloc import atomic
from sfaloc.paths import DATA, shown
from sfaloc.process import ArgumentParser

ROOT = Path(__file__).resolve().parents[1]
#: The committed files whose sums are listed (beside the archive's): what makes the results.
SUMMED = ("src/", "notebooks/", "params/", "tools/", "tests/", "reference/", "Makefile", "requirements.lock",
          "requirements.in", "environment.yml", "pyproject.toml", "CITATION.cff", ".zenodo.json", "LICENSE")


def zenodo_metadata(cff: dict) -> dict:
    """The deposit's metadata (Zenodo's ``.zenodo.json`` fields) from ``CITATION.cff``: title,
    version, description, creators, keywords, the code's licence (the first of CITATION.cff's; the
    others are named in the notes) and the reproduced paper as a reference."""
    licences = cff["license"] if isinstance(cff["license"], list) else [cff["license"]]
    refs = []
    for r in cff.get("references", []):
        names = ", ".join(f"{a['given-names']} {a['family-names']}" for a in r.get("authors", []))
        where = r.get("collection-title", "")
        pages = f", pp. {r['start']}-{r['end']}" if "start" in r and "end" in r else ""
        refs.append(f"{names}: {r['title']}. {where}{pages}, {r.get('year', '')}.".replace(" ,", ","))
    return {
        "title": cff["title"],
        "version": str(cff["version"]),
        "upload_type": "software",
        "description": " ".join(str(cff["abstract"]).split()),
        "creators": [{"name": a["name"]} if "name" in a else {"name": f"{a['family-names']}, {a['given-names']}"}
                     for a in cff["authors"]],
        "keywords": list(cff.get("keywords", [])),
        "license": licences[0],
        "notes": f"Licences: {' AND '.join(licences)} (LICENSE says which part is which).",
        "references": refs,
    }


def read_cff(root: Path = ROOT) -> dict:
    try:
        return yaml.safe_load((root / "CITATION.cff").read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as err:
        raise ValueError(f"CITATION.cff cannot be read ({atomic.one_line(err)}); restore it (git checkout CITATION.cff)")


def zenodo_text(root: Path = ROOT) -> str:
    """``.zenodo.json`` as it must read for ``CITATION.cff``."""
    return json.dumps(zenodo_metadata(read_cff(root)), indent=2, ensure_ascii=False) + "\n"


def _git(*args: str, root: Path = ROOT) -> bytes:
    return subprocess.run(["git", *args], cwd=root, check=True, capture_output=True).stdout


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def release(out: Path, root: Path = ROOT, data: Path = DATA) -> list[Path]:
    """Write the archive, ``SHA256SUMS`` and ``.zenodo.json`` into ``out``; returns the paths.
    Raises ValueError (before writing anything) for a dirty tree or a stale ``.zenodo.json``."""
    try:
        dirty = _git("status", "--porcelain", "--untracked-files=no", root=root).decode().strip()
    except (OSError, subprocess.CalledProcessError) as err:
        raise ValueError(f"{shown(root)} is not a git checkout ({atomic.one_line(err)}); a release is made from one")
    if dirty:
        raise ValueError(f"uncommitted changes ({dirty.splitlines()[0].strip()} ...): commit or stash them first, "
                         "so that the archive is the commit the sums describe")
    zen = root / ".zenodo.json"
    if not zen.is_file() or zen.read_text(encoding="utf-8") != zenodo_text(root):
        raise ValueError(".zenodo.json does not agree with CITATION.cff: run `.venv/bin/python tools/release.py "
                         "--zenodo` and commit it")
    version = str(read_cff(root)["version"])
    name = f"sfaloc-{version}"
    tar = _git("archive", "--format=tar", f"--prefix={name}/", "HEAD", root=root)
    buf = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0) as gz:  # no time stamp: same bytes
        gz.write(tar)
    archive = buf.getvalue()
    files = [f for f in _git("ls-files", "-z", root=root).decode().split("\0") if f]
    summed = sorted(f for f in files if f.startswith(SUMMED) or f in SUMMED)
    lines = [f"{_sha(archive)}  {name}.tar.gz"]
    lines += [f"{_sha((root / f).read_bytes())}  {f}" for f in summed]
    for manifest in sorted(Path(data).glob("*/manifest.json")):
        lines.append(f"{_sha(manifest.read_bytes())}  data/{manifest.parent.name}/manifest.json")
    atomic.make_dirs(out)
    written = []
    with atomic.atomic_path(out / f"{name}.tar.gz") as tmp:
        tmp.write_bytes(archive)
    written.append(out / f"{name}.tar.gz")
    written.append(atomic.write_text(out / "SHA256SUMS", "\n".join(lines) + "\n"))
    written.append(atomic.write_text(out / ".zenodo.json", zen.read_text(encoding="utf-8")))
    return written


def main(argv: list[str] | None = None) -> int:
    ap = ArgumentParser(prog="tools/release.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "release", help="where the release goes")
    ap.add_argument("--zenodo", action="store_true", help="write .zenodo.json from CITATION.cff and stop")
    args = ap.parse_args(argv)
    try:
        if args.zenodo:
            atomic.write_text(ROOT / ".zenodo.json", zenodo_text())
            print(".zenodo.json written from CITATION.cff; commit it")
            return 0
        paths = release(args.out)
    except ValueError as err:
        print(f"error: {atomic.one_line(err)}", file=sys.stderr)
        return 2
    except OSError as err:
        print(f"error: {atomic.one_line(err)}; run again", file=sys.stderr)
        return 1
    print("release: " + ", ".join(shown(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
