"""The ``clot-fenicsx`` command line: ``clot-fenicsx [--version] <command> [options]``.

Sub-commands are the modules listed in :data:`clot_fenicsx.commands.COMMANDS`; each
``clot_fenicsx.commands.<name>`` exposes ``register(subparsers)``, which adds its parser and
sets ``func`` (``func(args) -> int``, the exit code).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from clot_fenicsx import __version__
from clot_fenicsx.commands import COMMANDS

__all__ = ["build_parser", "main"]

PROG = "clot-fenicsx"
DESCRIPTION = (
    "Finite-strain poro-visco-hyperelastic gradient-enhanced damage model of blood clots "
    "(FEniCSx). Units: mm, MPa, s (force in N, density in t/mm^3)."
)


class CommandModuleError(RuntimeError):
    """A module listed in ``COMMANDS`` is missing or has no ``register``."""


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every sub-command of ``COMMANDS`` registered."""
    parser = argparse.ArgumentParser(prog=PROG, description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    subparsers = parser.add_subparsers(title="commands", dest="command", metavar="<command>")
    for name in COMMANDS:
        module_name = f"clot_fenicsx.commands.{name}"
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name != module_name:
                raise  # the module exists but one of its imports is missing
            raise CommandModuleError(
                f"{module_name} is listed in clot_fenicsx.commands.COMMANDS but does not "
                f"exist") from exc
        register = getattr(module, "register", None)
        if register is None:
            raise CommandModuleError(f"{module_name} has no register(subparsers) function")
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    func = getattr(args, "func", None)
    if func is None:  # no command given
        parser.print_help(sys.stderr)
        return 2
    try:
        return int(func(args) or 0)
    except Exception:
        _abort_other_ranks()
        raise


def _abort_other_ranks() -> None:
    """An uncaught exception under ``mpirun -n N`` (N > 1): print it with the rank and abort
    every rank, instead of leaving the others waiting in a collective call forever."""
    mpi = sys.modules.get("mpi4py.MPI")
    if mpi is None or not mpi.Is_initialized() or mpi.Is_finalized():
        return
    comm = mpi.COMM_WORLD
    if comm.size > 1:
        import traceback

        print(f"[rank {comm.rank}] {PROG}: uncaught exception, aborting all {comm.size} ranks:"
              f"\n{traceback.format_exc()}", file=sys.stderr, flush=True)
        comm.Abort(1)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
