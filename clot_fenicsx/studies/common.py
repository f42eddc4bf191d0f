r"""Shared machinery of the paper demos: run a case, collect curves and fields, write outputs.

A demo (``clot-fenicsx demo NAME``) is a :class:`Study`: a list of :class:`Case`\ s (one
specimen, parameter set, boundary conditions and load range each), run one after the other on
the same communicator, and a report. Output folder layout (``results/NAME`` by default)::

    summary.json            numbers: peak force, critical displacement, band width, crack
                            angle, crack measures (clot_fenicsx.crack), wall time, ranks, mesh
                            sizes, parameters, status of each case
    report.md               figures and numbers next to the paper's statements
    curves/<case>.csv       t, displacement(s), force(s), max damage, crack tip and length,
                            dissipated energy per accepted step
    figures/*.png           matplotlib curves, pyvista contour plots
    cases/<case>/           history.csv and fields.xdmf (every ``every`` steps) of the time loop
    snapshots/<case>_*.npz  fields gathered at chosen load levels (postprocess.FieldSnapshot)

A case ends when the load reaches ``u_end``, when the force has dropped by ``stop_drop``
below its maximum, or when the solver fails (then the curve up to the last accepted step is
kept and the failure is recorded in the summary; nothing is hidden).

Everything is collective (call on every rank); only rank 0 writes files and plots.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mpi4py import MPI

from ..postprocess import FieldSnapshot, Peak, peak

__all__ = [
    "Case",
    "CaseResult",
    "CaseSetup",
    "Claim",
    "Study",
    "fracture_regularisation",
    "length_scale",
    "load_results",
    "model_parameters",
    "plot_curves",
    "run_case",
]

log = logging.getLogger("clot_fenicsx.studies")


def fracture_regularisation() -> dict | None:
    """The parameter overrides that let the solver continue past the force maximum
    (``clot_fenicsx.parameters.FRACTURE_REGULARISATION``: viscous damage, residual stiffness;
    not in the paper), or None if this version of the package has none."""
    from .. import parameters

    reg = getattr(parameters, "FRACTURE_REGULARISATION", None)
    return dict(reg) if reg else None


#: Load-point speed (mm/s) for which FRACTURE_REGULARISATION's tau_d was chosen (the notched
#: strip of docs/parameters.md, "Loading past the peak force": 0.1 s at 0.5 mm/s).
REGULARISATION_REFERENCE_RATE = 0.5


def model_parameters(params, regularise: bool = True, rate: float | None = None):
    """``params`` with :func:`fracture_regularisation` applied when ``regularise`` (and
    available); the paper's rate-independent law otherwise.

    With ``rate`` (load-point speed, mm/s) the damage relaxation time is scaled to the same
    load-point travel per relaxation time as the reference, tau_d = tau_d,ref x 0.5 mm/s / rate
    (0.05 mm): small against the time to the peak at every rate (the rule of
    docs/parameters.md), and the same lag in displacement for every rate of a rate study, so
    that the regularisation does not bias the comparison between rates."""
    reg = fracture_regularisation() if regularise else None
    if not reg:
        return params
    if rate is not None and "tau_d" in reg and reg["tau_d"] > 0:
        reg["tau_d"] = reg["tau_d"] * REGULARISATION_REFERENCE_RATE / rate
    return params.with_overrides(reg)


def length_scale(cd0_over_beta: float) -> float:
    """Nonlocal length l = sqrt(c_d0/beta_d) (mm)."""
    return math.sqrt(cd0_over_beta)


# --------------------------------------------------------------------------- cases

@dataclass
class CaseSetup:
    """What a case's ``setup`` returns for its specimen and model.

    conditions: boundary conditions (clot_fenicsx.boundary); extra_terms: e.g. rigid pins;
    reaction: CoupledProblem's ``reaction`` (None: first moving Displacement, or a pin);
    probes: extra curve columns, name -> (group, component) of a reaction (N, from
        ``CoupledProblem.reaction_of``) or a callable ``f(problem, t) -> float`` (e.g. a
        prescribed displacement);
    window: (x_min, x_max, y_min, y_max) of the zoomed contour plots;
    separation: (source, target) predicates on (N, 2) reference coordinates (crack origin,
        opposite free edge) for the ``separated`` measure (None: not measured);
    crack measures (``clot_fenicsx.crack``, docs/fracture.md "Measures"):
    origin: (x, y) crack origin of the tip and crack length (None: the initiation point);
    sites: name -> predicate on (N, 2) reference coordinates, the initiation-site labels;
    crack_zone: predicate on (N, 2) coordinates, where the crack tip may lie (None: anywhere);
    diffusivity: D (mm^2/s) of the transport length D / V_c (None: not computed);
    mirror: the crack runs on a symmetry line of the model (the wake band width is twice the
        half-width measured on the mesh).
    """

    conditions: list
    extra_terms: list = field(default_factory=list)
    reaction: object = None
    probes: dict = field(default_factory=dict)
    window: tuple | None = None
    separation: tuple | None = None
    origin: tuple | None = None
    sites: dict = field(default_factory=dict)
    crack_zone: Callable | None = None
    diffusivity: float | None = None
    mirror: bool = False


@dataclass
class Case:
    """One simulation of a study.

    Attributes:
        name: short id (file names); label: legend text.
        specimen: ``f(comm) -> meshes.Specimen``.
        params: ClotParameters.
        setup: ``f(specimen, model) -> CaseSetup``.
        rate: speed of the loaded displacement (mm/s): time = displacement / rate.
        u_end: last load-point displacement (mm).
        du, du_max: first and largest displacement increment (mm).
        stop_drop: stop once the force is this fraction below its maximum (None: never).
        stop_at_separation: stop once the specimen has separated (force below
            SEPARATION_FORCE of its maximum and the crack band connecting the setup's
            ``separation`` source and target; status "separated").
        snapshots: load-point displacements (mm) at which the fields are gathered (the first
            accepted step at or beyond each level).
        snapshot_peak: also keep the fields at the step of maximum force.
        snapshot_initial: also keep the fields of the initial state (first of ``snapshots``).
        every: write fields.xdmf every N accepted steps (0: never).
        max_cutbacks: time-step halvings before a step counts as failed.
        growth: factor of the time step after an easy step.
        damage_increment: largest damage increment per step (None: no limit; ``TimeStepping``).
        petsc_options: SNES/KSP options of the case (e.g. ``{"snes_max_it": 15}``).
        problem_options: further CoupledProblem keywords (e.g. ``{"stagger_tol": 1e-6}``).
        meta: extra entries for summary.json.
    """

    name: str
    label: str
    specimen: Callable
    params: object
    setup: Callable
    rate: float
    u_end: float
    du: float
    du_max: float | None = None
    stop_drop: float | None = 0.3
    stop_at_separation: bool = False
    snapshots: tuple = ()
    snapshot_peak: bool = True
    snapshot_initial: bool = False
    every: int = 5
    max_cutbacks: int = 6
    growth: float = 1.5
    damage_increment: float | None = None
    petsc_options: dict | None = None
    problem_options: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)


@dataclass
class CaseResult:
    """Outcome of :func:`run_case` (the same on every rank, snapshots included)."""

    name: str
    label: str
    curve: dict
    peak: Peak | None
    # "completed" | "stopped after the peak" | "separated" | "solver failed" | "error"
    status: str
    failure: str | None
    wall_time: float
    cpu_time: float  # CPU seconds of the busiest rank (insensitive to other jobs)
    steps: int
    cells: int
    dofs: int
    h_min: float
    h_max: float
    params: dict
    meta: dict
    snapshots: list = field(default_factory=list)  # FieldSnapshot at the requested levels
    peak_snapshot: FieldSnapshot | None = None
    last_snapshot: FieldSnapshot | None = None
    window: tuple | None = None
    specimen: object = None

    def summary(self) -> dict:
        out = {
            "label": self.label,
            "status": self.status,
            "failure": self.failure,
            "steps": self.steps,
            "wall_time_s": round(self.wall_time, 2),
            "cpu_time_s": round(self.cpu_time, 2),
            "cells": self.cells,
            "dofs": self.dofs,
            "h_min_mm": self.h_min,
            "h_max_mm": self.h_max,
            "last_displacement_mm": float(self.curve["u"][-1]) if len(self.curve["u"]) else 0.0,
            "max_damage": float(np.max(self.curve["d_max"])) if len(self.curve["d_max"]) else 0.0,
            # how far down the softening branch the case got: last force / largest force
            "force_end_over_max": (float(abs(self.curve["F"][-1]) / np.max(np.abs(self.curve["F"])))
                                   if len(self.curve["F"]) and np.max(np.abs(self.curve["F"])) > 0
                                   else None),
        }
        if self.peak is not None:
            out["peak_force_N"] = self.peak.force
            out["critical_displacement_mm"] = self.peak.displacement
            out["peak_passed"] = self.peak.passed
            out["drop_after_peak"] = self.peak.drop
        out.update(self.meta)
        out["parameters"] = self.params
        return out


class _Stop(Exception):
    """Raised from the step hook to end a case early (after the peak, or separated)."""

    def __init__(self, status: str = "stopped after the peak"):
        super().__init__(status)
        self.status = status


def _sanitize(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", name).strip("_").lower()


def run_case(case: Case, out: Path, comm=None, prefix: str = "study_") -> CaseResult:
    """Run one case; write ``curves/<name>.csv``, ``cases/<name>/`` and snapshots. Collective."""
    from ..constitutive import ClotModel
    from ..crack import CrackMonitor
    from ..field_plots import SnapshotProbe
    from ..simulation import (
        CoupledProblem,
        OutputOptions,
        Simulation,
        SimulationError,
        TimeStepping,
    )

    comm = comm or MPI.COMM_WORLD
    out = Path(out)
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    specimen = case.specimen(comm)
    model = ClotModel(case.params)
    setup = case.setup(specimen, model)
    problem = CoupledProblem(specimen.mesh, specimen.facet_tags, specimen.boundary_groups, model,
                             setup.conditions, thickness=specimen.thickness,
                             reaction=setup.reaction, extra_terms=setup.extra_terms,
                             prefix=f"{prefix}{_sanitize(case.name)}_",
                             petsc_options=case.petsc_options, **case.problem_options)
    probes = {}
    for key, spec in setup.probes.items():
        if callable(spec):
            probes[key] = (lambda f: (lambda t: f(problem, t)))(spec)
        else:
            probes[key] = (lambda g, c: (lambda t: problem.reaction_of(g, c)))(*spec)
    snap = SnapshotProbe(problem)
    crack = CrackMonitor(problem, case.params.d_cri, origin=setup.origin, sites=setup.sites,
                         zone=setup.crack_zone, diffusivity=setup.diffusivity,
                         mirror=setup.mirror,
                         across=max(10.0 * length_scale(case.params.cd0_over_beta), 1.0))
    dofs = problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs
    cells = specimen.num_cells_global()
    n_owned_q = problem.layout.num_owned_cells * problem.layout.points_per_cell

    curve = {"step": [], "t": [], "u": [], "F": [], "d_max": []}
    curve.update({k: [] for k in probes})
    curve.update({k: [] for k in crack.columns})
    levels = sorted(case.snapshots)
    state = {"next": 0, "fmax": -math.inf, "peak_snap": None, "snaps": []}
    case_dir = out / "cases" / case.name

    def hook(rec):
        d = problem.state.current["d"].x.array[:n_owned_q] if problem.state else np.zeros(1)
        dmax = comm.allreduce(float(np.max(d, initial=0.0)), op=MPI.MAX)
        curve["step"].append(rec.step)
        curve["t"].append(rec.t)
        curve["u"].append(rec.displacement)
        curve["F"].append(rec.force)
        curve["d_max"].append(dmax)
        for k, f in probes.items():
            curve[k].append(float(f(rec.t)))
        for k, v in crack(rec.t, rec.displacement).items():
            curve[k].append(v)
        label = f"u = {rec.displacement:.3g} mm"
        while (state["next"] < len(levels)
               and rec.displacement >= levels[state["next"]] * (1 - 1e-9)):
            level = levels[state["next"]]
            s = snap.take(rec.t, rec.displacement,
                          f"u = {rec.displacement:.3g} mm (level {level:.3g})")
            state["snaps"].append((level, s))
            state["next"] += 1
        if abs(rec.force) > state["fmax"]:
            state["fmax"] = abs(rec.force)
            if case.snapshot_peak:
                state["peak_snap"] = snap.take(rec.t, rec.displacement, f"peak: {label}")
        if case.stop_drop is not None and state["fmax"] > 0:
            if abs(rec.force) < (1.0 - case.stop_drop) * state["fmax"]:
                raise _Stop()
        if (case.stop_at_separation and setup.separation is not None and state["fmax"] > 0
                and abs(rec.force) < SEPARATION_FORCE * state["fmax"]):
            # the force test passed: is the band connected? (snapshot gathered on rank 0)
            s = snap.take(rec.t, rec.displacement, f"separated: {label}")
            band = False
            if comm.rank == 0:
                band = separation_measures([state["fmax"], rec.force], s, *setup.separation,
                                           d_cri=case.params.d_cri)["crack_band_connected"]
            if comm.bcast(band, root=0):
                raise _Stop("separated")

    if case.snapshot_initial:
        state["snaps"].append((0.0, snap.take(0.0, 0.0, "initial state")))
    du_max = case.du_max or case.du
    stepping = TimeStepping(t_end=case.u_end / case.rate, dt=case.du / case.rate,
                            dt_max=du_max / case.rate, max_cutbacks=case.max_cutbacks,
                            growth=case.growth, damage_increment=case.damage_increment)
    sim = Simulation(problem, stepping, OutputOptions(directory=str(case_dir), every=case.every),
                     on_step=lambda _sim, rec: hook(rec))
    status, failure = "completed", None
    if comm.rank == 0:
        log.info("case %s: %d cells, %d dofs, h_min %.3g mm, c_d0/beta_d %.4g mm^2 (l = %.3g mm)",
                 case.name, cells, dofs, specimen.sizes.h_min, case.params.cd0_over_beta,
                 length_scale(case.params.cd0_over_beta))
    try:
        sim.run()
    except _Stop as stop:
        status = stop.status
    except SimulationError as err:
        status, failure = "solver failed", str(err)[:1500]
        if comm.rank == 0:
            log.warning("case %s: %s", case.name, failure[:300])
    finally:
        sim.close()
    last = snap.take(sim.records[-1].t if sim.records else 0.0,
                     sim.records[-1].displacement if sim.records else 0.0,
                     f"last: u = {sim.records[-1].displacement:.3g} mm" if sim.records else "rest")
    wall = time.perf_counter() - t_start
    cpu = comm.allreduce(time.process_time() - cpu_start, op=MPI.MAX)
    arrays = {k: np.asarray(v, dtype=float) for k, v in curve.items()}
    pk = peak(arrays["u"], arrays["F"]) if len(arrays["u"]) else None
    sizes = specimen.sizes
    # the snapshots were gathered on rank 0: share them, so that every rank computes the same
    # numbers from them (band widths, crack angles) and returns the same summary
    snaps, peak_snap, last = comm.bcast((state["snaps"], state["peak_snap"], last), root=0)
    meta = dict(case.meta)
    if setup.separation is not None and len(arrays["F"]):
        meta.update(separation_measures(arrays["F"], last, *setup.separation,
                                        d_cri=case.params.d_cri))
    meta.update(crack.summary(last))
    state["snaps"], state["peak_snap"] = snaps, peak_snap
    result = CaseResult(
        name=case.name, label=case.label, curve=arrays, peak=pk, status=status, failure=failure,
        wall_time=wall, cpu_time=cpu, steps=len(sim.records), cells=cells, dofs=dofs,
        h_min=sizes.h_min, h_max=sizes.h_max, params=case.params.to_dict(), meta=meta,
        snapshots=[s for _, s in state["snaps"]], peak_snapshot=state["peak_snap"],
        last_snapshot=last, window=setup.window, specimen=specimen,
    )
    if comm.rank == 0:
        _write_curve(out / "curves" / f"{case.name}.csv", arrays)
        for i, (lev, s) in enumerate(state["snaps"]):
            s.save(out / "snapshots" / f"{case.name}_{i}_u{lev:g}.npz")
        if state["peak_snap"] is not None:
            state["peak_snap"].save(out / "snapshots" / f"{case.name}_peak.npz")
        last.save(out / "snapshots" / f"{case.name}_last.npz")
        msg = (f"case {case.name}: {status}, {len(sim.records)} steps, {wall:.1f} s"
               + (f", peak {pk.force:.4g} N at u = {pk.displacement:.4g} mm "
                  f"({'passed' if pk.passed else 'not passed'})" if pk else ""))
        log.info(msg)
    problem.solver.destroy()
    return result


#: Complete separation: the force below this fraction of its maximum, and a band of
#: d >= SEPARATION_DAMAGE d_cri from the crack origin to the opposite free edge.
SEPARATION_FORCE = 0.05
SEPARATION_DAMAGE = 0.95


def separation_measures(force, snapshot, source, target, d_cri: float | None = None) -> dict:
    """``separated`` (bool: force below SEPARATION_FORCE of its maximum *and* a band of
    d >= SEPARATION_DAMAGE d_cri connecting ``source`` to ``target`` in ``snapshot``, the last
    state), and the band half alone (``crack_band_connected``); ``d_cri``: the parameter set's
    damage bound (default 0.8, that of every preset)."""
    from ..postprocess import band_connects

    F = np.abs(np.asarray(force, dtype=float))
    ratio = float(F[-1] / F.max()) if F.max() > 0 else 1.0
    d_cri = 0.8 if d_cri is None else d_cri
    band = bool(band_connects(snapshot, source, target, "damage", SEPARATION_DAMAGE * d_cri))
    return {"separated": bool(ratio < SEPARATION_FORCE and band),
            "crack_band_connected": band}


def _write_curve(path: Path, arrays: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(arrays)
    if len(arrays["u"]):
        data = np.column_stack([arrays[k] for k in keys])
    else:
        data = np.zeros((0, len(keys)))
    np.savetxt(path, data, delimiter=",", header=",".join(keys), comments="", fmt="%.10g")


#: keys of CaseResult.summary() that are not case metadata
_SUMMARY_KEYS = {"label", "status", "failure", "steps", "wall_time_s", "cpu_time_s", "cells",
                 "dofs", "h_min_mm", "h_max_mm", "last_displacement_mm", "max_damage",
                 "force_end_over_max",
                 "peak_force_N", "critical_displacement_mm", "peak_passed", "drop_after_peak",
                 "parameters"}


def load_results(folder) -> tuple[dict, list[CaseResult]]:
    """Read back a finished demo folder: its summary.json and one :class:`CaseResult` per case
    (curve from ``curves/``, peak recomputed from it, snapshots from ``snapshots/``; no mesh).
    Raises ``FileNotFoundError`` naming the missing file."""
    folder = Path(folder)
    path = folder / "summary.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} does not exist: not the output folder of a finished "
                                "demo (summary.json is written when the demo ends)")
    summary = json.loads(path.read_text())
    results = []
    for name, c in summary["cases"].items():
        curve_path = folder / "curves" / f"{name}.csv"
        if not curve_path.is_file():
            raise FileNotFoundError(f"{curve_path} is missing (case {name} of {path})")
        data = np.genfromtxt(curve_path, delimiter=",", names=True, ndmin=1)
        curve = {k: np.atleast_1d(np.asarray(data[k], dtype=float)) for k in data.dtype.names}
        snaps = sorted((folder / "snapshots").glob(f"{name}_[0-9]*_u*.npz"),
                       key=lambda q: int(q.name[len(name) + 1:].split("_", 1)[0]))

        def snapshot(suffix, name=name):
            q = folder / "snapshots" / f"{name}_{suffix}.npz"
            return FieldSnapshot.load(q) if q.is_file() else None

        results.append(CaseResult(
            name=name, label=c["label"], curve=curve,
            peak=peak(curve["u"], curve["F"]) if len(curve["u"]) else None,
            status=c["status"], failure=c.get("failure"), wall_time=c["wall_time_s"],
            cpu_time=c["cpu_time_s"], steps=c["steps"], cells=c["cells"], dofs=c["dofs"],
            h_min=c["h_min_mm"], h_max=c["h_max_mm"], params=c["parameters"],
            meta={k: v for k, v in c.items() if k not in _SUMMARY_KEYS},
            snapshots=[FieldSnapshot.load(q) for q in snaps],
            peak_snapshot=snapshot("peak"), last_snapshot=snapshot("last")))
    return summary, results


# --------------------------------------------------------------------------- figures

def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_curves(results, path, *, x: str = "u", y: str = "F", xlabel="displacement (mm)",
                ylabel="force (N)", title: str | None = None, mark_peak: bool = True,
                ax=None, labels=None):
    """Overlay the curves (x, y columns) of several CaseResults; mark each maximum |y| and a
    failed/stopped end. Writes ``path`` unless ``ax`` is given."""
    plt = _pyplot()
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6.0, 4.3), constrained_layout=True)
    labels = list(labels) if labels is not None else [r.label for r in results]
    for r, label in zip(results, labels):
        xs, ys = r.curve[x], r.curve[y]
        xs0 = np.concatenate([[0.0], xs])
        ys0 = np.concatenate([[0.0], ys])
        (line,) = ax.plot(xs0, ys0, "-", lw=1.6, label=label)
        if mark_peak and len(ys):
            pk = peak(xs, ys)
            ax.plot(pk.displacement, pk.force, "o", color=line.get_color(), ms=5,
                    mfc="white" if not pk.passed else line.get_color())
        if r.status == "solver failed" and len(xs):
            ax.plot(xs[-1], ys[-1], "x", color=line.get_color(), ms=7)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.set_xlim(left=0)
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title, fontsize=10)
    if own:
        ax.figure.text(0.01, 0.005, "o: maximum (filled: passed, open: last point); "
                       "x: solver failure", fontsize=7, color="grey")
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        ax.figure.savefig(path, dpi=150)
        plt.close(ax.figure)
    return ax


# --------------------------------------------------------------------------- report

@dataclass
class Claim:
    """A statement of the paper next to what this run measured.

    ``holds``: True / False / None (not testable in this run, e.g. the peak was not reached).
    """

    figure: str
    paper: str
    measured: str
    holds: bool | None
    note: str = ""


class Study:
    """Output folder, figures, claims, summary.json and report.md of one demo."""

    def __init__(self, name: str, title: str, out, quick: bool, comm=None,
                 figures_paper: str = "", regularise: bool = True):
        self.name = name
        self.title = title
        self.out = Path(out)
        self.quick = quick
        self.comm = comm or MPI.COMM_WORLD
        self.figures_paper = figures_paper
        self.regularisation = fracture_regularisation() if regularise else None
        self.t0 = time.perf_counter()
        self.cpu0 = time.process_time()
        self.results: list[CaseResult] = []
        self.figures: list[tuple[str, str]] = []
        self.claims: list[Claim] = []
        self.sections: list[tuple[str, str]] = []
        self.numbers: dict = {}
        self.sources: list[dict] = []  # runs a combined study was assembled from
        if self.comm.rank == 0:
            for sub in ("curves", "figures", "snapshots", "cases"):
                (self.out / sub).mkdir(parents=True, exist_ok=True)
        self.comm.barrier()

    @property
    def rank0(self) -> bool:
        return self.comm.rank == 0

    def run(self, case: Case) -> CaseResult:
        r = run_case(case, self.out, self.comm, prefix=f"{_sanitize(self.name)}_")
        self.results.append(r)
        return r

    def add_finished(self, folder) -> list[CaseResult]:
        """Add the cases of a finished run of this demo (its output folder) instead of running
        them; their curves and snapshots are copied into this study's folder."""
        import shutil

        summary, results = load_results(folder)
        if summary["demo"] != self.name or summary["quick"] != self.quick:
            raise ValueError(f"{folder} holds demo {summary['demo']!r} (quick = "
                             f"{summary['quick']}), not {self.name!r} (quick = {self.quick})")
        if summary.get("fracture_regularisation") != self.regularisation:
            raise ValueError(f"{folder} was run with fracture regularisation "
                             f"{summary.get('fracture_regularisation')}, this study with "
                             f"{self.regularisation}")
        known = {r.name for r in self.results}
        twice = [r.name for r in results if r.name in known]
        if twice:
            raise ValueError(f"case(s) {', '.join(twice)} of {folder} are already in the study")
        if self.rank0:
            src = Path(folder)
            for r in results:
                for sub, pattern in (("curves", f"{r.name}.csv"), ("snapshots", f"{r.name}_*")):
                    for f in (src / sub).glob(pattern):
                        shutil.copy2(f, self.out / sub / f.name)
        self.comm.barrier()
        self.sources.append({"folder": str(folder), "ranks": summary["ranks"],
                             "wall_time_s": summary["wall_time_s"],
                             "cpu_time_s": summary["cpu_time_s"],
                             "cases": [r.name for r in results]})
        self.results.extend(results)
        return results

    def figure(self, filename: str, caption: str) -> Path:
        """Register a figure (relative to figures/); returns its path."""
        self.figures.append((f"figures/{filename}", caption))
        return self.out / "figures" / filename

    def claim(self, figure, paper, measured, holds, note=""):
        # numpy booleans (e.g. ``spread < 0.05``) become Python ones: callers test ``is True``
        holds = None if holds is None else bool(holds)
        self.claims.append(Claim(figure, paper, measured, holds, note))

    def section(self, title: str, text: str):
        self.sections.append((title, text))

    def write(self) -> dict:
        """Write summary.json and report.md (rank 0); returns the summary (every rank)."""
        wall = time.perf_counter() - self.t0
        cpu = self.comm.allreduce(time.process_time() - self.cpu0, op=MPI.MAX)
        summary = {
            "demo": self.name,
            "title": self.title,
            "paper_figures": self.figures_paper,
            "quick": self.quick,
            "ranks": self.comm.size,
            "fracture_regularisation": self.regularisation,
            "wall_time_s": round(wall + sum(x["wall_time_s"] for x in self.sources), 1),
            "cpu_time_s": round(cpu + sum(x["cpu_time_s"] for x in self.sources), 1),
            "cases": {r.name: r.summary() for r in self.results},
            "results": self.numbers,
            "claims": [dataclasses.asdict(c) for c in self.claims],
        }
        if self.sources:
            summary["combined_from"] = self.sources
        if self.rank0:
            with open(self.out / "summary.json", "w") as fh:
                json.dump(_jsonable(summary), fh, indent=2)
            (self.out / "report.md").write_text(self._markdown(summary))
        self.comm.barrier()
        return summary

    def _markdown(self, summary) -> str:
        mode = "quick (`--quick`)" if self.quick else "full resolution"
        lines = [f"# {self.title}", "",
                 f"Reproduces the paper's {self.figures_paper}. Mode: {mode}; "
                 f"{self.comm.size} MPI rank(s); wall time {summary['wall_time_s']:.0f} s "
                 f"(CPU time of the busiest rank {summary['cpu_time_s']:.0f} s: the wall time on "
                 "an otherwise idle machine).", ""]
        if self.sources:
            lines += ["Combined from finished runs (times above are their sums): " + "; ".join(
                f"`{x['folder']}` ({', '.join(x['cases'])}: {x['ranks']} rank(s), "
                f"{x['wall_time_s']:.0f} s)" for x in self.sources) + ".", ""]
        if self.regularisation:
            lines += ["Failure is regularised numerically so that the runs can continue past the "
                      f"force maximum (not in the paper): `{self.regularisation}` "
                      "(`clot_fenicsx.parameters.FRACTURE_REGULARISATION`, see "
                      "docs/parameters.md), with tau_d scaled to 0.05 mm of load-point travel "
                      "(tau_d = 0.1 s x 0.5 mm/s / rate; the value of every case is in "
                      "summary.json); `--paper-law` runs the paper's rate-independent law "
                      "instead.", ""]
        else:
            lines += ["Damage law: the paper's rate-independent law (no numerical "
                      "regularisation of failure).", ""]
        for title, text in self.sections:
            lines += [f"## {title}", "", text.strip(), ""]
        lines += ["## Cases", "",
                  "| case | cells | dofs | h_min (mm) | steps | status | peak force (N) "
                  "| u_c (mm) | max d | wall (s) |",
                  "|---|---|---|---|---|---|---|---|---|---|"]
        for r in self.results:
            pk = r.peak
            lines.append(
                f"| {r.label} | {r.cells} | {r.dofs} | {r.h_min:g} | {r.steps} | {r.status} | "
                + (f"{pk.force:.4g}{'' if pk.passed else ' (not passed)'} | {pk.displacement:.3g}"
                   if pk else "- | -")
                + f" | {float(np.max(r.curve['d_max'], initial=0.0)):.3f} | {r.wall_time:.0f} |")
        lines.append("")
        lines += _crack_table(self.results)
        failed = [r for r in self.results if r.failure]
        if failed:
            lines += ["Solver failures (the curve stops at the last accepted step):", ""]
            for r in failed:
                u_last = r.curve["u"][-1] if len(r.curve["u"]) else 0.0
                lines.append(f"- **{r.label}** at u = {u_last:.4g} mm: `{r.failure[:400]}`")
            lines.append("")
        lines += ["## Paper vs this run", "",
                  "| figure | the paper says | measured here | agrees? |", "|---|---|---|---|"]
        for c in self.claims:
            verdict = {True: "yes", False: "**no**", None: "not testable"}[c.holds]
            note = f" ({c.note})" if c.note else ""
            lines.append(f"| {c.figure} | {c.paper} | {c.measured} | {verdict}{note} |")
        lines.append("")
        lines += ["## Figures", ""]
        for path, caption in self.figures:
            lines += [f"![{caption}]({path})", "", f"*{caption}*", ""]
        lines += ["## Files", "",
                  "`summary.json` (all numbers), `curves/*.csv`, `cases/*/history.csv` and "
                  "`cases/*/fields.xdmf` (open in ParaView), `snapshots/*.npz` "
                  "(`clot_fenicsx.postprocess.FieldSnapshot.load`).", ""]
        return "\n".join(lines)


def _crack_table(results) -> list[str]:
    """Markdown lines: the crack measures of each case (docs/fracture.md, "Measures")."""
    rows = [r for r in results if "dissipated_energy_mJ" in r.meta]
    if not rows:
        return []

    def num(v, fmt=".3g"):
        return "-" if v is None or not math.isfinite(v) else format(v, fmt)

    lines = ["Crack measures (docs/fracture.md, \"Measures\"):", "",
             "| case | initiation site | at u (mm) | crack length (mm) | V_c (mm/s) "
             "| D/V_c (mm) | dissipated (mJ) | wake band (mm) |", "|---" * 8 + "|"]
    for r in rows:
        m = r.meta
        lines.append(f"| {r.label} | {m.get('initiation_site') or '-'} "
                     f"| {num(m.get('initiation_displacement'))} "
                     f"| {num(m.get('crack_length_mm'))} "
                     f"| {num(m.get('crack_speed_mm_s'))} | {num(m.get('transport_length_mm'))} "
                     f"| {num(m.get('dissipated_energy_mJ'))} "
                     f"| {num(m.get('wake_band_width_mm'))} |")
    return lines + [""]


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    return x
