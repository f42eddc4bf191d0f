"""``clot-fenicsx demo NAME [--quick] [--out DIR]``: run one of the paper demos.

Each demo writes curves (CSV), fields (XDMF), figures (PNG), ``summary.json`` and
``report.md`` into its output folder (default ``results/NAME``); see
:mod:`clot_fenicsx.studies`. Runs serially or under ``mpirun -n N`` (rank 0 writes).

The output folder is checked before anything runs: one that cannot be created or written is
bad input (exit code 2). An existing folder is reused: files of the same names are replaced,
others are left as they are.

A demo that runs for hours can be stopped and continued: the running case writes a
checkpoint every ``--checkpoint-minutes`` (default 20) and on SIGTERM/SIGINT (then the demo
exits 128 + the signal's number), and ``--resume`` continues in the same folder: finished
cases are read back, the stopped one continues from its checkpoint
(:mod:`clot_fenicsx.studies.resume`; docs/run.md).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from clot_fenicsx.commands.common import (
    InputError,
    prepare_output_dir_on_rank0,
    report_input_error,
)
from clot_fenicsx.studies import DEMOS

__all__ = ["register", "run"]


def register(subparsers) -> None:
    names = ", ".join(DEMOS)
    epilog = "demos:\n" + "\n".join(f"  {n:15s} {fig:16s} {text}"
                                    for n, (_, _, fig, text) in DEMOS.items())
    p = subparsers.add_parser(
        "demo", help="run a demo of the paper's Section 4 (plate-hole, sent-fibrin, ...)",
        description="Run a demo of the paper's numerical examples and write curves, fields, "
        f"figures, summary.json and report.md. Demos: {names}.", epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", metavar="NAME", choices=list(DEMOS), help=f"one of: {names}")
    p.add_argument("--quick", action="store_true",
                   help="coarse meshes, larger steps, shorter load range (CI; ~1-3 min)")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default: results/NAME); an existing folder is reused: "
                   "files of the same names are replaced, others are kept")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.add_argument("--paper-law", action="store_true",
                   help="the paper's rate-independent damage law, without the numerical "
                   "softening control (SOFTENING_CONTROL) that lets the runs "
                   "continue past the force maximum")
    p.add_argument("--rates", metavar="LIST", default=None,
                   help="sent-rates only: the loading rates to run, e.g. 1/3,1/40,1/200 (mm/s; "
                   "default: all six, --quick: 1/3,1/40,1/200)")
    p.add_argument("--fibrin", metavar="LIST", default=None,
                   help="sent-fibrin only: the fibrin contents to run, e.g. middle or high,low "
                   "(default all three; one job per content, analysed together with --combine)")
    p.add_argument("--combine", metavar="DIR", nargs="+", default=None,
                   help="sent-rates, sent-fibrin: analyse the cases of finished runs of the "
                   "demo (their output folders, e.g. subsets run as separate jobs with --rates "
                   "or --fibrin) together, without running any case; writes the combined "
                   "report to --out")
    p.add_argument("--to-separation", action="store_true",
                   help="run every case until the specimen has separated (force below 5 %% of "
                   "its maximum and a broken band across it) instead of stopping at the "
                   "demo's force drop, with a damage-increment limit of 0.1 per step and 12 "
                   "cut-backs; takes much longer (quick double-edge: 400-470 s per case)")
    p.add_argument("--linear-solver", metavar="NAME", default=None,
                   help="the linear solver of every case, a configuration of "
                   "solver.LINEAR_SOLVERS (default mumps: a fresh LU per Newton iteration); "
                   "mumps_reuse keeps the LU factors as GMRES preconditioner while they pay: "
                   "15-19 %% less time per step at 200k DOFs, slower below 100k "
                   "(docs/performance.md)")
    p.add_argument("--crack-h-min", metavar="MM", type=float, default=None,
                   help="sent-fibrin, sent-rates, mixed-mode, regularization: the mesh size on "
                   "the crack path (mm; default the paper's 0.05, --quick 0.4 / 0.35). The "
                   "damage band needs h <= l/2 = 0.085 mm at the paper's c_d0/beta_d; on the "
                   "single-edge specimen 0.085 runs where 0.05 stalls (docs/fracture.md)")
    p.add_argument("--checkpoint-minutes", metavar="M", type=float, default=20.0,
                   help="write a checkpoint of the running case every M minutes of wall time "
                   "and on SIGTERM/SIGINT (default 20; 0: never), into "
                   "DIR/cases/<case>/checkpoint/")
    p.add_argument("--resume", action="store_true",
                   help="continue a stopped run of this demo in --out: finished cases are "
                   "read back, the stopped case continues from its checkpoint, the rest run "
                   "(same demo options and number of ranks; docs/run.md)")
    p.add_argument("--verbose", "-v", action="store_true", help="log every time step")
    p.set_defaults(func=run)


def run(args) -> int:
    from mpi4py import MPI

    from clot_fenicsx.studies import run_demo

    comm = MPI.COMM_WORLD
    level = logging.INFO if comm.rank == 0 else logging.ERROR
    logging.basicConfig(level=logging.WARNING, format="[%(name)s] %(message)s", force=True)
    logging.getLogger("clot_fenicsx.studies").setLevel(level)
    logging.getLogger("clot_fenicsx.progress").setLevel(level)
    out = args.out or f"results/{args.name}"
    error = _configure_studies(args, out)
    if error:
        if comm.rank == 0:  # the same on every rank
            print(f"clot-fenicsx demo: {error}", file=sys.stderr)
        return 2
    sim_level = logging.INFO if args.verbose else logging.ERROR
    logging.getLogger("clot_fenicsx.simulation").setLevel(sim_level if comm.rank == 0
                                                          else logging.ERROR)
    options, error = _demo_options(args)
    if error:
        if comm.rank == 0:
            print(f"clot-fenicsx demo: {error}", file=sys.stderr)
        return 2
    try:
        prepare_output_dir_on_rank0(comm, out, overwrite=True, what="--out")
    except InputError as err:
        return report_input_error("demo", err, comm)
    from clot_fenicsx.checkpoint import CheckpointError, Interrupted

    try:
        summary = run_demo(args.name, quick=args.quick, out=out, comm=comm,
                           plots=not args.no_plots, softening_control=not args.paper_law, **options)
    except Interrupted as stop:
        if comm.rank == 0:
            print(f"clot-fenicsx demo: {stop} (clot-fenicsx demo {args.name} ... --out {out} "
                  "--resume, with the same options)", file=sys.stderr, flush=True)
        return 128 + stop.signum
    except CheckpointError as err:
        return report_input_error("demo", err, comm)
    except (ValueError, FileNotFoundError) as err:
        if "combine" not in options:
            raise
        print(f"clot-fenicsx demo: {err}", file=sys.stderr)
        return 2
    if comm.rank == 0:
        claims = summary.get("claims", [])
        agree = sum(1 for c in claims if c["holds"] is True)
        print(f"{args.name}: {summary['wall_time_s']:.0f} s on {summary['ranks']} rank(s); "
              f"{agree}/{len(claims)} paper statements reproduced; see {out}/report.md",
              file=sys.stdout, flush=True)
        for name, case in summary["cases"].items():
            line = {k: case.get(k) for k in ("status", "peak_force_N",
                                               "critical_displacement_mm", "wall_time_s")}
            print(f"  {name}: {json.dumps(line)}", flush=True)
    failed = [n for n, c in summary["cases"].items() if c.get("status") == "solver failed"]
    if failed and comm.rank == 0:
        print(f"clot-fenicsx demo: case(s) {', '.join(failed)} ended with a solver failure "
              "(their curves stop at the last accepted step; see report.md)", file=sys.stderr,
              flush=True)
    return 1 if failed else 0


def _demo_options(args) -> tuple[dict, str | None]:
    """The demo-specific keywords of ``run_demo`` (``rates``, ``fibrin``, ``combine``) and
    what is wrong with them (None: nothing)."""
    options = {}
    from clot_fenicsx.studies.sent import select_fibrin, select_rates

    for option, demo, select in (("rates", "sent-rates", select_rates),
                                 ("fibrin", "sent-fibrin", select_fibrin)):
        value = getattr(args, option)
        if value is None:
            continue
        if args.name != demo:
            return options, f"--{option} applies to {demo} only, not {args.name}"
        try:
            select(value)
        except ValueError as err:
            return options, str(err)
        options[option] = value
    if args.combine is not None:
        if args.name not in ("sent-rates", "sent-fibrin") or options:
            return options, ("--combine applies to sent-rates and sent-fibrin only, without "
                             "--rates / --fibrin")
        missing = [d for d in args.combine if not (Path(d) / "summary.json").is_file()]
        if missing:
            return options, (f"no summary.json in {', '.join(missing)} (--combine needs the "
                             f"output folders of finished {args.name} runs)")
        options["combine"] = args.combine
    return options, None


def _checkpoint_options(args, out) -> str | None:
    """What is wrong with --checkpoint-minutes / --resume (None: nothing)."""
    from clot_fenicsx.studies.resume import resumable_cases

    if not args.checkpoint_minutes >= 0:
        return (f"--checkpoint-minutes {args.checkpoint_minutes:g} must be >= 0 (minutes; 0: "
                "no periodic checkpoints)")
    if args.resume and args.combine is not None:
        return "--resume does not apply to --combine (which runs no case)"
    if args.resume and not resumable_cases(out):
        return (f"--resume: {out} holds no finished or checkpointed case of a demo "
                "(nothing to continue); run without --resume")
    return None


def _configure_studies(args, out) -> str | None:
    """Set what every case of the demo shares (``Study``'s class attributes) from the
    options; returns what is wrong with them (None: nothing)."""
    from clot_fenicsx.studies.common import Study

    if args.linear_solver is not None:
        from clot_fenicsx.solver import LINEAR_SOLVERS

        if args.linear_solver not in LINEAR_SOLVERS:
            return (f"--linear-solver {args.linear_solver!r} is unknown; allowed: "
                    f"{', '.join(sorted(LINEAR_SOLVERS))}")
    error = _checkpoint_options(args, out)
    if error:
        return error
    if args.crack_h_min is not None:
        from clot_fenicsx.studies import crack_h_min_error

        error = crack_h_min_error(args.name, args.quick, args.crack_h_min)
        if error:
            return error
    Study.crack_h_min = args.crack_h_min
    # a progress line of the running case every 10 s (every step with -v), on rank 0
    Study.progress = {"interval": 10.0, "every_step": bool(args.verbose)}
    Study.separate = bool(args.to_separation)
    Study.linear_solver = args.linear_solver
    Study.resume = bool(args.resume)
    Study.checkpoint = None
    if args.checkpoint_minutes > 0:
        from clot_fenicsx.checkpoint import CheckpointPolicy

        Study.checkpoint = CheckpointPolicy(every_steps=None,
                                            every_minutes=args.checkpoint_minutes)
    return None
