"""The time loop of a :class:`~clot_fenicsx.problem.CoupledProblem` (docs/coupled.md).

``Simulation`` runs the load/time loop:

    for each step: set t, dt and the loads (fem.Constant values)
        repeat (staggered passes):
            SNES solve of (u, p, Ybar) with Cv^{-1}, lambda_fm held fixed (inexact: the
                residual reduced by ``stagger_forcing``; the last pass to the SNES tolerances;
                passes after the first start on the last LU factors: ``stale_iterations``)
            local return map at every quadrature point
        until the internal variables change less than ``stagger_tol``
        accept: commit the internal state, write the history row (and fields every N steps)
    on SNES divergence / return-map failure: restore the last accepted state, halve dt
        (``max_cutbacks`` times) before raising ``SimulationError`` naming step, time, reason
    after easy steps dt grows by ``growth`` up to ``dt_max``.

Everything written before a failure (CSV rows, XDMF steps) stays on disk.
"""

from __future__ import annotations

import dataclasses
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

from .diagnostics import failure_summary
from .io import FieldWriter, HistoryWriter
from .problem import CoupledProblem
from .relaxation import AitkenRelaxation
from .return_map import ReturnMapError
from .solver import SolverError
from .stepping import (
    DAMAGED,
    HISTORY_COLUMNS,
    STEP_PARTS,
    OutputOptions,
    StepRecord,
    TimeStepping,
)

log = logging.getLogger(__name__)


class SimulationError(RuntimeError):
    pass


class StepInterrupted(Exception):
    """``Simulation.interrupt()`` became true during a step (e.g. a signal): the step is
    abandoned, the last accepted state restored, and ``run`` returns with status
    "interrupted"."""


#: how often one step is repeated with a smaller dt because its damage increment exceeded
#: ``TimeStepping.damage_increment`` (each time dt shrinks to 0.25-0.8 of its value)
MAX_DAMAGE_REPEATS = 8


@dataclass
class _Attempt:
    """The accepted attempt of a step (Simulation._attempt_step)."""

    its: int  # SNES iterations
    passes: int  # staggered passes
    dd: float  # largest damage increment
    dt: float  # the time step taken
    cut: int  # failed attempts before it (time-step cut-backs)
    repeats: int  # attempts repeated for a too large damage increment
    t0: float  # perf_counter at its start
    rejected_time: float  # s, the cut and repeated attempts
    rejected_iterations: int  # their Newton iterations
    solves: list  # SNES iterations per solve
    return_map_iterations: int
    parts: dict  # s by STEP_PARTS
    jacobians: int  # Jacobian assemblies (fresh Newton iterations)

    @property
    def rejected(self) -> int:
        return self.cut + self.repeats


def _return_map_iterations(stats) -> int:
    """Local Newton iterations of one return-map pass (the ReturnMap contract's stats)."""
    return int(stats.iterations)


