"""A whole bench run (:func:`run_bench`): the warm-up, every case of the options on every mesh
size (``repeat`` times), from a serial run the sub-processes (compile check, 2 ranks), the
summary; ``bench.json`` and ``bench.png`` written by rank 0."""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import platform
import time
from pathlib import Path

import numpy as np

from ..metadata import versions
from .cases import run_bench_case
from .damage import run_damage_case
from .options import BenchOptions
from .plot import plot
from .processes import compile_check, parallel_check
from .summary import _case_line, _damage_line, summarize

__all__ = ["machine", "run_bench"]

log = logging.getLogger("clot_fenicsx.bench")  # the package's logger (one for every part)


def machine() -> dict:
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"host": platform.node(), "cpus": os.cpu_count(), "platform": platform.platform(),
            "loadavg": list(load) if load else None,
            "time": time.strftime("%Y-%m-%d %H:%M:%S")}


def run_bench(opts: BenchOptions, out_dir, comm=None, argv=None) -> dict:
    """Run every case of ``opts``; returns the bench.json content (written by rank 0)."""
    from mpi4py import MPI

    from ..jit import compile_timer

    comm = comm or MPI.COMM_WORLD
    out = Path(out_dir)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    comm.Barrier()
    t_start = time.perf_counter()
    data = {"options": dataclasses.asdict(opts), "ranks": comm.size, "argv": argv,
            "versions": versions(), "machine_start": machine(), "cases": []}

    compiled_before = sum(1 for r in compile_timer.records() if r.cache_hit is False)
    # warm-up (not recorded): loads the compiled forms, initialises MUMPS, GAMG, hypre, ...
    others = opts.solvers if opts.solver_steps > 0 else ()
    for model, solver in (("full", "mumps"), ("baseline", "mumps"),
                          *(("full", name) for name in others)):
        run_bench_case(comm, 4, model, solver, steps=1, dt=opts.dt, output_every=opts.output_every,
                 out_dir=out / "warmup", quadrature_degree=opts.quadrature_degree,
                 preset_name=opts.preset)
    data["compiled_in_warmup"] = (
        sum(1 for r in compile_timer.records() if r.cache_hit is False) - compiled_before)
    compiled_before = sum(1 for r in compile_timer.records() if r.cache_hit is False)
    for rep in range(opts.repeat):
        for i, cells in enumerate(opts.cells):
            cases = [("full", "mumps", opts.steps), ("baseline", "mumps", opts.steps)]
            cases += [("full", name, opts.solver_steps) for name in others]
            for model, solver, steps in cases:
                res = run_bench_case(comm, cells, model, solver, steps=steps, dt=opts.dt,
                               output_every=opts.output_every, out_dir=out,
                               quadrature_degree=opts.quadrature_degree,
                               preset_name=opts.preset,
                               newton_check=(rep == 0 and i == 0 and model == "full"
                                             and solver == "mumps"))
                d = res.to_dict()
                d["repeat"] = rep
                data["cases"].append(d)
                if comm.rank == 0:
                    print(_case_line(res), flush=True)
    if opts.damage:
        data["damage"] = run_damage_case(comm, opts.damage, out,
                                         stop_drop=opts.damage_stop_drop)
        if comm.rank == 0:
            print(_damage_line(data["damage"]), flush=True)
    data["compiled_in_process"] = (
        sum(1 for r in compile_timer.records() if r.cache_hit is False) - compiled_before)

    if comm.size == 1 and comm.rank == 0:
        work = out / "subprocesses"
        work.mkdir(parents=True, exist_ok=True)
        if opts.compile_check:
            print("compile check (cold, then warm, in fresh processes) ...", flush=True)
            data["compile"] = compile_check(work)
        if opts.parallel:
            print(f"2 ranks on the largest mesh ({max(opts.cells)} cells per side) ...",
                  flush=True)
            data["parallel"] = parallel_check(work, opts, max(opts.cells))
    data["machine_end"] = machine()
    data["bench_wall"] = time.perf_counter() - t_start
    data["summary"] = summarize(data)
    if comm.rank == 0:
        (out / "bench.json").write_text(json.dumps(data, indent=1, default=_json_default))
        try:
            plot(data, out / "bench.png")
        except Exception as exc:  # noqa: BLE001 - matplotlib missing or broken
            log.warning("no plot: %s", exc)
    return data


def _json_default(obj):
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")

