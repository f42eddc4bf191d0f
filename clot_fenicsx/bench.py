r"""Performance benchmark of the coupled solver (``clot-fenicsx bench``).

One run measures, on the same meshes of a notched plane-strain strip (the geometry and
boundary conditions of ``demos/notched_strip.py``: upper half [0, 10] x [0, 10] mm, edge notch
of 2 mm on the symmetry line, grip pulled at 0.5 mm/s, drained notch and sides):

* the **full model** (``ClotModel``, preset "middle") for a fixed number of load steps of
  fixed dt (no growth: the same work on every run), with MUMPS: per step the wall time and
  its breakdown (form compilation, residual assembly, Jacobian assembly, linear solve, local
  return maps, output), SNES iterations (per step and per staggered pass) and passes;
* the **baseline**: ``NeoHookeanSolid`` in the same mixed P2/P1/P1 spaces (trivial Ybar
  equation), same boundary conditions, solver options and quadrature degree, same steps;
  the headline number is the ratio of the time per Newton iteration (residual + Jacobian +
  linear solve, per SNES iteration) of the full model to the baseline's;
* the full model with other linear solvers of ``solver.LINEAR_SOLVERS`` (default: the
  iterative ``fieldsplit_gamg`` and the out-of-core ``mumps_ooc``): Krylov iterations per
  solve, time and memory against in-core MUMPS;
* for every mesh size: peak memory (resident set, per rank; MUMPS's own count too);
* one tight Newton solve at the end of the smallest full-model run: the residual norms and
  observed orders of convergence (the AD tangent);
* in sub-processes: the cold compile of every form and Expression into an empty JIT cache,
  a warm start (must compile nothing), and the largest mesh again on 2 MPI ranks (speed-up).

Results: ``bench.json`` (every number, ranks, DOFs, versions, machine load) and
``bench.png`` (time per step vs DOFs with the breakdown, memory per DOF) in ``--out``,
and a summary on stdout.  Timings on a shared machine are noisy: ``--repeat`` runs every
case several times and the summary reports medians.

The cases run one after the other in one process (collective under ``mpirun -n 2``). Peak
memory is reset before each case (Linux ``/proc/self/clear_refs``), so each case's peak is
its own.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import logging
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

__all__ = [
    "FULL",
    "QUICK",
    "BenchOptions",
    "CaseResult",
    "StepTiming",
    "baseline_model",
    "notched_strip",
    "run_bench",
    "run_case",
    "summary_lines",
]

#: Breakdown of a step's wall time, in this order (``other``: what none of them covers,
#: e.g. predictor, reaction force, Aitken relaxation, Python overhead).
PARTS = ("compile", "residual", "jacobian", "linear_solve", "return_map", "output", "other")

WIDTH, HEIGHT, NOTCH = 10.0, 10.0, 2.0  # mm
GRIP_RATE = 0.5  # mm/s


@dataclass(frozen=True)
class BenchOptions:
    """What one bench run does. ``cells``: cells per side of the half strip, one entry per
    mesh size (DOFs ~ 10 cells^2)."""

    cells: tuple = (50, 71, 100, 142)
    steps: int = 4  # load steps of each case (fixed dt = 0.5 s: 0.25 mm of grip per step)
    dt: float = 0.5  # s
    solvers: tuple = ("fieldsplit_gamg", "mumps_ooc")  # other linear solvers, full model
    solver_steps: int = 2  # steps of those cases (0: none)
    output_every: int = 2  # fields written every N steps (0: never)
    quadrature_degree: int = 2
    repeat: int = 1  # every case this many times; medians are reported
    parallel: bool = True  # largest mesh again under mpirun -n 2 (from a serial run)
    compile_check: bool = True  # cold and warm compile in sub-processes
    preset: str = "middle"

    def replace(self, **changes) -> BenchOptions:
        return dataclasses.replace(self, **changes)


#: ``clot-fenicsx bench`` (largest mesh ~200k DOFs).
FULL = BenchOptions()
#: ``clot-fenicsx bench --quick``: the same cases on small meshes (~2.7k to 10.6k DOFs).
QUICK = BenchOptions(cells=(16, 23, 32), steps=3)


# --------------------------------------------------------------------------- problem

def notched_strip(comm, cells: int):
    """(mesh, facet_tags, groups) of the half strip with ``cells`` x ``cells`` squares
    (2 triangles each); groups ligament, notch, top, left, right."""
    from . import compat
    from .boundary import tag_boundary

    msh = compat.rectangle(comm, (0.0, 0.0), (WIDTH, HEIGHT), cells, cells)
    facet_tags, groups = tag_boundary(msh, {
        "ligament": lambda x: np.isclose(x[1], 0.0) & (x[0] >= NOTCH - 1e-9),
        "notch": lambda x: np.isclose(x[1], 0.0) & (x[0] < NOTCH - 1e-9),
        "top": lambda x: np.isclose(x[1], HEIGHT),
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], WIDTH),
    })
    return msh, facet_tags, groups


def strip_conditions():
    from .boundary import Displacement, Drained, Impermeable

    return [
        Displacement("ligament", 1),  # symmetry plane
        Displacement("top", 0),
        Displacement("top", 1, rate=GRIP_RATE),  # grip
        Drained("notch"), Drained("left"), Drained("right"),
        Impermeable("top"), Impermeable("ligament"),
    ]


def baseline_model(params):
    """Neo-Hookean skeleton with the clot's small-strain moduli (fibrin + cell fractions),
    its reference permeability and nonlocal length: the same spaces and equations, the
    simplest constitutive law."""
    from .constitutive import NeoHookeanSolid, Permeability

    n_fib, n_0S = params.n_fib, params.n_0S
    return NeoHookeanSolid(
        mu=n_fib * n_0S * params.mu_fib + (1.0 - n_fib) * params.mu_m,
        lmbda=n_fib * n_0S * params.lambda_fib + (1.0 - n_fib) * params.lambda_m,
        k=Permeability.from_parameters(params).reference,
        n_0S=n_0S,
        cd0_over_beta=params.cd0_over_beta,
    )


def _model(kind: str, params):
    from .constitutive import ClotModel

    if kind == "full":
        return ClotModel(params)
    if kind == "baseline":
        return baseline_model(params)
    raise ValueError(f"model {kind!r}; allowed: 'full', 'baseline'")


# --------------------------------------------------------------------------- memory

def _status_kb(key: str) -> float | None:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return float(line.split()[1])
    except OSError:
        pass
    return None


def _status_mb(key: str) -> float:
    """/proc/self/status ``key`` in MB, or the peak RSS where /proc is not available."""
    kb = _status_kb(key)
    if kb is None:
        import resource

        kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return kb / 1024.0


def _rss_mb() -> float:
    return _status_mb("VmRSS")


def _reset_peak() -> bool:
    """Reset the peak resident set size (VmHWM) to the current one; False if impossible."""
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
        return True
    except OSError:
        return False


def _peak_mb() -> float:
    return _status_mb("VmHWM")


def _libc():
    import ctypes
    import ctypes.util

    try:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
    except OSError:
        return None


def _return_freed_memory_to_os() -> None:
    """Make freed memory leave the resident set, so that each case's peak is its own:
    large blocks always mmap'ed (glibc otherwise raises its mmap threshold after frees and
    keeps later large blocks on the heap), and the heap trimmed."""
    libc = _libc()
    if libc is None:
        return
    try:
        libc.mallopt(-3, 1 << 17)  # M_MMAP_THRESHOLD = 128 KiB (fixed, not dynamic)
        libc.malloc_trim(0)
    except AttributeError:  # not glibc
        pass


def _mumps_memory_mb(solver) -> tuple[float, float] | None:
    """(max per rank, total) MB MUMPS used in the last factorization (INFOG(21), (22))."""
    try:
        pc = solver.snes.getKSP().getPC()
        if pc.getType() != "lu" or pc.getFactorSolverType() != "mumps":
            return None
        F = pc.getFactorMatrix()
        return float(F.getMumpsInfog(21)), float(F.getMumpsInfog(22))
    except Exception:  # noqa: BLE001 - no factorization, other solver
        return None


# --------------------------------------------------------------------------- recording

class _RecordingSolver:
    """Wraps a NonlinearSolver: keeps every solve's result, delegates everything else."""

    def __init__(self, inner):
        self._inner = inner
        self.results = []

    def solve(self, *args, **kwargs):
        result = self._inner.solve(*args, **kwargs)
        self.results.append(result)
        return result

    def __getattr__(self, name):
        return getattr(self._inner, name)