class Simulation:
    def __init__(self, problem: CoupledProblem, stepping: TimeStepping,
                 output: OutputOptions | None = None, on_step=None, restart: dict | None = None):
        """``on_step(simulation, record)`` is called after every accepted step (e.g. to
        record extra reactions or write extra output); ``restart``: a :meth:`state_dict` to
        continue from (``clot_fenicsx.checkpoint``)."""
        self.problem = problem
        self.on_step = on_step
        self.stepping = stepping
        self.output = output or OutputOptions()
        self.records: list[StepRecord] = []
        self.comm = problem.mesh.comm
        self._history = None
        self._fields = None
        self._w_prev = None
        self._dt_prev = None
        self.timings = {"return_map": 0.0, "output": 0.0}
        self._aitken = AitkenRelaxation(problem.state) if problem.state is not None else None
        # loop state (state_dict): time, next time step, accepted steps; XDMF part number
        self.t, self.dt, self.step = 0.0, stepping.dt, 0
        self.segment = 0
        self.cutbacks = 0  # time-step cut-backs of this process's run (not checkpointed)
        self.status = "not started"
        #: callable, collective, true when the run must stop now (checked before every
        #: staggered pass; e.g. a signal seen by any rank); None: never
        self.interrupt = None
        if restart is not None:
            self.load_state_dict(restart)
        else:
            self._open_output()

    def _open_output(self, rows=()):
        """(Re)open history.csv, rewritten with ``rows``, and the XDMF file of this segment:
        fields.xdmf, then fields.1.xdmf, ... after each restart (XDMF cannot be appended)."""
        self.close()
        if self.output.directory is None:
            return
        d = Path(self.output.directory)
        self._history = HistoryWriter(d / self.output.history_name, HISTORY_COLUMNS,
                                      self.comm, comments=self.output.metadata)
        for r in rows:
            self._history.write(vars(r))
        if self.output.every > 0:
            name = self.output.fields_name
            if self.segment:
                name = f"{Path(name).stem}.{self.segment}{Path(name).suffix}"
            derived = self.problem.output_fields()
            if self.output.fields is not None:
                unknown = sorted(set(self.output.fields) - set(derived))
                if unknown:
                    raise ValueError(f"output fields {unknown} are unknown; known: "
                                     f"{sorted(derived)} (u, p and Ybar are always written)")
                derived = {k: v for k, v in derived.items() if k in self.output.fields}
            self._fields = FieldWriter(d / name, self.problem.mesh, self.problem.w, derived,
                                       self.problem.dx)

    # ------------------------------------------------------------------
    def _loaded_displacement(self, t):
        moving = self.problem.dirichlet.loading
        if hasattr(self.problem.reaction, "displacement"):
            return float(self.problem.reaction.displacement(t))
        if self.problem.reaction is not None:
            for c in moving:
                if (c.group, c.component) == tuple(self.problem.reaction):
                    return c.value(t)
        return moving[0].value(t) if moving else 0.0

    def _restore(self):
        pb = self.problem
        pb.w.x.array[:] = pb.w_n.x.array
        pb.w.x.scatter_forward()
        if pb.state is not None:
            pb.state.rollback()

    def _predict(self, dt: float) -> None:
        """Initial guess: linear extrapolation of the last two accepted solutions, then one
        local update with it, so the first solve starts close to the converged state."""
        pb = self.problem
        if self._w_prev is not None and self._dt_prev:
            pb.w.x.array[:] = pb.w_n.x.array + (dt / self._dt_prev) * (
                pb.w_n.x.array - self._w_prev
            )
            pb.w.x.scatter_forward()
            if pb.return_map is not None:
                t0 = time.perf_counter()
                self._return_map_its += _return_map_iterations(pb.return_map.update())
                self.timings["return_map"] += time.perf_counter() - t0

    def try_step(self, t_new: float, dt: float):
        """Solve one step; returns (snes_iterations, stagger_passes) or raises."""
        pb = self.problem
        pb.forms.set_time(t_new, dt)
        pb.dirichlet.update(t_new)
        self._solves, self._return_map_its = [], 0
        self._predict(dt)
        total_its = 0
        passes = 0
        jac0 = pb.solver.timings.jacobian_calls

        def stale() -> int:
            # passes after the first may start on the last factors if they are this
            # attempt's (so that a restart from a checkpoint takes the same path)
            return pb.stale_iterations if pb.solver.timings.jacobian_calls > jac0 else 0
        # inexact passes (stagger_forcing): each pass reduces the residual by the factor
        # stagger_forcing only, down to the step's own tolerance (the SNES tolerances
        # relative to the first pass's initial residual), which the last pass must meet
        forcing = pb.stagger_forcing if pb.return_map is not None else None
        tight = None
        for passes in range(1, pb.max_stagger + 1):
            if self.interrupt is not None and self.interrupt():
                raise StepInterrupted(f"step interrupted in pass {passes}")
            if forcing is None:
                res = pb.solver.solve(stale=stale())
            else:
                res = pb.solver.solve(rtol=forcing, atol=tight, stale=stale())
                if tight is None:
                    rtol, atol = pb.solver.tolerances
                    tight = max(atol, rtol * res.residual_norms[0])
            total_its += res.iterations
            self._solves.append(res.iterations)
            if pb.return_map is None:
                break
            t0 = time.perf_counter()
            before = pb.state.snapshot()
            stats = pb.return_map.update()
            self._return_map_its += _return_map_iterations(stats)
            if stats.change >= pb.stagger_tol:
                self._aitken.relax(before, passes)
            self.timings["return_map"] += time.perf_counter() - t0
            if stats.change < pb.stagger_tol:
                if forcing is not None and res.residual_norms[-1] > tight:
                    final = pb.solver.solve(rtol=0.0, atol=tight, stale=stale()).iterations
                    total_its += final
                    self._solves.append(final)
                break
        else:
            raise SolverError(
                f"staggered scheme: internal variables still change by {stats.change:.3e} "
                f"after {pb.max_stagger} passes"
            )
        return total_its, passes

    def _damaged_share(self) -> float:
        """Share of all quadrature points (every rank) with d >= DAMAGED d_cri."""
        st = self.problem.state
        if st is None or "d" not in st.current:
            return 0.0
        lay = st.layout
        n = lay.num_owned_cells * lay.points_per_cell
        limit = DAMAGED * self.problem.model.critical_damage
        counts = np.array([np.count_nonzero(st.get("d")[:n] >= limit), n], dtype=np.int64)
        damaged, total = self.comm.allreduce(counts, op=MPI.SUM)
        return float(damaged) / max(int(total), 1)

    def _counters(self) -> dict:
        """Cumulative times of STEP_PARTS so far (s), and the Jacobian assemblies (one per
        Newton iteration)."""
        t = self.problem.solver.timings
        return {"residual": t.residual, "jacobian": t.jacobian, "linear_solve": t.linear_solve,
                "return_map": self.timings["return_map"], "newton": t.jacobian_calls}

    def _damage_increment(self) -> float:
        """max(d - d_n) over all points and ranks of the current (unaccepted) step."""
        st = self.problem.state
        if st is None or "d" not in st.current:
            return 0.0
        lay = st.layout
        n = lay.num_owned_cells * lay.points_per_cell
        d = st.get("d")[:n] - st.get("d", committed=True)[:n]
        return self.comm.allreduce(float(np.max(d, initial=0.0)), op=MPI.MAX)

    def accept(self, step, t, dt, its, passes, wall, attempt=None):
        """Commit the step and record it; ``attempt``: the :class:`_Attempt` that solved it
        (rejected attempts, solves, return-map iterations, time parts)."""
        pb = self.problem
        share = self._damaged_share()
        if pb.state is not None:
            pb.state.commit()
        self._w_prev = pb.w_n.x.array.copy()
        self._dt_prev = dt
        pb.w_n.x.array[:] = pb.w.x.array
        pb.w_n.x.scatter_forward()
        rec = StepRecord(step, t, dt, self._loaded_displacement(t), pb.reaction_force(), its,
                         passes, wall, damaged_share=share)
        if attempt is not None:
            rec.rejected_attempts = attempt.rejected
            rec.rejected_time = attempt.rejected_time
            rec.rejected_iterations = attempt.rejected_iterations
            rec.return_map_iterations = attempt.return_map_iterations
            rec.jacobians = attempt.jacobians
            rec.solve_iterations = list(attempt.solves)
            rec.timings = dict(attempt.parts)
        if np.isfinite(rec.force) and pb.reference_tol > 0:
            scale = max(pb.solver.reference, abs(rec.force) / pb.thickness)
            pb.solver.set_reference(scale, pb.reference_tol)
        self.records.append(rec)
        if self._history is not None:
            self._history.write(vars(rec))
        if self._fields is not None and step % self.output.every == 0:
            t0 = time.perf_counter()
            self._fields.write(t)
            self.timings["output"] += time.perf_counter() - t0
        if self.on_step is not None:
            self.on_step(self, rec)
        if self.comm.rank == 0:
            log.info("step %d t=%.4g dt=%.3g u=%.4g F=%.5g its=%d passes=%d (%.2fs)", step, t,
                     dt, rec.displacement, rec.force, its, passes, wall)
        return rec

    # ------------------------------------------------------------------ loop state
    def state_dict(self) -> dict:
        """Everything the loop needs to continue exactly from the last accepted step:
        ``fields`` (this rank's local arrays: the mixed solution and its last two accepted
        values, every internal variable current and committed, point-major) and ``loop``
        (t, dt, step, the convergence-test reference, the step records; the same on every
        rank). ``clot_fenicsx.checkpoint`` writes it; :meth:`load_state_dict` restores it.
        Call between steps only."""
        pb = self.problem
        fields = {"w": pb.w.x.array.copy(), "w_n": pb.w_n.x.array.copy()}
        if self._w_prev is not None:
            fields["w_prev"] = self._w_prev.copy()
        if pb.state is not None:
            for name in pb.state.current:
                fields[f"current/{name}"] = pb.state.get(name)
                fields[f"committed/{name}"] = pb.state.get(name, committed=True)
        loop = {"t": self.t, "dt": self.dt, "step": self.step, "dt_prev": self._dt_prev,
                "reference": pb.solver.reference, "reference_tol": pb.solver.reference_tol,
                "records": [dataclasses.asdict(r) for r in self.records],
                "segment": self.segment}
        return {"fields": fields, "loop": loop}

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` (fields as local arrays of this rank); the history file
        is rewritten with the restored rows and fields continue in a new XDMF part."""
        pb = self.problem
        a, loop = state["fields"], state["loop"]
        names = [] if pb.state is None else list(pb.state.current)
        expected = {"w", "w_n"} | {f"{k}/{n}" for k in ("current", "committed") for n in names}
        missing = sorted(expected - set(a))
        if missing:
            raise SimulationError(f"checkpoint holds no {missing}: not a checkpoint of this "
                                  "problem")
        for key in ("w", "w_n"):
            f = getattr(pb, key)
            f.x.array[:] = a[key]
        for name in names:
            pb.state.set(name, a[f"current/{name}"])
            pb.state.layout.set(pb.state.committed[name], pb.state.specs[name].shape,
                                a[f"committed/{name}"])
        self._w_prev = a["w_prev"].copy() if "w_prev" in a else None
        self._dt_prev = loop["dt_prev"]
        pb.solver.set_reference(loop["reference"], loop["reference_tol"])
        self.t, self.dt, self.step = loop["t"], loop["dt"], loop["step"]
        self.records = [StepRecord(**r) for r in loop["records"]]
        self.segment = loop["segment"] + 1
        self._open_output(rows=self.records)

    # ------------------------------------------------------------------ the loop
    def run(self, stop=None) -> list[StepRecord]:
        """Step from the current loop state (t = 0, or a restored :meth:`state_dict`) to
        ``t_end``. ``stop(simulation, record) -> str | None`` is asked after every accepted
        step: a string ends the run there with that :attr:`status` (e.g. "separated");
        otherwise the status is "completed" at t_end. Raises :class:`SimulationError` when a
        step fails after all cut-backs (everything accepted before stays written)."""
        st = self.stepping
        # each step may be cut max_cutbacks times from where it started, so that dt can keep
        # shrinking over several steps (a running crack); never below dt_min (default: 1e-6
        # of the first dt)
        dt_min = st.dt_min or st.dt * 1e-6
        self.status = "running"
        try:
            breaks = sorted({float(bt) for c in self.problem.dirichlet.conditions
                             if getattr(c, "path", None) for bt, _ in c.path})
            while self.t < st.t_end * (1 - 1e-12):
                t, step = self.t, self.step
                dt_try = min(self.dt, st.t_end - t)
                # land exactly on the kinks of piecewise-linear load paths
                nxt = [bt for bt in breaks if bt > t * (1 + 1e-12) + 1e-15]
                if nxt and t + dt_try > nxt[0]:
                    dt_try = nxt[0] - t
                try:
                    attempt = self._attempt_step(t, dt_try, step, dt_min)
                except StepInterrupted:
                    self._restore()
                    self.status = "interrupted"
                    return self.records
                a = attempt
                self.cutbacks += a.cut
                step += 1
                t += a.dt
                dt = self._next_dt(a.dt, a.its, a.passes, a.dd, easy=a.rejected == 0,
                                   dt_min=dt_min)
                if a.repeats and self.comm.rank == 0:
                    log.info("step %d: accepted with damage increment %.3g", step, a.dd)
                # the loop state is that of the accepted step before anyone looks at it
                self.t, self.dt, self.step = t, dt, step
                rec = self.accept(step, t, a.dt, a.its, a.passes, time.perf_counter() - a.t0,
                                  attempt=a)
                if stop is not None:
                    why = stop(self, rec)
                    if why:
                        self.status = why
                        return self.records
            self.status = "completed"
        finally:
            self.close()
        return self.records

    def _attempt_step(self, t, dt_try, step, dt_min):
        """Solve the step from t, cutting dt after a failure (at most ``max_cutbacks`` times,
        never below ``dt_min``) and repeating it with a smaller dt while the damage increment
        exceeds its limit. Returns the accepted :class:`_Attempt`; raises
        :class:`SimulationError` (state rolled back to t) when the step cannot be solved,
        and lets :class:`StepInterrupted` through."""
        st = self.stepping
        cut = 0  # failures of this step
        repeats = 0  # repetitions for a too large damage increment
        rejected_time = 0.0
        first = self._counters()
        while True:
            t0 = time.perf_counter()
            c0 = self._counters()
            try:
                its, passes = self.try_step(t + dt_try, dt_try)
            except (SolverError, ReturnMapError) as err:
                cut += 1
                if cut > st.max_cutbacks or dt_try / 2 < dt_min * (1 - 1e-12):
                    # where and how the last iterate failed, before the roll-back
                    where = failure_summary(self.problem)
                    self._restore()
                    self.status = "failed"
                    raise SimulationError(
                        f"step {step + 1} at t = {t + dt_try:.6g} s (load-point "
                        f"displacement {self._loaded_displacement(t + dt_try):.6g}) "
                        f"failed after {cut - 1} time-step cut-backs "
                        f"(dt = {dt_try:.3g} s): {err}; {where}. The results up to "
                        f"t = {t:.6g} s (step {step}) are kept"
                    ) from err
                self._restore()
                if self.comm.rank == 0:
                    log.warning("step %d: %s; cutting dt to %.3g", step + 1, err, dt_try / 2)
                dt_try /= 2
                rejected_time += time.perf_counter() - t0
                continue
            dd = self._damage_increment()
            lim = st.damage_increment
            if (lim is not None and dd > lim and dt_try / 2 >= dt_min
                    and repeats < MAX_DAMAGE_REPEATS):
                # too much damage in one step: repeat it with a smaller dt
                self._restore()
                repeats += 1
                new = dt_try * max(0.25, 0.8 * lim / dd)
                if self.comm.rank == 0:
                    log.info("step %d: damage increment %.3g > %.3g; dt %.3g -> %.3g",
                             step + 1, dd, lim, dt_try, new)
                dt_try = new
                rejected_time += time.perf_counter() - t0
                continue
            c1 = self._counters()
            return _Attempt(its, passes, dd, dt_try, cut, repeats, t0, rejected_time,
                            c0["newton"] - first["newton"], list(self._solves),
                            self._return_map_its, {k: c1[k] - c0[k] for k in STEP_PARTS},
                            c1["newton"] - c0["newton"])

    def _next_dt(self, dt_try, its, passes, dd, *, easy: bool, dt_min: float) -> float:
        """The next step's dt: grown by ``growth`` (up to dt_max) after an easy step (no
        cut-back or repeat, at most ``easy_iterations`` SNES iterations per pass), else kept;
        aimed at 0.8 x the damage-increment limit (damage increments scale ~ dt)."""
        st = self.stepping
        dt = dt_try
        if easy and its <= st.easy_iterations * passes:
            dt = min(dt_try * st.growth, st.dt_max or st.dt)
        if st.damage_increment is not None and dd > 0:
            dt = min(dt, max(dt_try * 0.8 * st.damage_increment / dd, dt_min))
        return dt

    def close(self):
        if self._history is not None:
            self._history.close()
            self._history = None
        if self._fields is not None:
            self._fields.close()
            self.final_fields = self._fields.fields()
            self._fields = None

    def history(self) -> dict:
        keys = ["step", "t", "dt", "displacement", "force", "snes_iterations", "stagger_passes"]
        return {k: np.array([getattr(r, k) for r in self.records]) for k in keys}


__all__ = ["CoupledProblem", "Simulation", "TimeStepping", "OutputOptions", "StepRecord",
           "SimulationError", "StepInterrupted"]
