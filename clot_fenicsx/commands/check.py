"""``clot-fenicsx check CASE.toml [--set KEY=VALUE ...]``: validate a case file without
running it: every section and key known and of the right type and range, the mesh builder
and its sizes and dimensions valid (or the mesh file found and read), every named group
present, the parameters in range, the time stepping consistent. Exit 0 when it would run,
2 with a one-line message naming what is wrong."""

from __future__ import annotations

__all__ = ["register", "run"]


def register(subparsers) -> None:
    p = subparsers.add_parser("check", help="validate a case file without running it",
                              description=__doc__.replace("``", ""))
    p.add_argument("case", metavar="CASE.toml", help="the case file")
    p.add_argument("--set", metavar="KEY=VALUE", action="append", default=[],
                   help="override a key of the case file (as for run)")
    p.set_defaults(func=run)


def run(args) -> int:
    from mpi4py import MPI

    from clot_fenicsx.casefile import (
        CaseFileError,
        build_case,
        check_groups,
        check_mesh,
        known_groups,
        load,
    )
    from clot_fenicsx.commands.common import report_input_error

    comm = MPI.COMM_WORLD
    try:
        case = load(args.case, args.set)
        check_mesh(case)
        groups = known_groups(case, comm)
        check_groups(case, groups)
        built = build_case(case)
    except CaseFileError as err:
        return report_input_error("check", err, comm)
    if comm.rank == 0:
        st = built.stepping
        mesh = case["mesh"]["builder"] or case["mesh"]["file"]
        print(f"{args.case}: ok: case {case['name']!r}, mesh {mesh}, {len(case['bc'])} "
              f"boundary conditions on {len({g for b in case['bc'] for g in b['groups']})} "
              f"groups, t_end {st.t_end:g} s, dt {st.dt:g} s, preset "
              f"{case['model']['preset']}", flush=True)
    return 0