@dataclass
class StepTiming:
    """One accepted step: wall time (s) and its parts, SNES iterations per solve."""

    step: int
    wall: float
    parts: dict
    snes_iterations: int
    stagger_passes: int
    solve_iterations: list  # SNES iterations of each solve (one per pass, + a final one)
    linear_iterations: list  # Krylov iterations of each solve
    force: float


@dataclass
class CaseResult:
    model: str  # "full" | "baseline"
    linear_solver: str
    cells: int
    dofs: int
    ranks: int
    quadrature_points: int
    setup: float  # s, building the problem and simulation (compilation included)
    setup_compile: float  # s, of which form/Expression builds (cache loads when warm)
    compiled: int  # forms/Expressions compiled (cache misses) during this case
    steps: list = field(default_factory=list)
    cutbacks: int = 0
    rss_before_mb: list = field(default_factory=list)  # per rank, before the case
    rss_after_setup_mb: list = field(default_factory=list)  # per rank
    peak_rss_setup_mb: list = field(default_factory=list)  # per rank, during the set-up
    peak_rss_mb: list = field(default_factory=list)  # per rank, during the whole case
    mumps_mb: tuple | None = None  # (max per rank, total)
    newton_check: dict | None = None
    cpu_time: list = field(default_factory=list)  # per rank, s of CPU time of the time loop
    loadavg: float | None = None  # 1-minute load average when the case started

    # ---- derived (medians over steps) ----
    def median(self, key: str) -> float:
        vals = [getattr(s, key) if key != "wall" else s.wall for s in self.steps]
        return float(np.median(vals)) if vals else float("nan")

    def total(self, part: str) -> float:
        return float(sum(s.parts[part] for s in self.steps))

    @property
    def run_time(self) -> float:
        return float(sum(s.wall for s in self.steps))

    @property
    def newton_iterations(self) -> int:
        return int(sum(s.snes_iterations for s in self.steps))

    @property
    def time_per_newton(self) -> float:
        """Residual + Jacobian assembly + linear solve per SNES iteration (s)."""
        work = self.total("residual") + self.total("jacobian") + self.total("linear_solve")
        return work / max(self.newton_iterations, 1)

    @property
    def step_time_per_newton(self) -> float:
        """Whole step time (return maps, output, ... included) per SNES iteration (s)."""
        return self.run_time / max(self.newton_iterations, 1)

    @property
    def fractions(self) -> dict:
        run = self.run_time
        return {p: (self.total(p) / run if run > 0 else float("nan")) for p in PARTS}

    @property
    def memory_per_dof_kb(self) -> float:
        """Peak resident memory this case added (sum over ranks) per DOF, KB."""
        added = sum(p - b for p, b in zip(self.peak_rss_mb, self.rss_before_mb))
        return added * 1024.0 / self.dofs

    @property
    def total_memory_per_dof_kb(self) -> float:
        """Peak resident memory of the processes (sum over ranks) per DOF, KB."""
        return sum(self.peak_rss_mb) * 1024.0 / self.dofs

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["derived"] = {
            "median_step_time": self.median("wall"),
            "median_snes_iterations_per_step": self.median("snes_iterations"),
            "median_snes_iterations_per_solve": _median(
                [i for s in self.steps for i in s.solve_iterations]),
            "median_stagger_passes": self.median("stagger_passes"),
            "median_linear_iterations_per_newton": _median(
                [li / max(si, 1) for s in self.steps
                 for si, li in zip(s.solve_iterations, s.linear_iterations) if si > 0]),
            "run_time": self.run_time,
            "newton_iterations": self.newton_iterations,
            "time_per_newton": self.time_per_newton,
            "step_time_per_newton": self.step_time_per_newton,
            "fractions": self.fractions,
            "memory_per_dof_kb": self.memory_per_dof_kb,
            "total_memory_per_dof_kb": self.total_memory_per_dof_kb,
        }
        return d


