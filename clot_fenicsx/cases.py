r"""Cases: one specimen, parameter set, boundary conditions and load range (:class:`Case`,
with the :class:`CaseSetup` its ``setup`` returns), and what running one gives
(:class:`CaseResult`); run by :class:`clot_fenicsx.driver.CaseRun`.

A case ends when the time range ends (or the load reaches ``u_stop``), when the force has
dropped by ``stop_drop`` below its maximum, when the specimen has separated
(``stop_at_separation``), or when the solver fails (then the curve up to the last accepted
step is kept and the failure is recorded; nothing is hidden).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .postprocess import FieldSnapshot, Peak

__all__ = [
    "SOFTENING_CONTROL_REFERENCE_RATE",
    "SEPARATION_DAMAGE",
    "SEPARATION_FORCE",
    "Case",
    "CaseResult",
    "CaseSetup",
    "softening_control_overrides",
    "length_scale",
    "model_parameters",
    "separation_measures",
    "write_curve",
]

log = logging.getLogger("clot_fenicsx.studies")


def softening_control_overrides() -> dict:
    """The parameter overrides that let the solver continue past the force maximum
    (``clot_fenicsx.parameters.SOFTENING_CONTROL``: viscous damage, residual stiffness;
    not in the paper)."""
    from . import parameters

    return dict(parameters.SOFTENING_CONTROL)


#: Load-point speed (mm/s) for which SOFTENING_CONTROL's tau_d is given (docs/parameters.md,
#: "Loading past the peak force": 0.0125 s at 0.5 mm/s, 0.00625 mm of travel).
SOFTENING_CONTROL_REFERENCE_RATE = 0.5


def model_parameters(params, softening_control: bool = True, rate: float | None = None):
    """``params`` with :func:`softening_control_overrides` applied when ``softening_control``; the
    paper's rate-independent law otherwise.

    With ``rate`` (load-point speed, mm/s) the damage relaxation time is scaled to the same
    load-point travel per relaxation time as the reference, tau_d = tau_d,ref x 0.5 mm/s / rate
    (0.00625 mm): small against the time to the peak at every rate (the rule of
    docs/parameters.md: halving it moves the paper-resolution peak forces by less than 1 %),
    and the same lag in displacement for every rate of a rate study, so that the softening
    control does not bias the comparison between rates."""
    reg = softening_control_overrides() if softening_control else None
    if not reg:
        return params
    if rate is not None and "tau_d" in reg and reg["tau_d"] > 0:
        reg["tau_d"] = reg["tau_d"] * SOFTENING_CONTROL_REFERENCE_RATE / rate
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
        stepping: a ``TimeStepping`` in seconds instead of (rate, u_end, du, du_max,
            max_cutbacks, growth, damage_increment) (case files).
        u_stop: stop once the load-point displacement reaches this magnitude (mm; None:
            at the end of the time range).
        stop_drop: stop once the force is this fraction below its maximum (None: never).
        stop_at_separation: stop once the specimen has separated (force below
            SEPARATION_FORCE of its maximum and the crack band connecting the setup's
            ``separation`` source and target; status "separated").
        snapshots: load-point displacements (mm) at which the fields are gathered (the first
            accepted step at or beyond each level).
        snapshot_peak: also keep the fields at the step of maximum force.
        snapshot_initial: also keep the fields of the initial state (first of ``snapshots``).
        every: write fields.xdmf every N accepted steps (0: never).
        output_fields: names of the derived fields written to fields.xdmf besides u, p,
            Ybar (None: all of ``CoupledProblem.output_fields``).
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
    rate: float | None = None
    u_end: float | None = None
    du: float | None = None
    du_max: float | None = None
    stepping: object = None
    u_stop: float | None = None
    stop_drop: float | None = 0.3
    stop_at_separation: bool = False
    snapshots: tuple = ()
    snapshot_peak: bool = True
    snapshot_initial: bool = False
    every: int = 5
    output_fields: tuple | None = None
    max_cutbacks: int = 6
    growth: float = 1.5
    damage_increment: float | None = None
    petsc_options: dict | None = None
    problem_options: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.stepping is None and None in (self.rate, self.u_end, self.du):
            raise ValueError(f"case {self.name}: give rate, u_end and du (mm/s, mm, mm) or a "
                             "TimeStepping as stepping")

    def model(self):
        """The case's material model (a ``ClotModel`` of ``params``): the solver, the crack
        measures and the run metadata ask it, never the parameter set (its
        ``parameter_dict`` is the metadata's record of the parameters)."""
        from .constitutive import ClotModel

        return ClotModel(self.params)

    def time_stepping(self):
        """The ``TimeStepping`` of the case (s)."""
        from .simulation import TimeStepping

        if self.stepping is not None:
            return self.stepping
        du_max = self.du_max or self.du
        return TimeStepping(t_end=self.u_end / self.rate, dt=self.du / self.rate,
                            dt_max=du_max / self.rate, max_cutbacks=self.max_cutbacks,
                            growth=self.growth, damage_increment=self.damage_increment)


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



#: Complete separation: the force below this fraction of its maximum, and a band of
#: d >= SEPARATION_DAMAGE d_cri from the crack origin to the opposite free edge.
SEPARATION_FORCE = 0.05
SEPARATION_DAMAGE = 0.95


def separation_measures(force, snapshot, source, target, d_cri: float | None = None) -> dict:
    """``separated`` (bool: force below SEPARATION_FORCE of its maximum *and* a band of
    d >= SEPARATION_DAMAGE d_cri connecting ``source`` to ``target`` in ``snapshot``, the last
    state), and the band half alone (``crack_band_connected``); ``d_cri``: the parameter set's
    damage bound (default 0.8, that of every preset)."""
    from .postprocess import band_connects

    F = np.abs(np.asarray(force, dtype=float))
    ratio = float(F[-1] / F.max()) if F.max() > 0 else 1.0
    d_cri = 0.8 if d_cri is None else d_cri
    band = bool(band_connects(snapshot, source, target, "damage", SEPARATION_DAMAGE * d_cri))
    return {"separated": bool(ratio < SEPARATION_FORCE and band),
            "crack_band_connected": band}


def write_curve(path: Path, arrays: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    keys = list(arrays)
    if len(arrays["u"]):
        data = np.column_stack([arrays[k] for k in keys])
    else:
        data = np.zeros((0, len(keys)))
    np.savetxt(path, data, delimiter=",", header=",".join(keys), comments="", fmt="%.10g")
