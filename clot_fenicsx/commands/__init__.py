"""Sub-commands of the ``clot-fenicsx`` command line.

To add a sub-command ``NAME``: write ``clot_fenicsx/commands/NAME.py`` with a function
``register(subparsers)`` that calls ``subparsers.add_parser("NAME", help=...)``, adds its
options and ``set_defaults(func=run)`` where ``run(args) -> int`` is the exit code; then add
``"NAME"`` to :data:`COMMANDS`. Command modules are imported only when the CLI starts, so
heavy imports (dolfinx) belong inside ``run``. A command whose options are added by one
function ``add_arguments(parser)`` gets both its sub-command and a stand-alone parser (for
tests and ``python -m``) from :func:`add_command` and :func:`standalone_parser`.
"""

import argparse

__all__ = ["COMMANDS", "add_command", "standalone_parser"]

#: Sub-command modules, in the order ``clot-fenicsx --help`` lists them.
COMMANDS: tuple[str, ...] = ("init", "check", "run", "params", "material_point", "demo",
                             "bench", "fit")


def add_command(subparsers, name: str, help: str, epilog: str, add_arguments):
    """The sub-command ``name`` (description = ``help``) with the options of
    ``add_arguments(parser) -> parser``; returns its parser."""
    return add_arguments(subparsers.add_parser(
        name, help=help, description=help, epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter))


def standalone_parser(prog: str, help: str, epilog: str, add_arguments):
    """A top-level parser ``prog`` with the same options as :func:`add_command` gives."""
    return add_arguments(argparse.ArgumentParser(
        prog=prog, description=help, epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter))
