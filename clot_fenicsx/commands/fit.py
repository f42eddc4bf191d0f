"""``clot-fenicsx fit``: calibrate the model's parameters to measured uniaxial curves.

::

    clot-fenicsx fit DATA.toml [--out DIR] [--overwrite] [--no-plots]
    clot-fenicsx fit --example > data.toml

The data file (docs/fit.md) names the curves (CSV files or inline numbers, undrained or
drained, with their stretch rate or a time column), the parameters to fit, the start and
the bounds. Writes ``DIR/parameters.toml`` (loadable by every command), ``DIR/fit.json``
and ``DIR/figures/*.png``; prints the fitted values with their standard errors and the
warnings (a parameter at a bound, two parameters that correlate). Runs under
``mpirun -n N``: the Jacobian's columns are computed in parallel. Exit codes: 0, 1 (the
optimiser failed), 2 (bad input, nothing written).
"""

from __future__ import annotations

import argparse
import sys

from clot_fenicsx.commands import add_command
from clot_fenicsx.commands.common import (
    EXIT_FAILED,
    EXIT_OK,
    InputError,
    prepare_output_dir_on_rank0,
    report_input_error,
)

__all__ = ["add_arguments", "register", "run"]

NAME = "fit"
HELP = "fit model parameters to measured uniaxial stress-stretch curves (least squares)"
EPILOG = """\
examples:
  clot-fenicsx fit --example > data.toml
  clot-fenicsx fit data.toml --out f
  mpirun -n 2 clot-fenicsx fit data.toml --out f --overwrite"""


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    parser.add_argument("data", nargs="?", metavar="DATA.toml",
                        help="the data file (docs/fit.md)")
    parser.add_argument("--example", action="store_true",
                        help="print a runnable example data file with synthetic curves")
    parser.add_argument("--out", default="results/fit", metavar="DIR",
                        help="output folder (default results/fit)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace the content of an existing output folder")
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.set_defaults(func=run)
    return parser


def register(subparsers) -> argparse.ArgumentParser:
    return add_command(subparsers, NAME, HELP, EPILOG, add_arguments)


def run(args: argparse.Namespace) -> int:
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    if args.example:
        from clot_fenicsx.fit import example_toml

        text = example_toml()
        if comm.rank == 0:
            sys.stdout.write(text)
        return EXIT_OK
    if not args.data:
        return report_input_error(NAME, InputError("give a data file (DATA.toml) or "
                                                   "--example"), comm)
    from clot_fenicsx.fit import FitInputError, fit, read_fit_input, write_outputs

    try:
        fit_input = read_fit_input(args.data)
        prepare_output_dir_on_rank0(comm, args.out, overwrite=args.overwrite)
    except (FitInputError, InputError) as err:
        return report_input_error(NAME, err, comm)
    result = fit(fit_input, comm)
    if comm.rank == 0:
        write_outputs(result, fit_input, args.out, plots=not args.no_plots)
        _print(result, args.out)
    return EXIT_OK if result.optimizer["status"] > 0 else EXIT_FAILED


def _print(result, out) -> None:
    print(f"# fit of {len(result.names)} parameters on {result.ranks} rank(s): "
          f"{result.optimizer['message']} ({result.evaluations} parameter sets, "
          f"{result.curve_runs} curve runs, {result.wall_time:.1f} s)")
    print(f"{'parameter':<14}{'start':>12}{'fitted':>12}{'std error':>12}{'rel.':>8}")
    for j, n in enumerate(result.names):
        v, se = result.values[n], float(result.stats.std_error[j])
        print(f"{n:<14}{result.start[n]:>12.5g}{v:>12.5g}{se:>12.3g}{se / abs(v):>8.1%}")
    for name, rel in result.rms_relative.items():
        print(f"curve {name}: RMS error {result.rms[name]:.3g} MPa ({rel:.2%} of its range)")
    for w in result.warnings:
        print(f"warning: {w}")
    print(f"# written: {out}/parameters.toml, {out}/fit.json, {out}/figures/")
