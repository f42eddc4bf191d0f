"""``clot-fenicsx bench``: performance benchmark of the coupled solver.

::

    clot-fenicsx bench [--quick] [--out DIR] [--cells N [N ...]] [--steps N]
                       [--solvers NAME ...] [--solver-steps N] [--repeat N]
                       [--damage MESH|none] [--damage-stop-drop F]
                       [--no-parallel] [--no-compile-check]
    mpirun -n 2 clot-fenicsx bench --quick

On the notched plane-strain strip, for every mesh size: the full model and a neo-Hookean
baseline of the same size (MUMPS), and the full model with other linear solvers (iterative
fieldsplit, out-of-core MUMPS); per step
the wall time and its breakdown, SNES iterations per step and per staggered pass, the ratio
of the time per Newton iteration to the baseline's, memory per DOF. From a serial run also:
cold and warm compile in fresh processes, and the largest mesh on 2 ranks (speed-up).
Then the damage regime: one case of the quick plate-with-hole demo through the force
maximum to separation, per accepted step the same breakdown plus rejected attempts and
their time, return-map iterations and the damaged share, by regime (pre-damage, damaging
before the peak, post-peak).
Writes ``DIR/bench.json`` and ``DIR/bench.png`` (see :mod:`clot_fenicsx.bench`,
``docs/performance.md``). Bad options (``--cells 0``, an output folder that cannot be
written, an unknown solver) are reported in one line with exit code 2 before anything runs;
an existing output folder is reused.
"""

import argparse
import json
import sys
from collections.abc import Sequence

from clot_fenicsx.commands import add_command, standalone_parser
from clot_fenicsx.commands.common import InputError, report_input_error

__all__ = ["add_arguments", "build_parser", "main", "register", "run"]

NAME = "bench"
HELP = "performance benchmark: full model vs neo-Hookean baseline on a notched strip"
EPILOG = """\
examples:
  clot-fenicsx bench --quick                  # < 3 min: 3 small meshes
  clot-fenicsx bench --out out/bench          # 4 meshes up to ~200k DOFs (< 30 min)
  mpirun -n 2 clot-fenicsx bench --quick      # the same on 2 ranks
  clot-fenicsx bench --cells 71 --steps 6 --repeat 3 --no-parallel --no-compile-check
  clot-fenicsx bench --cells 16 --solver-steps 0 --damage h0.15 --no-parallel  # damage regime"""


def _int_at_least(minimum: int):
    """argparse type: an integer >= ``minimum``."""
    def convert(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"must be an integer >= {minimum}, not {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be an integer >= {minimum}, not {value}")
        return value

    return convert