def _median(values) -> float:
    values = list(values)
    return float(np.median(values)) if values else float("nan")


def _orders(norms, floor: float = 1e-13) -> list:
    """Observed orders q_k = ln(r_k+1/r_k) / ln(r_k/r_k-1) while r_k+1 >= floor r_0 (near
    round-off the ratio means nothing)."""
    r = np.asarray(norms, dtype=float)
    if r.size < 3 or r[0] <= 0:
        return []
    return [float(np.log(r[k + 1] / r[k]) / np.log(r[k] / r[k - 1]))
            for k in range(1, r.size - 1) if r[k + 1] >= floor * r[0] and r[k] < r[k - 1]]


def _quadratic_constants(norms) -> list:
    """C_k = rhat_k+1 / rhat_k^2 of the relative norms rhat = r / r_0 (bounded: quadratic)."""
    r = np.asarray(norms, dtype=float)
    if r.size < 2 or r[0] <= 0:
        return []
    rh = r / r[0]
    return [float(rh[k + 1] / rh[k] ** 2) for k in range(1, r.size - 1)]


# --------------------------------------------------------------------------- one case

def run_case(comm, cells: int, model: str = "full", linear_solver: str = "mumps",
             steps: int = 4, dt: float = 0.5, output_every: int = 0, out_dir=None,
             quadrature_degree: int = 2, preset_name: str = "middle",
             newton_check: bool = False) -> CaseResult:
    """Build and run one case; collective on ``comm``."""
    from .jit import compile_timer
    from .parameters import preset
    from .simulation import CoupledProblem, OutputOptions, Simulation, TimeStepping

    gc.collect()
    _return_freed_memory_to_os()
    comm.Barrier()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    _reset_peak()
    rss_before = _rss_mb()
    n_compiled0 = sum(1 for r in compile_timer.records() if r.cache_hit is False)
    c0 = compile_timer.total()
    t0 = time.perf_counter()
    msh, tags, groups = notched_strip(comm, cells)
    params = preset(preset_name)
    name = f"{model}_{linear_solver}_{cells}"
    problem = CoupledProblem(msh, tags, groups, _model(model, params), strip_conditions(),
                             quadrature_degree=quadrature_degree, thickness=6.5,
                             linear_solver=linear_solver, prefix=f"bench_{name}_")
    recorder = _RecordingSolver(problem.solver)
    problem.solver = recorder
    output = OutputOptions()
    if out_dir is not None and output_every > 0:
        output = OutputOptions(directory=str(Path(out_dir) / "fields" / name),
                               every=output_every)
    stepping = TimeStepping(t_end=steps * dt, dt=dt, dt_max=dt)
    marks = []

    def on_step(sim, record):
        marks.append((time.perf_counter(), _counters(sim, recorder), len(recorder.results),
                      record))

    sim = Simulation(problem, stepping, output, on_step=on_step)
    comm.Barrier()
    setup = time.perf_counter() - t0
    setup_compile = compile_timer.total() - c0
    W = problem.W
    dofs = W.dofmap.index_map.size_global * W.dofmap.index_map_bs
    qpoints = comm.allreduce(problem.layout.num_owned_cells * problem.layout.points_per_cell)

    setup_peak, rss_setup = _peak_mb(), _rss_mb()
    _reset_peak()
    start = (time.perf_counter(), _counters(sim, recorder), 0)
    cpu0 = time.process_time()
    sim.run()
    cpu = time.process_time() - cpu0
    result = CaseResult(model, linear_solver, cells, dofs, comm.size, qpoints, setup,
                        setup_compile, 0)
    prev_t, prev_c, prev_n = start
    for t_mark, counters, n_solves, record in marks:
        parts = {k: counters[k] - prev_c[k] for k in PARTS if k != "other"}
        wall = t_mark - prev_t
        parts["other"] = max(0.0, wall - sum(parts.values()))
        solves = recorder.results[prev_n:n_solves]
        result.steps.append(StepTiming(
            record.step, wall, parts, record.snes_iterations, record.stagger_passes,
            [s.iterations for s in solves],
            [getattr(s, "linear_iterations", 0) for s in solves],
            float(record.force)))
        prev_t, prev_c, prev_n = t_mark, counters, n_solves
    result.cutbacks = sum(1 for r in sim.records if abs(r.dt - dt) > 1e-12 * dt)
    result.cpu_time = comm.allgather(cpu)
    result.loadavg = load
    result.mumps_mb = _mumps_memory_mb(recorder)

    if newton_check:
        result.newton_check = _newton_check(problem, recorder, steps * dt + dt, dt)
    result.compiled = sum(1 for r in compile_timer.records() if r.cache_hit is False) - n_compiled0
    run_peak = _peak_mb()
    result.rss_before_mb = comm.allgather(rss_before)
    result.rss_after_setup_mb = comm.allgather(rss_setup)
    result.peak_rss_mb = comm.allgather(max(setup_peak, run_peak))
    result.peak_rss_setup_mb = comm.allgather(setup_peak)
    # free the case's PETSc objects on every rank together
    recorder._inner.destroy()
    recorder.results.clear()
    marks.clear()
    del sim, problem
    gc.collect()
    comm.Barrier()
    if comm.rank == 0:
        log.info("%s: %d dofs, %d steps, %.2f s", name, dofs, len(result.steps),
                 result.run_time)
    return result


