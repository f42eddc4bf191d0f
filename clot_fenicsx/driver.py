"""The case driver: :class:`CaseRun` runs one :class:`~clot_fenicsx.cases.Case` through
:class:`~clot_fenicsx.simulation.Simulation` with its curve, snapshots, stop tests, crack
measures, progress lines and checkpoints (docs/run.md).

It is the only driver of the time loop: ``clot-fenicsx run CASE.toml`` builds one case from
a case file (``clot_fenicsx.casefile``), and every paper demo (``clot_fenicsx.studies``) is a
list of cases plus its analysis. Collective (call on every rank); only rank 0 writes files.
"""

from __future__ import annotations

import json
import logging
import math
import re
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from .cases import (
    SEPARATION_FORCE,
    Case,
    CaseResult,
    separation_measures,
    write_curve,
)
from .postprocess import peak

__all__ = ["CaseRun", "case_fingerprint", "run_case"]

log = logging.getLogger("clot_fenicsx.studies")


def _sanitize(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower()


class CaseRun:
    """One case driven through :class:`~clot_fenicsx.simulation.Simulation` (collective).

    After every accepted step (:meth:`after_step`, the simulation's ``stop`` callback): the
    curve row (load, force, max damage, probes, crack measures), field snapshots at the
    requested load levels and at the force maximum, the stop tests (``u_stop``, force drop,
    separation), a progress line and, when due, a checkpoint. :meth:`run` returns the
    :class:`CaseResult` and writes the curve and snapshots.

    Output layout: ``flat`` (``clot-fenicsx run``): ``out/history.csv``, ``fields.xdmf``,
    ``curve.csv``, ``snapshots/*.npz``, ``checkpoint/``; otherwise (demos)
    ``out/cases/<name>/`` (history, fields, checkpoint), ``out/curves/<name>.csv``,
    ``out/snapshots/<name>_*.npz``.

    ``checkpoint``: a :class:`~clot_fenicsx.checkpoint.CheckpointPolicy` (None: none);
    ``resume``: continue from the case's latest checkpoint; ``fingerprint``: extra entries
    that must match on resume (e.g. the case file's hash); ``metadata``: written above the
    history's columns and into the checkpoint; ``progress``: a
    :class:`~clot_fenicsx.progress.Progress` options dict (``interval``, ``every_step``) or
    None (no progress lines).
    """

    def __init__(self, case: Case, out, comm=None, prefix: str = "study_", *,
                 flat: bool = False, checkpoint=None, resume: bool = False,
                 fingerprint: dict | None = None, metadata: dict | None = None,
                 progress: dict | None = None):
        self.case = case
        self.out = Path(out)
        self.comm = comm or MPI.COMM_WORLD
        self.prefix = prefix
        self.flat = flat
        self.policy = checkpoint
        self.resume = resume
        self.extra_fingerprint = dict(fingerprint or {})
        self.metadata = dict(metadata or {})
        self.progress_options = progress
        self.case_dir = self.out if flat else self.out / "cases" / case.name
        # state of the case (checkpointed with the simulation's)
        self.curve: dict[str, list] = {}
        self.fmax = -math.inf
        self.next_level = 0
        self.snaps: list = []  # (level, FieldSnapshot on rank 0 / None)
        self.peak_snap = None
        self.elapsed = (0.0, 0.0)  # wall and CPU seconds of earlier segments (resumed runs)
        self.checkpoints: list = []  # (seconds, bytes) of the checkpoints written

    # ------------------------------------------------------------------ paths
    def curve_path(self) -> Path:
        if self.flat:
            return self.out / "curve.csv"
        return self.out / "curves" / f"{self.case.name}.csv"

    def snapshot_path(self, suffix: str) -> Path:
        name = suffix if self.flat else f"{self.case.name}_{suffix}"
        return self.out / "snapshots" / f"{name}.npz"

    # ------------------------------------------------------------------ set-up
    def _build(self):
        from .crack import CrackMonitor
        from .field_plots import SnapshotProbe
        from .simulation import CoupledProblem

        case, comm = self.case, self.comm
        self.specimen = specimen = case.specimen(comm)
        self.model = model = case.model()
        self.setup = setup = case.setup(specimen, model)
        self.problem = problem = CoupledProblem(
            specimen.mesh, specimen.facet_tags, specimen.boundary_groups, model,
            setup.conditions, thickness=specimen.thickness, reaction=setup.reaction,
            extra_terms=setup.extra_terms, prefix=f"{self.prefix}{_sanitize(case.name)}_",
            petsc_options=case.petsc_options, **case.problem_options)
        self.probes = {}
        for key, spec in setup.probes.items():
            if callable(spec):
                self.probes[key] = (lambda f: (lambda t: f(problem, t)))(spec)
            else:
                self.probes[key] = (lambda g, c: (lambda t: problem.reaction_of(g, c)))(*spec)
        self.snap = SnapshotProbe(problem)
        self.crack = CrackMonitor(problem, model.critical_damage, origin=setup.origin,
                                  sites=setup.sites, zone=setup.crack_zone,
                                  diffusivity=setup.diffusivity, mirror=setup.mirror,
                                  across=max(10.0 * model.nonlocal_length, 1.0))
        self.dofs = problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs
        self.cells = specimen.num_cells_global()
        self.n_owned_q = problem.layout.num_owned_cells * problem.layout.points_per_cell
        self.curve = {k: [] for k in ("step", "t", "u", "F", "d_max", *self.probes,
                                      *self.crack.columns)}
        self.levels = sorted(case.snapshots)
        self.stepping = case.time_stepping()
        self.fingerprint = case_fingerprint(case, model, specimen, self.extra_fingerprint)

    # ------------------------------------------------------------------ after each step
    def after_step(self, sim, rec) -> str | None:
        """The simulation's ``stop`` callback: record, snapshot, test the stops, report."""
        case, comm, problem = self.case, self.comm, self.problem
        st = problem.state
        d = st.current["d"].x.array[: self.n_owned_q] if st is not None else np.zeros(1)
        dmax = comm.allreduce(float(np.max(d, initial=0.0)), op=MPI.MAX)
        row = {"step": rec.step, "t": rec.t, "u": rec.displacement, "F": rec.force,
               "d_max": dmax}
        row.update({k: float(f(rec.t)) for k, f in self.probes.items()})
        row.update(self.crack(rec.t, rec.displacement))
        for k, v in row.items():
            self.curve[k].append(v)
        label = f"u = {rec.displacement:.3g} mm"
        while (self.next_level < len(self.levels)
               and rec.displacement >= self.levels[self.next_level] * (1 - 1e-9)):
            level = self.levels[self.next_level]
            s = self.snap.take(rec.t, rec.displacement,
                               f"u = {rec.displacement:.3g} mm (level {level:.3g})")
            self.snaps.append((level, s))
            self.next_level += 1
        if abs(rec.force) > self.fmax:
            self.fmax = abs(rec.force)
            if case.snapshot_peak:
                self.peak_snap = self.snap.take(rec.t, rec.displacement, f"peak: {label}")
        if self.reporter is not None:
            self.reporter.step(rec, dmax, sim.dt)
        status = self._stop_test(rec, label)
        if status is None and self.checkpointer is not None:
            self.checkpointer.after_step(rec.step, lambda: self.state_dict(sim))
        return status

    def _stop_test(self, rec, label) -> str | None:
        case = self.case
        if case.u_stop is not None and abs(rec.displacement) >= case.u_stop * (1 - 1e-12):
            return "completed"
        if case.stop_drop is not None and self.fmax > 0:
            if abs(rec.force) < (1.0 - case.stop_drop) * self.fmax:
                return "stopped after the peak"
        sep = self.setup.separation
        if (case.stop_at_separation and sep is not None and self.fmax > 0
                and abs(rec.force) < SEPARATION_FORCE * self.fmax):
            # the force test passed: is the band connected? (snapshot gathered on rank 0)
            s = self.snap.take(rec.t, rec.displacement, f"separated: {label}")
            band = False
            if self.comm.rank == 0:
                band = separation_measures([self.fmax, rec.force], s, *sep,
                                           d_cri=self.model.critical_damage)["crack_band_connected"]
            if self.comm.bcast(band, root=0):
                return "separated"
        return None

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self, sim) -> dict:
        """The checkpoint of the simulation and of the case (``clot_fenicsx.checkpoint``)."""
        tr = self.crack.tracker
        wall = self.elapsed[0] + time.perf_counter() - self._t_start
        cpu = self.elapsed[1] + time.process_time() - self._cpu_start
        s = sim.state_dict()
        case = {"curve": self.curve, "fmax": self.fmax, "next_level": self.next_level,
                "snaps": self.snaps, "peak_snap": self.peak_snap, "elapsed": (wall, cpu),
                "crack": {k: getattr(tr, k) for k in _TRACKER_STATE}}
        return {"fields": s["fields"], "keys": self.keys, "t": sim.t,
                "driver": {"loop": s["loop"], "case": case}}

    def load_state_dict(self, case: dict) -> None:
        """Restore the case part of :meth:`state_dict` (after the simulation's)."""
        self.curve = case["curve"]
        self.fmax, self.next_level = case["fmax"], case["next_level"]
        self.snaps, self.peak_snap = case["snaps"], case["peak_snap"]
        self.elapsed = tuple(case["elapsed"])
        tr = self.crack.tracker
        for k, v in case["crack"].items():
            setattr(tr, k, v)
        # this rank's points: the damage of the last accepted step
        st = self.problem.state
        if st is not None and "d" in st.current:
            tr._d_prev = st.get("d")[: self.n_owned_q].reshape(-1).copy()

    # ------------------------------------------------------------------ run
    def run(self) -> CaseResult:
        from .checkpoint import Checkpointer, PositionKeys, read_checkpoint
        from .progress import Progress
        from .simulation import OutputOptions, Simulation, SimulationError

        case, comm = self.case, self.comm
        self._t_start = time.perf_counter()
        self._cpu_start = time.process_time()
        self._build()
        restart, resumed = None, None
        self.keys = PositionKeys(self.problem) if (self.resume or self.policy) else None
        if self.resume:
            fields, driver, _ = read_checkpoint(self.case_dir, comm, self.fingerprint, self.keys)
            restart = {"fields": fields, "loop": driver["loop"]}
            resumed = driver["case"]
        elif case.snapshot_initial:
            self.snaps.append((0.0, self.snap.take(0.0, 0.0, "initial state")))
        self.checkpointer = None
        if self.policy is not None:
            self.checkpointer = Checkpointer(self.case_dir, comm, self.policy, self.fingerprint,
                                             self.metadata)
        self.reporter = None
        if self.progress_options is not None:
            early = (case.stop_at_separation or case.stop_drop is not None
                     or case.u_stop is not None)
            self.reporter = Progress(case.name, self.stepping.t_end, comm, stops_early=early,
                                     **self.progress_options)
        output = OutputOptions(directory=str(self.case_dir), every=case.every,
                               metadata=self.metadata or None, fields=case.output_fields)
        sim = Simulation(self.problem, self.stepping, output, restart=restart)
        if resumed is not None:
            self.load_state_dict(resumed)
        if comm.rank == 0:
            length = self.model.nonlocal_length
            log.info("case %s: %d cells, %d dofs, h_min %.3g mm, c_d0/beta_d %.4g mm^2 "
                     "(l = %.3g mm)%s", case.name, self.cells, self.dofs,
                     self.specimen.sizes.h_min, length**2, length,
                     f", resumed at step {sim.step}" if restart else "")
        if self.reporter is not None:
            self.reporter.start(sim.t, sim.step)
        status, failure = "completed", None
        try:
            if self.checkpointer is not None:
                with self.checkpointer:
                    if self.policy.on_signal:
                        sim.interrupt = self.checkpointer.signalled
                    sim.run(stop=self.after_step)
                    if sim.status == "interrupted":  # a signal during a step
                        self.checkpointer.interrupted(sim.step, lambda: self.state_dict(sim))
            else:
                sim.run(stop=self.after_step)
            status = sim.status
        except SimulationError as err:
            status, failure = "solver failed", str(err)[:1500]
            if comm.rank == 0:
                log.warning("case %s: %s", case.name, failure[:300])
        finally:
            sim.close()
            if self.checkpointer is not None:
                self.checkpoints = list(self.checkpointer.written)
        if self.reporter is not None:
            self.reporter.finish(status, sim.step, sim.t)
        return self._result(sim, status, failure)

    def _result(self, sim, status, failure) -> CaseResult:
        case, comm = self.case, self.comm
        #: the simulation's step records (clot_fenicsx.simulation.StepRecord), every rank
        self.records = recs = sim.records
        last = self.snap.take(recs[-1].t if recs else 0.0, recs[-1].displacement if recs else 0.0,
                              f"last: u = {recs[-1].displacement:.3g} mm" if recs else "rest")
        wall = self.elapsed[0] + time.perf_counter() - self._t_start
        cpu = self.elapsed[1] + comm.allreduce(time.process_time() - self._cpu_start,
                                               op=MPI.MAX)
        arrays = {k: np.asarray(v, dtype=float) for k, v in self.curve.items()}
        pk = peak(arrays["u"], arrays["F"]) if len(arrays["u"]) else None
        sizes = self.specimen.sizes
        # the snapshots were gathered on rank 0: share them, so that every rank computes the
        # same numbers from them (band widths, crack angles) and returns the same summary
        snaps, peak_snap, last = comm.bcast((self.snaps, self.peak_snap, last), root=0)
        meta = dict(case.meta)
        if self.setup.separation is not None and len(arrays["F"]):
            meta.update(separation_measures(arrays["F"], last, *self.setup.separation,
                                            d_cri=self.model.critical_damage))
        meta.update(self.crack.summary(last))
        if self.checkpoints:
            meta["checkpoints"] = {"count": len(self.checkpoints),
                                   "seconds_each": max(s for s, _ in self.checkpoints),
                                   "bytes_each": max(b for _, b in self.checkpoints)}
        result = CaseResult(
            name=case.name, label=case.label, curve=arrays, peak=pk, status=status,
            failure=failure, wall_time=wall, cpu_time=cpu, steps=len(recs), cells=self.cells,
            dofs=self.dofs, h_min=sizes.h_min, h_max=sizes.h_max,
            params=self.model.parameter_dict(), meta=meta, snapshots=[s for _, s in snaps],
            peak_snapshot=peak_snap,
            last_snapshot=last, window=self.setup.window, specimen=self.specimen)
        if comm.rank == 0:
            write_curve(self.curve_path(), arrays)
            for i, (lev, s) in enumerate(snaps):
                s.save(self.snapshot_path(f"{i}_u{lev:g}"))
            if peak_snap is not None:
                peak_snap.save(self.snapshot_path("peak"))
            last.save(self.snapshot_path("last"))
            msg = (f"case {case.name}: {status}, {len(recs)} steps, {wall:.1f} s"
                   + (f", peak {pk.force:.4g} N at u = {pk.displacement:.4g} mm "
                      f"({'passed' if pk.passed else 'not passed'})" if pk else ""))
            log.info(msg)
        self.problem.solver.destroy()
        return result


#: the attributes of CrackTracker that change from step to step (checkpointed)
_TRACKER_STATE = ("time", "displacement", "tips", "curve", "initiation")


def _version() -> str:
    from . import __version__

    return __version__


def case_fingerprint(case: Case, model, specimen, extra: dict | None = None) -> dict:
    """What a checkpoint (or a finished case's record) must match to be continued (or
    reused): the case name, the parameter set, the mesh (on any partition), the time
    stepping, the package version, and ``extra`` entries. Collective (the mesh hash)."""
    from .checkpoint import mesh_fingerprint, text_hash

    params_text = json.dumps(model.parameter_dict(), sort_keys=True, default=str)
    return {"case": case.name, "parameters": text_hash(params_text),
            "mesh": mesh_fingerprint(specimen.mesh),
            "stepping": repr(case.time_stepping()), "version": _version(), **(extra or {})}


def run_case(case: Case, out: Path, comm=None, prefix: str = "study_", **options) -> CaseResult:
    """Run one case (:class:`CaseRun`; ``options`` as its keywords). Collective."""
    return CaseRun(case, out, comm, prefix, **options).run()
