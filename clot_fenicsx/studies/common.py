r"""Shared machinery of the paper demos: run their cases, write figures, summary and report.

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

Each case runs through the package's one case driver (:class:`clot_fenicsx.driver.CaseRun`,
the same as ``clot-fenicsx run``); this module adds what a demo has beyond its cases: the
figures, the paper's statements next to the measured numbers, summary.json and report.md
(whose text :mod:`clot_fenicsx.studies.report` writes).

Everything is collective (call on every rank); only rank 0 writes files and plots.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

# the cases and their driver live in the package (clot_fenicsx.cases, clot_fenicsx.driver);
# re-exported here for the study modules
from ..cases import (
    Case,
    CaseResult,
    CaseSetup,
    length_scale,
    model_parameters,
    softening_control_overrides,
)
from ..driver import CaseRun, _sanitize, run_case
from ..io import jsonable
from ..postprocess import FieldSnapshot, peak
from . import resume as demo_resume
from .report import markdown_report

__all__ = [
    "Case",
    "CaseResult",
    "CaseSetup",
    "Claim",
    "Study",
    "softening_control_overrides",
    "length_scale",
    "load_results",
    "model_parameters",
    "plot_curves",
    "run_case",
    "SEPARATION_STEPPING",
    "to_separation",
]

log = logging.getLogger("clot_fenicsx.studies")


#: the time-step control of the runs to separation (docs/fracture.md): at most this damage
#: increment per step, and this many cut-backs per step
SEPARATION_STEPPING = {"damage_increment": 0.1, "max_cutbacks": 12}


def to_separation(case: Case) -> Case:
    """``case`` run until the specimen has separated (force below 5 % of its maximum and a
    broken band across, status "separated") instead of stopping at a force drop, with the
    separation stepping: a damage-increment limit of at most 0.1 per step and at least 12
    cut-backs (``SEPARATION_STEPPING``; the case's own, where stricter, is kept)."""
    limit = SEPARATION_STEPPING["damage_increment"]
    if case.damage_increment is not None:
        limit = min(limit, case.damage_increment)
    return dataclasses.replace(case, stop_drop=None, stop_at_separation=True,
                               damage_increment=limit,
                               max_cutbacks=max(case.max_cutbacks,
                                                SEPARATION_STEPPING["max_cutbacks"]))


def crack_mesh(cfg: dict) -> dict:
    """A cracked-specimen demo's settings ``cfg`` with :attr:`Study.crack_h_min` as the mesh
    size on the crack path (``cfg["mesh"]["h_min"]``), when it is set."""
    if Study.crack_h_min is None:
        return cfg
    return dict(cfg, mesh={**cfg["mesh"], "h_min": float(Study.crack_h_min)})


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
    results = [read_case_result(folder, name, c, path) for name, c in summary["cases"].items()]
    return summary, results


def read_case_result(folder, name: str, c: dict, source) -> CaseResult:
    """The :class:`CaseResult` of case ``name`` of a demo folder from its summary entry
    ``c`` (``CaseResult.summary()``), its curve and its snapshots (no mesh). ``source``
    names the file ``c`` came from in the error of a missing curve."""
    folder = Path(folder)
    curve_path = folder / "curves" / f"{name}.csv"
    if not curve_path.is_file():
        raise FileNotFoundError(f"{curve_path} is missing (case {name} of {source})")
    data = np.genfromtxt(curve_path, delimiter=",", names=True, ndmin=1)
    curve = {k: np.atleast_1d(np.asarray(data[k], dtype=float)) for k in data.dtype.names}
    snaps = sorted((folder / "snapshots").glob(f"{name}_[0-9]*_u*.npz"),
                   key=lambda q: int(q.name[len(name) + 1:].split("_", 1)[0]))

    def snapshot(suffix):
        q = folder / "snapshots" / f"{name}_{suffix}.npz"
        return FieldSnapshot.load(q) if q.is_file() else None

    return CaseResult(
        name=name, label=c["label"], curve=curve,
        peak=peak(curve["u"], curve["F"]) if len(curve["u"]) else None,
        status=c["status"], failure=c.get("failure"), wall_time=c["wall_time_s"],
        cpu_time=c["cpu_time_s"], steps=c["steps"], cells=c["cells"], dofs=c["dofs"],
        h_min=c["h_min_mm"], h_max=c["h_max_mm"], params=c["parameters"],
        meta={k: v for k, v in c.items() if k not in _SUMMARY_KEYS},
        snapshots=[FieldSnapshot.load(q) for q in snaps],
        peak_snapshot=snapshot("peak"), last_snapshot=snapshot("last"))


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
                 figures_paper: str = "", softening_control: bool = True,
                 resume: bool | None = None):
        if resume is not None:  # else the class's (set by the demo command)
            self.resume = bool(resume)
        self.name = name
        self.title = title
        self.out = Path(out)
        self.quick = quick
        self.comm = comm or MPI.COMM_WORLD
        self.figures_paper = figures_paper
        self.softening_control = softening_control_overrides() if softening_control else None
        self.t0 = time.perf_counter()
        self.cpu0 = time.process_time()
        self.results: list[CaseResult] = []
        self.figures: list[tuple[str, str]] = []
        self.claims: list[Claim] = []
        self.sections: list[tuple[str, str]] = []
        self.numbers: dict = {}
        self.sources: list[dict] = []  # runs a combined study was assembled from
        from ..metadata import run_metadata

        self.metadata = run_metadata(self.comm)
        #: wall and CPU seconds of the work of earlier launches kept by a resumed study
        #: (finished cases read back, the checkpointed part of a continued case)
        self.earlier = [0.0, 0.0]
        if self.comm.rank == 0:
            for sub in ("curves", "figures", "snapshots", "cases"):
                (self.out / sub).mkdir(parents=True, exist_ok=True)
            if not self.resume:
                demo_resume.clear_earlier_run(self.out)
        self.comm.barrier()

    @property
    def rank0(self) -> bool:
        return self.comm.rank == 0

    #: progress lines of every case (``clot_fenicsx.progress``; None: none): the demo
    #: command sets them, the tests leave them off
    progress: dict | None = None
    #: run every case to separation (``to_separation``; the demo command's
    #: ``--to-separation``) instead of stopping at the demo's force drop
    separate: bool = False
    #: the linear solver of every case (a name of ``solver.LINEAR_SOLVERS``; the demo
    #: command's ``--linear-solver``); None: each case's own (MUMPS)
    linear_solver: str | None = None
    #: when each case writes checkpoints (a ``CheckpointPolicy``; None: never): the demo
    #: command's ``--checkpoint-minutes``
    checkpoint = None
    #: continue a stopped run of this demo in the same folder (``clot_fenicsx.studies.resume``;
    #: the demo command's ``--resume``)
    resume: bool = False
    #: the mesh size on the crack path of the cracked specimens (mm; the demo command's
    #: ``--crack-h-min``, see :func:`crack_mesh`); None: the resolution's
    crack_h_min: float | None = None

    def prepare(self, case: Case) -> Case:
        """``case`` as this study runs it: to separation (``separate``) and with the
        study's ``linear_solver``, when set."""
        if self.separate and not case.stop_at_separation:
            case = to_separation(case)
        if self.linear_solver is not None:
            case = dataclasses.replace(case, problem_options={
                **(case.problem_options or {}), "linear_solver": self.linear_solver})
        return case

    def run(self, case: Case) -> CaseResult:
        """Run ``case`` (as :meth:`prepare` makes it), or, resumed, read it back if it had
        finished or continue it from its checkpoint; writes its record."""
        case = self.prepare(case)
        extra = demo_resume.run_fingerprint(self.name, self.quick, case)
        if self.resume:
            done = demo_resume.finished_result(case, self.out, self.comm, extra)
            if done is not None:
                self.earlier[0] += done.wall_time
                self.earlier[1] += done.cpu_time
                self.results.append(done)
                return done
        header = dict(self.metadata, demo=self.name, case=case.name,
                      parameters=json.dumps(case.model().parameter_dict()))
        runner = CaseRun(case, self.out, self.comm, f"{_sanitize(self.name)}_",
                         metadata=header, progress=self.progress, checkpoint=self.checkpoint,
                         resume=self.resume and demo_resume.has_checkpoint(self.out, case.name),
                         fingerprint=extra)
        r = runner.run()
        self.earlier[0] += runner.elapsed[0]
        self.earlier[1] += runner.elapsed[1]
        if self.rank0:
            demo_resume.write_record(self.out, r, runner.fingerprint)
        self.comm.barrier()
        self.results.append(r)
        return r

    def take_finished(self, case: Case, folders) -> CaseResult:
        """``case`` read back from the record of the one folder in ``folders`` that finished
        it (``cases/<case>/result.json``, written by a run of this demo, e.g. a subset run as
        a separate job) instead of running it. The record's fingerprint must be that of the
        case as this study builds it (same parameters, mesh, stepping and case options), else
        a ``CheckpointError`` names what differs. Its curve and snapshots are copied here."""

        case = self.prepare(case)
        found = [Path(f) for f in folders
                 if (Path(f) / "cases" / case.name / demo_resume.RECORD).is_file()]
        if len(found) != 1:
            where = "none" if not found else ", ".join(map(str, found))
            raise ValueError(f"case {case.name} must be finished in exactly one of the folders "
                             f"{', '.join(map(str, folders))}; found in {where} "
                             f"(cases/{case.name}/{demo_resume.RECORD})")
        if any(r.name == case.name for r in self.results):
            raise ValueError(f"case {case.name} is already in the study")
        extra = demo_resume.run_fingerprint(self.name, self.quick, case)
        r = demo_resume.finished_result(case, found[0], self.comm, extra)
        self._copy_case_files(found[0], [r.name])
        source = next((x for x in self.sources if x["folder"] == str(found[0])), None)
        if source is None:
            ranks = None
            if self.rank0 and (found[0] / "summary.json").is_file():
                ranks = json.loads((found[0] / "summary.json").read_text()).get("ranks")
            source = {"folder": str(found[0]), "ranks": self.comm.bcast(ranks, root=0),
                      "wall_time_s": 0.0, "cpu_time_s": 0.0, "cases": []}
            self.sources.append(source)
        source["wall_time_s"] += r.wall_time
        source["cpu_time_s"] += r.cpu_time
        source["cases"].append(r.name)
        self.results.append(r)
        return r

    def _copy_case_files(self, src: Path, names) -> None:
        """Copy the curves and snapshots of the cases ``names`` of the demo folder ``src``
        into this study's folder (rank 0). Collective."""
        import shutil

        if self.rank0:
            for name in names:
                for sub, pattern in (("curves", f"{name}.csv"), ("snapshots", f"{name}_*")):
                    for f in (src / sub).glob(pattern):
                        shutil.copy2(f, self.out / sub / f.name)
        self.comm.barrier()

    def add_finished(self, folder) -> list[CaseResult]:
        """Add the cases of a finished run of this demo (its output folder) instead of running
        them; their curves and snapshots are copied into this study's folder."""

        summary, results = load_results(folder)
        if summary["demo"] != self.name or summary["quick"] != self.quick:
            raise ValueError(f"{folder} holds demo {summary['demo']!r} (quick = "
                             f"{summary['quick']}), not {self.name!r} (quick = {self.quick})")
        if summary.get("softening_control") != self.softening_control:
            raise ValueError(f"{folder} was run with softening control "
                             f"{summary.get('softening_control')}, this study with "
                             f"{self.softening_control}")
        known = {r.name for r in self.results}
        twice = [r.name for r in results if r.name in known]
        if twice:
            raise ValueError(f"case(s) {', '.join(twice)} of {folder} are already in the study")
        self._copy_case_files(Path(folder), [r.name for r in results])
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
            "softening_control": self.softening_control,
            "wall_time_s": round(wall + self.earlier[0]
                                 + sum(x["wall_time_s"] for x in self.sources), 1),
            "cpu_time_s": round(cpu + self.earlier[1]
                                + sum(x["cpu_time_s"] for x in self.sources), 1),
            "resumed": self.resume,
            "cases": {r.name: r.summary() for r in self.results},
            "results": self.numbers,
            "metadata": self.metadata,
            "claims": [dataclasses.asdict(c) for c in self.claims],
        }
        if self.sources:
            summary["combined_from"] = self.sources
        if self.rank0:
            with open(self.out / "summary.json", "w") as fh:
                json.dump(jsonable(summary), fh, indent=2)
            (self.out / "report.md").write_text(markdown_report(self, summary))
        self.comm.barrier()
        return summary