def _fraction(text: str) -> float:
    """argparse type: a number in (0, 1)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1), not {text!r}") from None
    if not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1), not {value:g}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    positive, non_negative = _int_at_least(1), _int_at_least(0)
    parser.add_argument("--quick", action="store_true",
                        help="small meshes (~2.7k-10.6k DOFs), 3 steps: a few minutes")
    parser.add_argument("--out", default="out/bench", metavar="DIR",
                        help="output directory of bench.json, bench.png (default out/bench; an "
                             "existing one is reused)")
    parser.add_argument("--cells", type=positive, nargs="+", default=None, metavar="N",
                        help="cells per side of the half strip, one per mesh size "
                             "(default 50 71 100 142; --quick 16 23 32)")
    parser.add_argument("--steps", type=positive, default=None,
                        help="load steps per case (default 4; --quick 3)")
    parser.add_argument("--solvers", nargs="+", default=None, metavar="NAME",
                        help="other linear solvers for the full model, named configurations "
                             "of solver.LINEAR_SOLVERS (default fieldsplit_gamg mumps_ooc)")
    parser.add_argument("--solver-steps", type=non_negative, default=None,
                        help="steps of the --solvers cases (default 2; 0: skip them)")
    parser.add_argument("--repeat", type=positive, default=None,
                        help="run every case this many times, report medians (default 1)")
    parser.add_argument("--output-every", type=non_negative, default=None,
                        help="write fields every N steps (default 2; 0: never)")
    parser.add_argument("--damage", default=None, metavar="MESH",
                        choices=("h0.3", "h0.2", "h0.15", "none"),
                        help="the damage-regime case: the quick plate-with-hole case on this "
                             "mesh of its ladder, loaded through the force maximum to "
                             "separation (default h0.15; --quick h0.3; none: skip it)")
    parser.add_argument("--damage-stop-drop", type=_fraction, default=None, metavar="F",
                        help="stop the damage case once the force is this fraction below "
                             "its maximum (default: at separation)")
    parser.add_argument("--no-parallel", action="store_true",
                        help="do not re-run the largest mesh under mpirun -n 2")
    parser.add_argument("--no-compile-check", action="store_true",
                        help="do not measure the cold/warm compile in fresh processes")
    # internal: the sub-processes the bench starts
    parser.add_argument("--json", default=None, help=argparse.SUPPRESS)
    parser.add_argument("--compile-probe", action="store_true", help=argparse.SUPPRESS)
    parser.set_defaults(func=run)
    return parser


def register(subparsers) -> argparse.ArgumentParser:
    return add_command(subparsers, NAME, HELP, EPILOG, add_arguments)


def build_parser(prog: str = "clot-fenicsx bench") -> argparse.ArgumentParser:
    return standalone_parser(prog, HELP, EPILOG, add_arguments)


def options_from_args(args: argparse.Namespace):
    """The :class:`~clot_fenicsx.bench.BenchOptions` the parsed arguments describe."""
    from clot_fenicsx.bench import FULL, QUICK

    opts = QUICK if args.quick else FULL
    changes = {}
    for name in ("steps", "solver_steps", "repeat", "output_every"):
        value = getattr(args, name, None)
        if value is not None:
            changes[name] = value
    if args.cells:
        changes["cells"] = tuple(args.cells)
    if args.solvers:
        changes["solvers"] = tuple(args.solvers)
    if args.damage is not None:
        changes["damage"] = None if args.damage == "none" else args.damage
    if args.damage_stop_drop is not None:
        changes["damage_stop_drop"] = args.damage_stop_drop
    if args.no_parallel:
        changes["parallel"] = False
    if args.no_compile_check:
        changes["compile_check"] = False
    return opts.replace(**changes)


def run(args: argparse.Namespace) -> int:
    from clot_fenicsx import bench

    if args.compile_probe:
        result = bench.compile_probe()
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(result, fh, indent=1)
        return 0

    from mpi4py import MPI

    from clot_fenicsx.commands.common import prepare_output_dir_on_rank0
    from clot_fenicsx.solver import LINEAR_SOLVERS

    opts = options_from_args(args)
    comm = MPI.COMM_WORLD
    unknown = [n for n in opts.solvers if n not in LINEAR_SOLVERS] if opts.solver_steps else []
    if unknown:
        if comm.rank == 0:
            print(f"clot-fenicsx bench: error: --solvers {unknown}; allowed: "
                  f"{sorted(LINEAR_SOLVERS)}", file=sys.stderr)
        return 2
    try:
        prepare_output_dir_on_rank0(comm, args.out, overwrite=True, what="--out")
    except InputError as err:
        return report_input_error("bench", err, comm)
    if comm.rank == 0:
        print(f"clot-fenicsx bench on {comm.size} rank(s): cells {list(opts.cells)}, "
              f"{opts.steps} steps ({', '.join(opts.solvers)}: {opts.solver_steps}), "
              f"repeat {opts.repeat}"
              f" -> {args.out}", flush=True)
    data = bench.run_bench(opts, args.out, comm, argv=sys.argv)
    if comm.rank == 0:
        print("\n".join(bench.summary_lines(data)), flush=True)
        print(f"written: {args.out}/bench.json, {args.out}/bench.png", flush=True)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(data, fh, indent=1, default=bench._json_default)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
