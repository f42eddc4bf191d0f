"""``clot-fenicsx run CASE.toml [--out DIR] [--set KEY=VALUE ...] [--resume] [--overwrite]``:
run the case of a case file (docs/run.md), serially or under ``mpirun -n N``.

Writes into DIR (default ``results/<name>``): ``history.csv`` (metadata above the columns),
``fields.xdmf`` (``fields.1.xdmf``, ... after each resume), ``curve.csv``, ``snapshots/``,
``checkpoint/`` and, at the end, ``summary.json``. Exit codes: 0 the case ended as asked
(t_end, a stop condition), 1 the simulation failed after all cut-backs (results up to the
last accepted step kept), 2 bad input (nothing written), 128 + N stopped by signal N after
writing a checkpoint (continue with --resume).
"""

from __future__ import annotations

import json
import logging
import shutil
import sys
from pathlib import Path

from clot_fenicsx.commands.common import (
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    InputError,
    prepare_output_dir_on_rank0,
    report_input_error,
)

__all__ = ["configure_logging", "register", "run"]

#: case statuses that are a success (the case ended as the case file asked)
SUCCESS = ("completed", "stopped after the peak", "separated")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "run", help="run the case of a case file (clot-fenicsx init writes one)",
        description=__doc__.split("\n\n")[0].replace("``", ""),
        epilog=__doc__.split("\n\n", 1)[1].replace("``", ""),
        formatter_class=__import__("argparse").RawDescriptionHelpFormatter)
    p.add_argument("case", metavar="CASE.toml", help="the case file")
    p.add_argument("--out", metavar="DIR", default=None,
                   help="output folder (default: [output] folder of the case file, else "
                   "results/<name of the case>)")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override a key of the case file, e.g. --set time.t_end=2 "
                   "--set model.parameters.tau_d=0.05 --set bc.3.rate=1 (repeatable)")
    p.add_argument("--resume", action="store_true",
                   help="continue the run in DIR from its latest checkpoint")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the content of a non-empty DIR")
    add_logging_arguments(p)
    p.set_defaults(func=run)


def add_logging_arguments(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("-q", "--quiet", action="store_true", help="errors only")
    g.add_argument("-v", "--verbose", action="store_true",
                   help="a line for every time step (and the solver's step log)")
    p.add_argument("--log", metavar="FILE", default=None,
                   help="also write the progress lines and messages to FILE")


def configure_logging(args, comm) -> None:
    """Rank 0: progress lines and warnings (cut-backs) on stderr by default, ``-q`` errors
    only, ``-v`` every step; ``--log FILE`` gets the same lines. Other ranks: errors only."""
    level = logging.ERROR if args.quiet else logging.INFO
    handlers = [logging.StreamHandler(sys.stderr)]
    if args.log and comm.rank == 0:
        handlers.append(logging.FileHandler(args.log, mode="a"))
    logging.basicConfig(level=logging.WARNING, format="%(message)s", handlers=handlers,
                        force=True)
    mine = level if comm.rank == 0 else logging.ERROR
    for name in ("clot_fenicsx.progress", "clot_fenicsx.studies"):
        logging.getLogger(name).setLevel(mine)
    sim = logging.INFO if args.verbose else logging.WARNING
    if args.quiet:
        sim = logging.ERROR
    logging.getLogger("clot_fenicsx.simulation").setLevel(sim if comm.rank == 0
                                                          else logging.ERROR)


def prepare(args, comm):
    """Validate everything before anything is written: the case file, its mesh and groups,
    the output folder. Returns (case dict, Case, output folder)."""
    from clot_fenicsx.casefile import (
        build_case,
        check_groups,
        check_mesh,
        known_groups,
        load,
    )

    case = load(args.case, args.set)
    check_mesh(case)
    check_groups(case, known_groups(case, comm))
    built = build_case(case)  # parameters and time stepping validated here
    out = Path(args.out or case["output"]["folder"] or f"results/{case['name']}")
    if args.resume and args.overwrite:
        raise InputError("--resume and --overwrite exclude each other: --resume continues "
                         "the run in --out, --overwrite starts it afresh")
    if args.resume and not (out / "checkpoint").is_dir() and not (out / "checkpoint.old").is_dir():
        raise InputError(f"--resume: {out} holds no checkpoint/ (nothing to continue); run "
                         "without --resume")
    prepare_output_dir_on_rank0(comm, out, overwrite=args.overwrite, resume=args.resume,
                                create=False)
    return case, built, out


def run(args) -> int:
    from mpi4py import MPI

    from clot_fenicsx.casefile import CaseFileError, case_hash
    from clot_fenicsx.checkpoint import CheckpointError, CheckpointPolicy, Interrupted
    from clot_fenicsx.driver import CaseRun
    from clot_fenicsx.metadata import run_metadata

    comm = MPI.COMM_WORLD
    configure_logging(args, comm)
    try:
        case, built, out = prepare(args, comm)
    except (CaseFileError, InputError) as err:
        return report_input_error("run", err, comm)
    if comm.rank == 0:
        if args.overwrite and out.is_dir():
            for child in out.iterdir():
                shutil.rmtree(child) if child.is_dir() else child.unlink()
        out.mkdir(parents=True, exist_ok=True)
    comm.barrier()
    o = case["output"]
    policy = None
    if o["checkpoint_every"] or o["checkpoint_minutes"]:
        policy = CheckpointPolicy(every_steps=o["checkpoint_every"] or None,
                                  every_minutes=o["checkpoint_minutes"] or None)
    meta = run_metadata(comm)
    header = dict(meta, case_file=str(Path(args.case).resolve()),
                  case=json.dumps({k: v for k, v in case.items() if k != "base_dir"}),
                  parameters=json.dumps(built.model().parameter_dict()))
    runner = CaseRun(built, out, comm, prefix="run_", flat=True, checkpoint=policy,
                     resume=args.resume, fingerprint={"case_file": case_hash(case)},
                     metadata=header,
                     progress=None if args.quiet else {"interval": o["progress_interval"],
                                                       "every_step": args.verbose})
    try:
        result = runner.run()
    except Interrupted as stop:
        if comm.rank == 0:
            print(f"clot-fenicsx run: {stop}", file=sys.stderr, flush=True)
        return 128 + stop.signum
    except (CheckpointError, CaseFileError) as err:
        return report_input_error("run", err, comm)
    summary = {"case": case["name"], **result.summary(), "metadata": meta,
               "case_file": {k: v for k, v in case.items() if k != "base_dir"},
               "resumed": bool(args.resume)}
    if comm.rank == 0:
        from clot_fenicsx.io import jsonable

        (out / "summary.json").write_text(json.dumps(jsonable(summary), indent=2))
        line = {k: summary.get(k) for k in ("status", "steps", "peak_force_N",
                                             "critical_displacement_mm", "wall_time_s")}
        print(f"{case['name']}: {json.dumps(line)}; results in {out}", flush=True)
        if result.failure:
            print(f"clot-fenicsx run: {result.failure}", file=sys.stderr, flush=True)
    return EXIT_OK if result.status in SUCCESS else EXIT_FAILED


assert EXIT_BAD_INPUT == 2  # documented above
