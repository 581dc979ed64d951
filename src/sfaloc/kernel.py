"""The notebooks' Jupyter kernel: IPython's, started after :mod:`sfaloc` has pinned the numerics.

A notebook usually imports numpy before sfaloc, which would be too late for the numeric pins
(:mod:`sfaloc.numerics`: OpenBLAS and numpy read them when they load). This kernel imports
sfaloc first and then runs ipykernel as ``python -m ipykernel_launcher`` would, so every cell
(papermill's, nbmake's and a reader's in JupyterLab) runs with the published configuration.

    python -m sfaloc.kernel --install    register it as the venv's ``python3`` kernel (make does)
"""
from __future__ import annotations

import sfaloc  # noqa: F401  (pins the numerics before anything loads numpy)

import json
import sys
from pathlib import Path


def install(prefix: str = sys.prefix, name: str = "python3", display_name: str = "Python 3 (sfaloc)") -> Path:
    """Register this kernel under ``prefix`` as ``name``; returns the kernel.json written."""
    from ipykernel.kernelspec import install as ipykernel_install

    folder = Path(ipykernel_install(prefix=prefix, kernel_name=name, display_name=display_name))
    spec_path = folder / "kernel.json"
    spec = json.loads(spec_path.read_text())
    # ipykernel writes [python, -m, ipykernel_launcher, -f, {connection_file}]
    # The kernel's own log (not the notebook's output) at errors only: its start-up notice about TCP
    # transport on the local machine is no news in every step of make reproduce.
    spec["argv"] = [sys.executable, "-m", "sfaloc.kernel", "-f", "{connection_file}", "--IPKernelApp.log_level=ERROR"]
    tmp = spec_path.with_name(spec_path.name + ".tmp")
    tmp.write_text(json.dumps(spec, indent=1) + "\n")
    tmp.replace(spec_path)
    return spec_path


def main() -> None:
    if sys.argv[1:] == ["--install"]:
        print(f"kernel 'python3' (numerics pinned) -> {install()}")
        return
    # as ipykernel_launcher does: the working directory is not an import path of the kernel
    if sys.path and sys.path[0] == "":
        del sys.path[0]
    from ipykernel import kernelapp

    kernelapp.launch_new_instance()


if __name__ == "__main__":
    main()