def _counters(sim, recorder) -> dict:
    from .jit import compile_timer

    t = recorder.timings
    return {"compile": compile_timer.total(), "residual": t.residual,
            "jacobian": t.jacobian, "linear_solve": t.linear_solve,
            "return_map": sim.timings["return_map"], "output": sim.timings["output"]}


def _newton_check(problem, solver, t, dt) -> dict:
    """One more load step solved to the SNES tolerances from the last accepted state
    (internal variables held): residual norms and observed orders of convergence."""
    problem.forms.set_time(t, dt)
    problem.dirichlet.update(t)
    result = solver.solve()
    norms = [float(n) for n in result.residual_norms]
    return {"residual_norms": norms, "orders": _orders(norms),
            "quadratic_constants": _quadratic_constants(norms), "iterations": result.iterations}


# --------------------------------------------------------------------------- sub-processes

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

    from .jit import cache_dir, compile_timer
    from .parameters import preset
    from .simulation import CoupledProblem, OutputOptions, Simulation, TimeStepping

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
           "--no-parallel", "--no-compile-check", "--output-every", str(opts.output_every),
           "--out", str(work / f"parallel_{ranks}"), "--json", str(path)]
    if os.geteuid() == 0:
        cmd.insert(1, "--allow-run-as-root")
    return _run_json(cmd, _subprocess_env(), timeout=3600)


