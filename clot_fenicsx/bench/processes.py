"""The parts of a bench run in sub-processes: the compile probe (every form and Expression of
the bench built on a tiny mesh, in a fresh process with a chosen JIT cache), the compile check
(a cold compile into an empty cache, then a warm start, in two fresh processes) and the
parallel check (the largest mesh again under ``mpirun -n 2``)."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .options import BenchOptions
from .strip import _model, notched_strip, strip_conditions

__all__ = ["compile_check", "compile_probe", "parallel_check"]


def _subprocess_env(**extra) -> dict:
    # a child of an MPI singleton must not inherit its Open MPI / PMIx variables
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.update(extra)
    return env


def compile_probe(cells: int = 4, preset_name: str = "middle") -> dict:
    """Build every form and Expression of the bench (full model with output, baseline) on a
    tiny mesh; the compile records (run in a fresh process with a chosen cache)."""
    from mpi4py import MPI

    from ..jit import cache_dir, compile_timer
    from ..parameters import preset
    from ..simulation import CoupledProblem, OutputOptions, Simulation, TimeStepping

    first = len(compile_timer.records())
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("full", "baseline"):
            msh, tags, groups = notched_strip(MPI.COMM_SELF, cells)
            pb = CoupledProblem(msh, tags, groups, _model(kind, preset(preset_name)),
                                strip_conditions(), thickness=6.5, prefix=f"probe_{kind}_")
            Simulation(pb, TimeStepping(t_end=1.0, dt=1.0),
                       OutputOptions(directory=tmp, every=1)).close()
            pb.solver.destroy()
    records = compile_timer.records()[first:]
    return {
        "cache_dir": str(cache_dir()),
        "wall": time.perf_counter() - t0,
        "total": sum(r.seconds for r in records),
        "builds": len(records),
        "compiled": sum(1 for r in records if r.cache_hit is False),
        "cache_hits": sum(1 for r in records if r.cache_hit is True),
        "slowest": [dataclasses.asdict(r) for r in
                    sorted(records, key=lambda r: r.seconds, reverse=True)[:8]],
    }


def _run_json(cmd, env, timeout) -> dict:
    """Run ``cmd`` (which writes JSON to the path after ``--json``); its JSON or an error."""
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return {"error": f"{type(exc).__name__}: {exc}", "command": cmd}
    path = Path(cmd[cmd.index("--json") + 1])
    if proc.returncode != 0 or not path.is_file():
        return {"error": f"exit code {proc.returncode}", "stderr": proc.stderr[-3000:],
                "command": cmd}
    data = json.loads(path.read_text())
    data["process_wall"] = time.perf_counter() - t0
    data["command"] = cmd
    return data


def compile_check(work: Path) -> dict:
    """Cold compile into an empty cache, then a warm start from it (two fresh processes)."""
    cache = work / "jit-cache-cold"
    shutil.rmtree(cache, ignore_errors=True)
    env = _subprocess_env(CLOT_FENICSX_JIT_CACHE=str(cache))
    out = {}
    for label in ("cold", "warm"):
        cmd = [sys.executable, "-m", "clot_fenicsx.cli", "bench", "--compile-probe",
               "--json", str(work / f"compile_{label}.json")]
        out[label] = _run_json(cmd, env, timeout=900)
    shutil.rmtree(cache, ignore_errors=True)
    return out


def parallel_check(work: Path, opts: BenchOptions, cells: int, ranks: int = 2) -> dict:
    """The largest mesh's full-model and baseline cases (MUMPS) under mpirun -n ``ranks``."""
    mpirun = shutil.which("mpirun") or shutil.which("mpiexec")
    if mpirun is None:
        return {"error": "no mpirun"}
    path = work / f"parallel_{ranks}.json"
    cmd = [mpirun, "-n", str(ranks), "--oversubscribe", "--mca", "mpi_yield_when_idle", "1",
           sys.executable, "-m", "clot_fenicsx.cli", "bench", "--cells", str(cells),
           "--steps", str(opts.steps), "--solver-steps", "0", "--repeat", str(opts.repeat),
           "--no-parallel", "--no-compile-check", "--damage", "none",
           "--output-every", str(opts.output_every),
           "--out", str(work / f"parallel_{ranks}"), "--json", str(path)]
    if os.geteuid() == 0:
        cmd.insert(1, "--allow-run-as-root")
    return _run_json(cmd, _subprocess_env(), timeout=3600)

