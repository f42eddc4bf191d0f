"""``clot-fenicsx material-point``: homogeneous tension or compression at one material point.

::

    clot-fenicsx material-point [--preset {low,middle,high}] [--from FILE.toml]
                                [--case {undrained,drained}] --stretch-rate R --stretch-max L
                                [--steps N] [--out FILE.csv] [--plot FILE.png]
                                [--overwrite] [--set NAME=VALUE ...]

F = diag(lambda, lambda2, 1) with dlambda/dt = R (1/s) from rest to lambda = L, evaluated with
the finite-element code's own UFL expressions (:mod:`clot_fenicsx.material_point`). The CSV
has the columns ``t,lam,lam2,J,T11,P11,lambda_fm,d,Y_eqv`` (s, -, MPa). The peak of T11 is
printed. Invalid parameters or options give a message and exit code 2; so do an ``--out`` or
``--plot`` file that exists (without ``--overwrite``) or cannot be written, checked before
anything is computed.
"""

from __future__ import annotations

import argparse
import sys
import time

from clot_fenicsx.commands import add_command
from clot_fenicsx.commands.common import InputError, report_input_error
from clot_fenicsx.parameters import DEFAULT_PRESET, PRESET_NAMES, ParameterError

__all__ = ["add_arguments", "check_outputs", "register", "run"]

NAME = "material-point"
HELP = "homogeneous plane-strain tension or compression at one material point (CSV, plot)"
EPILOG = """\
undrained: J = 1, lambda2 = 1/lambda, pore pressure p = T_E,22 (lateral total stress 0);
drained:   p = 0, lambda2 such that T_E,22 = 0.
Stresses are Cauchy (T11) and first Piola (P11 = lambda2 T11), in MPa.
examples:
  clot-fenicsx material-point --preset middle --case undrained --stretch-rate 0.0025 \\
      --stretch-max 3 --out u.csv --plot u.png
  clot-fenicsx material-point --case drained --stretch-rate 0.0333 --stretch-max 4 \\
      --set b_S=2.5"""

EXIT_INVALID = 2
EXIT_FAILED = 1


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number > 0")
    return value


def _stretch_max(text: str) -> float:
    value = _positive_float(text)
    if value == 1.0:
        raise argparse.ArgumentTypeError(
            f"{text!r} must be > 1 (tension) or in (0, 1) (compression)")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text, 10)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    from clot_fenicsx.material_point import CASES, DEFAULT_STRETCH_INCREMENT

    parser.add_argument(
        "--preset", choices=PRESET_NAMES, default=None,
        help=f"base parameter set by fibrin content (default: {DEFAULT_PRESET})")
    parser.add_argument(
        "--from", dest="from_file", metavar="FILE.toml", default=None,
        help="flat TOML parameter file (as written by 'clot-fenicsx params --out')")
    parser.add_argument(
        "--case", choices=CASES, default="undrained",
        help="undrained (J = 1) or drained (p = 0) plane-strain uniaxial; confined "
             "diag(lambda, 1, 1) or biaxial diag(lambda, lambda, 1), drained; default undrained")
    parser.add_argument(
        "--stretch-rate", type=_positive_float, required=True, metavar="R",
        help="stretch rate dlambda/dt (1/s)")
    parser.add_argument(
        "--stretch-max", type=_stretch_max, required=True, metavar="L",
        help="final stretch lambda (> 1 tension, < 1 compression)")
    parser.add_argument(
        "--steps", type=_positive_int, default=None, metavar="N",
        help=f"number of time steps (default: stretch increment {DEFAULT_STRETCH_INCREMENT} "
             f"per step)")
    parser.add_argument("--out", metavar="FILE.csv", default=None,
                        help="write the CSV here (refused if it exists, unless --overwrite)")
    parser.add_argument("--plot", metavar="FILE.png", default=None,
                        help="plot T11, lambda_fm and d against lambda (refused if the file "
                             "exists, unless --overwrite)")
    parser.add_argument("--overwrite", action="store_true",
                        help="replace existing --out and --plot files")
    parser.add_argument(
        "--set", dest="set", metavar="NAME=VALUE", action="extend", nargs="+", default=None,
        help="override parameters, e.g. --set b_S=2.5 swelling=current")
    parser.set_defaults(func=run)
    return parser


def register(subparsers) -> argparse.ArgumentParser:
    return add_command(subparsers, NAME, HELP, EPILOG, add_arguments)


def run(args: argparse.Namespace) -> int:
    from clot_fenicsx.commands.params import load_parameters

    prog = f"clot-fenicsx {NAME}"
    try:
        params = load_parameters(args)
    except ParameterError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_INVALID

    from mpi4py import MPI

    from clot_fenicsx.material_point import (
        MaterialPointError,
        default_steps,
        peak,
        run_uniaxial,
        write_csv,
    )

    comm = MPI.COMM_WORLD
    try:
        check_outputs(args, comm)
    except InputError as err:
        return report_input_error(NAME, err, comm)
    rank0 = comm.rank == 0
    steps = args.steps or default_steps(args.stretch_max)
    t0 = time.perf_counter()
    try:
        res = run_uniaxial(params, args.case, args.stretch_rate, args.stretch_max, steps)
    except MaterialPointError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_FAILED
    elapsed = time.perf_counter() - t0
    if not rank0:
        return 0
    T_peak, lam_peak, i = peak(res)
    passed = "" if i < len(res["t"]) - 1 else " (at the end: the peak has not passed)"
    print(f"# {args.case}, dlambda/dt = {args.stretch_rate:g} 1/s, lambda 1 -> "
          f"{args.stretch_max:g} in {steps} steps ({elapsed:.1f} s)")
    print(f"peak T11 = {T_peak:.6g} MPa at lambda = {lam_peak:.4g}{passed}")
    print(f"final: T11 = {res['T11'][-1]:.6g} MPa, lambda_fm = {res['lambda_fm'][-1]:.6g}, "
          f"d = {res['d'][-1]:.6g}, Y_eqv = {res['Y_eqv'][-1]:.6g}, J = {res['J'][-1]:.6g}")
    try:
        if args.out:
            write_csv(res, args.out)
            print(f"# CSV written to {args.out}")
        if args.plot:
            from clot_fenicsx.curve_plots import plot_uniaxial

            origin = args.preset or DEFAULT_PRESET
            plot_uniaxial(res, args.plot, title=(
                f"{args.case} plane-strain, {origin} fibrin "
                f"(n_fib = {params.n_fib:g}), dλ/dt = {args.stretch_rate:g} 1/s"))
            print(f"# plot written to {args.plot}")
    except OSError as exc:
        print(f"{prog}: error: cannot write output: {exc}", file=sys.stderr)
        return EXIT_FAILED
    return 0


def check_outputs(args: argparse.Namespace, comm) -> None:
    """Before anything is computed: the ``--out`` and ``--plot`` files can be written and do
    not exist (unless ``--overwrite``). Checked on rank 0 (which writes them); raises
    :class:`InputError` on every rank alike."""
    from clot_fenicsx.commands.params import check_output_file

    error = None
    if comm.rank == 0:
        try:
            for option, path in (("--out", args.out), ("--plot", args.plot)):
                if path:
                    check_output_file(path, overwrite=args.overwrite, what=option)
        except InputError as err:
            error = str(err)
    error = comm.bcast(error, root=0)
    if error is not None:
        raise InputError(error)