# --------------------------------------------------------------------------- the bench

def versions() -> dict:
    import basix
    import dolfinx
    import ffcx
    import ufl
    from mpi4py import MPI
    from petsc4py import PETSc

    from . import __version__

    return {
        "clot_fenicsx": __version__, "dolfinx": dolfinx.__version__,
        "basix": basix.__version__, "ffcx": ffcx.__version__, "ufl": ufl.__version__,
        "petsc": ".".join(str(v) for v in PETSc.Sys.getVersion()),
        "numpy": np.__version__, "python": platform.python_version(),
        "mpi": MPI.Get_library_version().splitlines()[0].strip(),
    }


def machine() -> dict:
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    return {"host": platform.node(), "cpus": os.cpu_count(), "platform": platform.platform(),
            "loadavg": list(load) if load else None,
            "time": time.strftime("%Y-%m-%d %H:%M:%S")}


def run_bench(opts: BenchOptions, out_dir, comm=None, argv=None) -> dict:
    """Run every case of ``opts``; returns the bench.json content (written by rank 0)."""
    from mpi4py import MPI

    from .jit import compile_timer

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
        run_case(comm, 4, model, solver, steps=1, dt=opts.dt, output_every=opts.output_every,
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
                res = run_case(comm, cells, model, solver, steps=steps, dt=opts.dt,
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


# --------------------------------------------------------------------------- summaries

def _case_line(r: CaseResult) -> str:
    f = r.fractions
    its = [i for s in r.steps for i in s.solve_iterations]
    return (f"  {r.model:8s} {r.linear_solver:15s} {r.dofs:8d} dofs  {len(r.steps)} steps  "
            f"median step {r.median('wall'):7.3f} s  SNES/step {r.median('snes_iterations'):3.0f} "
            f"(per solve {_median(its):.0f})  passes {r.median('stagger_passes'):.0f}  "
            f"t/Newton {r.time_per_newton:6.3f} s  return map {100 * f['return_map']:4.1f} %  "
            f"peak +{sum(r.peak_rss_mb) - sum(r.rss_before_mb):7.1f} MB (set-up peak "
            f"+{sum(r.peak_rss_setup_mb) - sum(r.rss_before_mb):.1f}, after set-up "
            f"+{sum(r.rss_after_setup_mb) - sum(r.rss_before_mb):.1f})")


def _group(cases: list) -> dict:
    """{(model, solver, cells): [case dicts over repeats]}"""
    groups: dict = {}
    for c in cases:
        groups.setdefault((c["model"], c["linear_solver"], c["cells"]), []).append(c)
    return groups


def _med(cases, path):
    vals = []
    for c in cases:
        v = c
        for key in path:
            v = v[key]
        vals.append(v)
    return float(np.median(vals))


def summarize(data: dict) -> dict:
    """Per mesh size (medians over repeats): the headline numbers and the targets."""
    groups = _group(data["cases"])
    sizes = sorted({c["cells"] for c in data["cases"]})
    rows = []
    for cells in sizes:
        full = groups.get(("full", "mumps", cells), [])
        base = groups.get(("baseline", "mumps", cells), [])
        others = {name: groups.get(("full", name, cells), [])
                  for name in data["options"]["solvers"]}
        if not full:
            continue
        row = {"cells": cells, "dofs": full[0]["dofs"], "ranks": full[0]["ranks"]}
        for key in ("median_step_time", "median_snes_iterations_per_step",
                    "median_snes_iterations_per_solve", "median_stagger_passes",
                    "time_per_newton", "step_time_per_newton", "memory_per_dof_kb",
                    "total_memory_per_dof_kb"):
            row[key] = _med(full, ("derived", key))
        row["fractions"] = {p: _med(full, ("derived", "fractions", p)) for p in PARTS}
        row["setup"] = _med(full, ("setup",))
        row["cpu_time"] = float(np.median([sum(c["cpu_time"]) for c in full]))
        row["cpu_time_max_rank"] = float(np.median([max(c["cpu_time"]) for c in full]))
        row["loadavg"] = [c["loadavg"] for c in full]
        row["mumps_mb"] = full[0]["mumps_mb"]
        if base:
            row["baseline_time_per_newton"] = _med(base, ("derived", "time_per_newton"))
            row["baseline_step_time_per_newton"] = _med(base, ("derived",
                                                               "step_time_per_newton"))
            row["baseline_median_step_time"] = _med(base, ("derived", "median_step_time"))
            row["baseline_snes_iterations_per_step"] = _med(
                base, ("derived", "median_snes_iterations_per_step"))
            row["baseline_memory_per_dof_kb"] = _med(base, ("derived", "memory_per_dof_kb"))
            row["ratio_time_per_newton"] = (row["time_per_newton"]
                                            / row["baseline_time_per_newton"])
            row["ratio_step_time_per_newton"] = (row["step_time_per_newton"]
                                                 / row["baseline_step_time_per_newton"])
        row["solvers"] = {}
        for name, cases in others.items():
            if cases:
                row["solvers"][name] = {
                    "time_per_newton": _med(cases, ("derived", "time_per_newton")),
                    "median_step_time": _med(cases, ("derived", "median_step_time")),
                    "linear_iterations_per_newton": _med(
                        cases, ("derived", "median_linear_iterations_per_newton")),
                    "snes_iterations_per_step": _med(
                        cases, ("derived", "median_snes_iterations_per_step")),
                    "memory_per_dof_kb": _med(cases, ("derived", "memory_per_dof_kb")),
                    "mumps_mb": cases[0]["mumps_mb"],
                }
        rows.append(row)
    summary = {"sizes": rows}
    if len(rows) >= 2:
        d = np.log([r["dofs"] for r in rows])
        summary["growth_exponent_step_time"] = float(np.polyfit(
            d, np.log([r["median_step_time"] for r in rows]), 1)[0])
        summary["growth_exponent_memory"] = float(np.polyfit(
            d, np.log([r["memory_per_dof_kb"] * r["dofs"] for r in rows]), 1)[0])
    newton = [c["newton_check"] for c in data["cases"] if c.get("newton_check")]
    if newton:
        summary["newton_check"] = newton[0]
    comp = data.get("compile")
    if comp:
        summary["compile"] = {k: {key: comp[k].get(key) for key in
                                  ("total", "wall", "process_wall", "compiled", "builds",
                                   "error")}
                              for k in ("cold", "warm") if k in comp}
    par = data.get("parallel")
    if par and "summary" in par and rows:
        prow = {r["cells"]: r for r in par["summary"]["sizes"]}
        big = rows[-1]
        if big["cells"] in prow:
            p = prow[big["cells"]]
            summary["parallel"] = {
                "ranks": par["ranks"], "cells": big["cells"], "dofs": big["dofs"],
                "serial_median_step_time": big["median_step_time"],
                "parallel_median_step_time": p["median_step_time"],
                "speedup_step_time": big["median_step_time"] / p["median_step_time"],
                "speedup_time_per_newton": big["time_per_newton"] / p["time_per_newton"],
                # CPU time of the time loop, serial / the busiest rank: what the speed-up
                # would be on otherwise idle cores if waiting cost nothing
                "cpu_time_ratio": big["cpu_time"] / p["cpu_time_max_rank"],
                "parallel_memory_per_dof_kb": p["memory_per_dof_kb"],
                "parallel_snes_iterations_per_step": p["median_snes_iterations_per_step"],
                "machine": par.get("machine_start"),
            }
    elif par and "error" in par:
        summary["parallel"] = {"error": par["error"]}
    summary["targets"] = targets(summary)
    return summary


def targets(summary: dict) -> list:
    """(name, measured, limit, met) of the issue's targets; on the largest mesh unless said."""
    rows = summary["sizes"]
    if not rows:
        return []
    big = rows[-1]
    out = []

    def add(name, value, limit, met, where):
        out.append({"target": name, "value": value, "limit": limit,
                    "met": None if value is None or value != value else bool(met),
                    "where": where})

    worst_its = max(r["median_snes_iterations_per_step"] for r in rows)
    add("median SNES iterations per step", worst_its, "<= 5", worst_its <= 5,
        "max over meshes of the median over steps")
    per_solve = max(r["median_snes_iterations_per_solve"] for r in rows)
    add("median SNES iterations per staggered pass", per_solve, "<= 5", per_solve <= 5,
        "max over meshes")
    ratio = [r.get("ratio_time_per_newton") for r in rows if "ratio_time_per_newton" in r]
    if ratio:
        add("full / baseline time per Newton iteration", max(ratio), "<= 1.5",
            max(ratio) <= 1.5, "max over meshes (residual + Jacobian + linear solve)")
    rm = max(r["fractions"]["return_map"] for r in rows)
    add("return maps / step time", rm, "<= 0.10", rm <= 0.10, "max over meshes")
    rm_big = big["fractions"]["return_map"]
    add("return maps / step time (largest mesh)", rm_big, "<= 0.10", rm_big <= 0.10,
        f"{big['dofs']} dofs")
    comp = summary.get("compile", {})
    cold = comp.get("cold", {}).get("total")
    if cold is not None:
        add("cold compile of all forms and Expressions (s)", cold, "<= 30", cold <= 30,
            "fresh process, empty cache")
    warm = comp.get("warm", {}).get("compiled")
    if warm is not None:
        add("forms compiled on a warm start", warm, "== 0", warm == 0, "fresh process")
    par = summary.get("parallel", {})
    if "speedup_step_time" in par:
        add("2-rank speed-up (median step time)", par["speedup_step_time"], ">= 1.6",
            par["speedup_step_time"] >= 1.6, f"{par['dofs']} dofs")
    mem = big["memory_per_dof_kb"]
    add("peak memory added per DOF, MUMPS (KB)", mem, "<= 2", mem <= 2, f"{big['dofs']} dofs")
    ooc = big.get("solvers", {}).get("mumps_ooc")
    if ooc:
        m = ooc["memory_per_dof_kb"]
        add("peak memory added per DOF, MUMPS out-of-core (KB)", m, "<= 2", m <= 2,
            f"{big['dofs']} dofs, factors on disk")
    return out


def summary_lines(data: dict) -> list[str]:
    s = data["summary"]
    lines = [f"clot-fenicsx bench: {data['ranks']} rank(s), load average "
             f"{data['machine_start'].get('loadavg')} -> {data['machine_end'].get('loadavg')}, "
             f"{data['bench_wall']:.0f} s"]
    hdr = (f"{'dofs':>8} {'step s':>8} {'SNES/step':>9} {'/pass':>5} {'passes':>6} "
           f"{'t/Newton':>8} {'base t/N':>8} {'ratio':>6} {'ratio*':>6} "
           + " ".join(f"{p[:8]:>8}" for p in PARTS) + f" {'KB/DOF':>7}")
    lines += ["full model (MUMPS) per mesh, medians; parts in % of step time; ratio = full/"
              "baseline time per Newton iteration (assembly + solve), ratio* = whole step "
              "per Newton iteration", hdr]
    for r in s["sizes"]:
        lines.append(
            f"{r['dofs']:8d} {r['median_step_time']:8.3f} "
            f"{r['median_snes_iterations_per_step']:9.1f} "
            f"{r['median_snes_iterations_per_solve']:5.1f} {r['median_stagger_passes']:6.1f} "
            f"{r['time_per_newton']:8.3f} {r.get('baseline_time_per_newton', float('nan')):8.3f} "
            f"{r.get('ratio_time_per_newton', float('nan')):6.2f} "
            f"{r.get('ratio_step_time_per_newton', float('nan')):6.2f} "
            + " ".join(f"{100 * r['fractions'][p]:8.1f}" for p in PARTS)
            + f" {r['memory_per_dof_kb']:7.2f}")
    names = sorted({n for r in s["sizes"] for n in r.get("solvers", {})})
    for name in names:
        lines.append(f"{name} vs in-core MUMPS, full model:")
        lines.append(f"{'dofs':>8} {'KSP/Newton':>10} {'t/Newton':>8} {'MUMPS t/N':>9} "
                     f"{'KB/DOF':>7} {'MUMPS KB/DOF':>12}")
        for r in s["sizes"]:
            it = r.get("solvers", {}).get(name)
            if it:
                lines.append(f"{r['dofs']:8d} {it['linear_iterations_per_newton']:10.1f} "
                             f"{it['time_per_newton']:8.3f} {r['time_per_newton']:9.3f} "
                             f"{it['memory_per_dof_kb']:7.2f} {r['memory_per_dof_kb']:12.2f}")
    if "growth_exponent_step_time" in s:
        lines.append(f"growth with DOFs: step time ~ N^{s['growth_exponent_step_time']:.2f}, "
                     f"peak memory ~ N^{s['growth_exponent_memory']:.2f}")
    nc = s.get("newton_check")
    if nc:
        lines.append("tight Newton solve (full model, AD tangent): residual norms "
                     + ", ".join(f"{n:.2e}" for n in nc["residual_norms"])
                     + "; observed orders " + ", ".join(f"{q:.2f}" for q in nc["orders"])
                     + "; r_k+1/r_k^2 (relative) "
                     + ", ".join(f"{c:.3g}" for c in nc["quadratic_constants"]))
    comp = s.get("compile")
    if comp:
        for k, v in comp.items():
            if v.get("error"):
                lines.append(f"compile {k}: ERROR {v['error']}")
            else:
                lines.append(f"compile {k}: {v['total']:.2f} s in {v['builds']} builds, "
                             f"{v['compiled']} compiled (process {v['process_wall']:.1f} s)")
    par = s.get("parallel")
    if par:
        if "error" in par:
            lines.append(f"2 ranks: ERROR {par['error']}")
        else:
            lines.append(f"2 ranks, {par['dofs']} dofs: median step "
                         f"{par['serial_median_step_time']:.2f} s -> "
                         f"{par['parallel_median_step_time']:.2f} s, speed-up "
                         f"{par['speedup_step_time']:.2f} (time per Newton iteration "
                         f"{par['speedup_time_per_newton']:.2f}; CPU time serial / busiest "
                         f"rank {par['cpu_time_ratio']:.2f}; load average at the start "
                         f"{(par.get('machine') or {}).get('loadavg')})")
    lines.append("targets:")
    for t in s["targets"]:
        v = t["value"]
        vs = f"{v:.3g}" if isinstance(v, float) else str(v)
        state = {True: "met", False: "NOT met", None: "n/a"}[t["met"]]
        lines.append(f"  {t['target']:48s} {vs:>8} (target {t['limit']}) {state}  [{t['where']}]")
    return lines


# --------------------------------------------------------------------------- plot

def plot(data: dict, path) -> None:
    """Three panels: time per step vs DOFs (full model with its parts, baseline, other
    solvers; log-log), the breakdown of the full model's step time per mesh (%), memory per
    DOF vs DOFs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = data["summary"]["sizes"]
    if not rows:
        return
    dofs = np.array([r["dofs"] for r in rows], dtype=float)
    step = np.array([r["median_step_time"] for r in rows])
    fig, (ax, axb, axm) = plt.subplots(1, 3, figsize=(16, 4.8))
    colors = {p: f"C{k}" for k, p in enumerate(PARTS)}
    ax.plot(dofs, step, "ko-", lw=2, label="full model, MUMPS: step")
    for p in PARTS:
        part = step * np.array([r["fractions"][p] for r in rows])
        if np.any(part > 0):
            ax.plot(dofs, part, ".--", lw=1, color=colors[p], label=f"  {p.replace('_', ' ')}")
    if all("baseline_median_step_time" in r for r in rows):
        ax.plot(dofs, [r["baseline_median_step_time"] for r in rows], "s-", color="0.5",
                label="baseline neo-Hookean, MUMPS: step")
    names = sorted({n for r in rows for n in r.get("solvers", {})})
    styles = [("^-", "crimson"), ("v-", "darkviolet"), ("D-", "teal"), ("x-", "olive")]
    for k, name in enumerate(names):
        sel = [r for r in rows if name in r.get("solvers", {})]
        marker, color = styles[k % 4]
        ax.plot([r["dofs"] for r in sel], [r["solvers"][name]["median_step_time"] for r in sel],
                marker, color=color, label=f"full model, {name}: step")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("DOFs")
    ax.set_ylabel("median wall time per step (s)")
    ax.set_title(f"notched strip, {data['ranks']} rank(s)")
    ax.legend(fontsize=7)
    x = np.arange(len(rows))
    bottom = np.zeros(len(rows))
    for p in PARTS:
        h = 100.0 * np.array([r["fractions"][p] for r in rows])
        axb.bar(x, h, bottom=bottom, color=colors[p], label=p.replace("_", " "))
        bottom += h
    axb.set_xticks(x, [f"{int(d)}" for d in dofs])
    axb.set_xlabel("DOFs")
    axb.set_ylabel("% of the full model's step time")
    axb.axhline(10.0, color="k", lw=0.6, ls=":")
    axb.set_ylim(0, 130)
    axb.legend(fontsize=7, loc="upper center", ncol=4)
    axm.plot(dofs, [r["memory_per_dof_kb"] for r in rows], "ko-", label="full model, MUMPS")
    if all("baseline_memory_per_dof_kb" in r for r in rows):
        axm.plot(dofs, [r["baseline_memory_per_dof_kb"] for r in rows], "s-", color="0.5",
                 label="baseline, MUMPS")
    for k, name in enumerate(names):
        sel = [r for r in rows if name in r.get("solvers", {})]
        marker, color = styles[k % 4]
        axm.plot([r["dofs"] for r in sel], [r["solvers"][name]["memory_per_dof_kb"] for r in sel],
                 marker, color=color, label=f"full model, {name}")
    axm.axhline(2.0, color="tab:green", lw=0.8, label="target 2 KB/DOF")
    axm.set_xscale("log")
    axm.set_ylim(bottom=0)
    axm.set_xlabel("DOFs")
    axm.set_ylabel("peak memory added per DOF (KB, all ranks)")
    axm.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
