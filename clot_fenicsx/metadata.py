"""Reproducibility metadata of a run: package version and git commit, the FEniCSx stack's
versions, command line, date, ranks and host (in every summary.json, history header and
checkpoint written by ``clot-fenicsx run`` and ``clot-fenicsx demo``)."""

from __future__ import annotations

import platform
import subprocess
import sys
import time
from pathlib import Path

__all__ = ["git_commit", "run_metadata", "versions"]


def versions() -> dict:
    """Versions of the package and of the stack it runs on."""
    import basix
    import dolfinx
    import ffcx
    import numpy as np
    import ufl
    from mpi4py import MPI
    from petsc4py import PETSc

    from . import __version__

    return {
        "clot_fenicsx": __version__, "dolfinx": dolfinx.__version__,
        "basix": basix.__version__, "ffcx": ffcx.__version__, "ufl": ufl.__version__,
        "petsc": ".".join(str(v) for v in PETSc.Sys.getVersion()),
        "numpy": np.__version__, "python": platform.python_version(),
        # Open MPI's string carries its C terminator (a NUL byte), which would make every
        # CSV header that quotes it a binary file to grep and friends
        "mpi": MPI.Get_library_version().replace("\x00", "").splitlines()[0].strip(),
    }


def git_commit() -> str | None:
    """The commit of the package's source tree (with "+dirty" when it has uncommitted
    changes), or None when it is not a git checkout."""
    root = Path(__file__).resolve().parent.parent
    if not (root / ".git").exists():
        return None
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], text=True,
                                capture_output=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], text=True, capture_output=True,
                               timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return (commit + ("+dirty" if dirty else "")) or None


def run_metadata(comm, argv=None) -> dict:
    """Metadata of this run (the same on every rank: rank 0's values are broadcast)."""
    data = None
    if comm.rank == 0:
        v = versions()
        data = {"clot_fenicsx": v.pop("clot_fenicsx"), "git_commit": git_commit(), **v,
                "command": " ".join(sys.argv if argv is None else argv),
                "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"), "ranks": comm.size,
                "host": platform.node()}
    return comm.bcast(data, root=0)
