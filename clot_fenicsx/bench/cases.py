"""One case of the bench: a model (full or baseline) with one linear solver on one mesh for a
fixed number of load steps (:func:`run_bench_case`), recorded per step (:class:`StepTiming`: wall
time, its parts :data:`PARTS`, SNES and Krylov iterations of every solve) into a
:class:`BenchResult` (set-up, memory per rank, CPU time, the optional tight Newton solve with
its observed orders of convergence)."""

from __future__ import annotations

import dataclasses
import gc
import logging
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .memory import _mumps_memory_mb, _peak_mb, _reset_peak, _return_freed_memory_to_os, _rss_mb
from .strip import _model, notched_strip, strip_conditions

__all__ = ["PARTS", "BenchResult", "StepTiming", "run_bench_case"]

log = logging.getLogger("clot_fenicsx.bench")  # the package's logger (one for every part)

#: Breakdown of a step's wall time, in this order (``other``: what none of them covers,
#: e.g. predictor, reaction force, Aitken relaxation, Python overhead).
PARTS = ("compile", "residual", "jacobian", "linear_solve", "return_map", "output", "other")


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
    factorizations: int = 0  # numeric LU factorizations (fewer than SNES its with reuse)


@dataclass
class BenchResult:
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
    def factorizations(self) -> int:
        return int(sum(s.factorizations for s in self.steps))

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
            "median_factorizations_per_step": self.median("factorizations"),
            "median_linear_iterations_per_newton": _median(
                [li / max(si, 1) for s in self.steps
                 for si, li in zip(s.solve_iterations, s.linear_iterations) if si > 0]),
            "run_time": self.run_time,
            "newton_iterations": self.newton_iterations,
            "factorizations": self.factorizations,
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

def run_bench_case(comm, cells: int, model: str = "full", linear_solver: str = "mumps",
             steps: int = 4, dt: float = 0.5, output_every: int = 0, out_dir=None,
             quadrature_degree: int = 2, preset_name: str = "middle",
             newton_check: bool = False) -> BenchResult:
    """Build and run one case; collective on ``comm``."""
    from ..jit import compile_timer

    load, rss_before = _start_case(comm)
    n_compiled0 = sum(1 for r in compile_timer.records() if r.cache_hit is False)
    c0 = compile_timer.total()
    t0 = time.perf_counter()
    name = f"{model}_{linear_solver}_{cells}"
    problem, recorder, sim, marks = _build_case(
        comm, cells, model, linear_solver, name, steps, dt, output_every, out_dir,
        quadrature_degree, preset_name)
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
    result = BenchResult(model, linear_solver, cells, dofs, comm.size, qpoints, setup,
                        setup_compile, 0)
    result.steps.extend(_step_timings(start, marks, recorder))
    result.cutbacks = sum(1 for r in sim.records if abs(r.dt - dt) > 1e-12 * dt)
    result.cpu_time = comm.allgather(cpu)
    result.loadavg = load
    result.mumps_mb = _mumps_memory_mb(recorder)

    if newton_check:
        result.newton_check = _newton_check(problem, recorder, steps * dt + dt, dt)
    result.compiled = sum(1 for r in compile_timer.records() if r.cache_hit is False) - n_compiled0
    _record_memory(result, comm, rss_before, rss_setup, setup_peak)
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


def _start_case(comm) -> tuple:
    """Free what earlier cases left, reset the peak memory; (1-minute load average or None,
    resident set in MB) at the start of the case."""
    gc.collect()
    _return_freed_memory_to_os()
    comm.Barrier()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    _reset_peak()
    return load, _rss_mb()


def _build_case(comm, cells, model, linear_solver, name, steps, dt, output_every, out_dir,
                quadrature_degree, preset_name) -> tuple:
    """(problem, recording solver, simulation, marks) of one case; the simulation appends
    (time, counters, number of solves, record) to marks after every accepted step."""
    from ..parameters import preset
    from ..simulation import CoupledProblem, OutputOptions, Simulation, TimeStepping

    msh, tags, groups = notched_strip(comm, cells)
    params = preset(preset_name)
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
    return problem, recorder, sim, marks


def _step_timings(start, marks, recorder) -> list:
    """A :class:`StepTiming` per mark: the differences of the counters between marks, the
    solves in between."""
    timings = []
    prev_t, prev_c, prev_n = start
    for t_mark, counters, n_solves, record in marks:
        parts = {k: counters[k] - prev_c[k] for k in PARTS if k != "other"}
        wall = t_mark - prev_t
        parts["other"] = max(0.0, wall - sum(parts.values()))
        solves = recorder.results[prev_n:n_solves]
        timings.append(StepTiming(
            record.step, wall, parts, record.snes_iterations, record.stagger_passes,
            [s.iterations for s in solves],
            [getattr(s, "linear_iterations", 0) for s in solves],
            float(record.force), counters["factorizations"] - prev_c["factorizations"]))
        prev_t, prev_c, prev_n = t_mark, counters, n_solves
    return timings


def _record_memory(result, comm, rss_before, rss_setup, setup_peak) -> None:
    """The memory of every rank into ``result``, with the peak since the set-up's end."""
    run_peak = _peak_mb()
    result.rss_before_mb = comm.allgather(rss_before)
    result.rss_after_setup_mb = comm.allgather(rss_setup)
    result.peak_rss_mb = comm.allgather(max(setup_peak, run_peak))
    result.peak_rss_setup_mb = comm.allgather(setup_peak)


def _counters(sim, recorder) -> dict:
    from ..jit import compile_timer

    t = recorder.timings
    return {"compile": compile_timer.total(), "residual": t.residual,
            "jacobian": t.jacobian, "linear_solve": t.linear_solve,
            "return_map": sim.timings["return_map"], "output": sim.timings["output"],
            "factorizations": t.factorizations}


def _newton_check(problem, solver, t, dt) -> dict:
    """One more load step solved to the SNES tolerances from the last accepted state
    (internal variables held): residual norms and observed orders of convergence."""
    problem.forms.set_time(t, dt)
    problem.dirichlet.update(t)
    result = solver.solve()
    norms = [float(n) for n in result.residual_norms]
    return {"residual_norms": norms, "orders": _orders(norms),
            "quadratic_constants": _quadratic_constants(norms), "iterations": result.iterations}

