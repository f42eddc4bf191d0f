"""What every sub-command shares: bad input as :class:`InputError` (exit code 2), and output
folders and files that are checked *before* any computation.

Exit codes of the command line (docs/run.md): 0 success, 1 the simulation failed (results up
to the last accepted step kept), 2 bad input (nothing written).
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

__all__ = ["EXIT_BAD_INPUT", "EXIT_FAILED", "EXIT_OK", "InputError", "prepare_output_dir",
           "prepare_output_dir_on_rank0", "prepare_output_file", "report_input_error"]

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_BAD_INPUT = 2


class InputError(ValueError):
    """Bad input of a command: the message names the key or option, the value and what is
    allowed; the command exits with :data:`EXIT_BAD_INPUT` and writes nothing."""


def report_input_error(command: str, err: Exception, comm=None) -> int:
    """Print ``clot-fenicsx COMMAND: message`` (rank 0 only) and return EXIT_BAD_INPUT."""
    if comm is None or comm.rank == 0:
        print(f"clot-fenicsx {command}: {err}", file=sys.stderr, flush=True)
    return EXIT_BAD_INPUT


def _writable_parent(path: Path, what: str) -> None:
    """The nearest existing ancestor of ``path`` must be a writable directory."""
    parent = path
    while not parent.exists():
        if parent.parent == parent:
            break
        parent = parent.parent
    if not parent.is_dir():
        raise InputError(f"{what} {path}: {parent} exists and is not a folder")
    # try it: os.access says yes to root almost everywhere (e.g. /proc)
    try:
        probe = tempfile.mkdtemp(prefix=".clot-fenicsx-probe-", dir=parent)
        os.rmdir(probe)
    except OSError as err:
        raise InputError(f"{what} {path} cannot be written ({parent}: "
                         f"{err.strerror or err}); choose a folder you can write to") from None


def prepare_output_dir(path, *, overwrite: bool = False, resume: bool = False,
                       what: str = "output folder", create: bool = True) -> Path:
    """Check (and with ``create`` make) the output folder ``path`` before anything runs.

    A folder that holds files is refused unless ``overwrite`` (its content is replaced) or
    ``resume`` (a run continues there); nothing of an earlier run is mixed in silently.
    Raises :class:`InputError` naming the path and the way out."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{what} {path} exists and is not a folder")
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise InputError(f"{what} {path} is not writable; choose a folder you can write to")
        if any(path.iterdir()) and not (overwrite or resume):
            raise InputError(f"{what} {path} is not empty; use --overwrite to replace its "
                             "content, --resume to continue the run in it, or another --out")
    else:
        _writable_parent(path, what)
        if create:
            try:
                path.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                raise InputError(f"{what} {path} cannot be created: {err.strerror}") from None
    return path


def prepare_output_dir_on_rank0(comm, path, **options) -> Path:
    """:func:`prepare_output_dir` ``(path, **options)`` run on rank 0 of ``comm`` only (one
    rank checks and creates the folder); its :class:`InputError` is raised on every rank
    alike. Collective."""
    error = None
    if comm.rank == 0:
        try:
            prepare_output_dir(path, **options)
        except InputError as err:
            error = str(err)
    error = comm.bcast(error, root=0)
    if error is not None:
        raise InputError(error)
    return Path(path)


def prepare_output_file(path, *, overwrite: bool = False, what: str = "output file") -> Path:
    """Check that the file ``path`` can be written, before anything is computed: an existing
    file is refused unless ``overwrite``. Raises :class:`InputError`."""
    path = Path(path)
    if path.is_dir():
        raise InputError(f"{what} {path} is a folder; give a file name")
    if path.exists():
        if not overwrite:
            raise InputError(f"{what} {path} exists; use --overwrite to replace it, or "
                             "another name")
        if not os.access(path, os.W_OK):
            raise InputError(f"{what} {path} is not writable")
        return path
    _writable_parent(path.parent if str(path.parent) else Path("."), what)
    return path
