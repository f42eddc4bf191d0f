"""What the time loop is told and what it records (``clot_fenicsx.simulation``):
:class:`TimeStepping` (adaptive backward Euler, the damage-increment limit),
:class:`OutputOptions` (history and fields), :class:`StepRecord` (one accepted step: load,
force, iterations, wall time, the attempts thrown away before it, the damaged share) and the
columns of ``history.csv`` (:data:`HISTORY_COLUMNS`)."""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["DAMAGED", "HISTORY_COLUMNS", "STEP_PARTS", "OutputOptions", "StepRecord",
           "TimeStepping"]


@dataclass(frozen=True)
class TimeStepping:
    """Adaptive backward-Euler time stepping (s)."""

    t_end: float
    dt: float
    dt_max: float | None = None
    dt_min: float | None = None
    max_cutbacks: int = 6
    growth: float = 1.5
    easy_iterations: int = 4
    #: largest damage increment max(d_{n+1} - d_n) over the points allowed in one step (None:
    #: no limit): a step that exceeds it is repeated with a smaller dt, and the next dt is
    #: chosen to meet it (docs/fracture.md)
    damage_increment: float | None = None

    def __post_init__(self):
        if not self.t_end > 0:
            raise ValueError(f"t_end = {self.t_end} s must be > 0")
        if not self.dt > 0:
            raise ValueError(f"dt = {self.dt} s must be > 0")
        if self.dt_min is not None and not 0 < self.dt_min <= self.dt:
            raise ValueError(f"dt_min = {self.dt_min} s must be in (0, dt = {self.dt}]")
        if self.max_cutbacks < 4:
            raise ValueError(f"max_cutbacks = {self.max_cutbacks} must be >= 4")
        if self.damage_increment is not None and not 0 < self.damage_increment <= 1:
            raise ValueError(f"damage_increment = {self.damage_increment} must be in (0, 1] "
                             "(a damage change per step) or None (no limit)")


@dataclass(frozen=True)
class OutputOptions:
    directory: str | None = None
    every: int = 1  # write fields every N accepted steps (0: never)
    history_name: str = "history.csv"
    fields_name: str = "fields.xdmf"
    #: run metadata written as "# key: value" lines above the history's column names
    metadata: dict | None = None
    #: derived fields written besides u, p, Ybar (names of CoupledProblem.output_fields;
    #: None: all)
    fields: tuple | None = None


#: columns of history.csv (the fields of StepRecord but its lists and timings)
HISTORY_COLUMNS = ("step", "t", "dt", "displacement", "force", "snes_iterations",
                   "stagger_passes", "wall_time", "rejected_attempts", "rejected_time",
                   "rejected_iterations", "return_map_iterations", "damaged_share",
                   "jacobians")

#: a point counts as damaged (StepRecord.damaged_share) once d >= this fraction of d_cri
DAMAGED = 0.01

#: the parts of an accepted attempt's wall time in StepRecord.timings (s): assembly of the
#: residual and of the Jacobian, the linear solves (NonlinearSolver.timings), the local
#: return maps (prediction, passes, Aitken relaxation)
STEP_PARTS = ("residual", "jacobian", "linear_solve", "return_map")


@dataclass
class StepRecord:
    step: int
    t: float
    dt: float
    displacement: float
    force: float
    snes_iterations: int
    stagger_passes: int
    wall_time: float  # s, the accepted attempt (rejected attempts: rejected_time)
    #: attempts of this step thrown away before the accepted one: failed solves (cut-backs)
    #: and repeats for a too large damage increment, and the wall time they took (s)
    rejected_attempts: int = 0
    rejected_time: float = 0.0
    rejected_iterations: int = 0  # their Newton iterations
    #: Newton iterations of the local return maps (viscous corrector + monomer stretch,
    #: the largest over the points) summed over the accepted attempt's passes
    return_map_iterations: int = 0
    #: share of the quadrature points with d >= DAMAGED d_cri at the end of the step
    damaged_share: float = 0.0
    #: Jacobian assemblies (each with its LU factorization) of the accepted attempt: its
    #: fresh Newton iterations; the other SNES iterations ran on earlier factors
    #: (``CoupledProblem(stale_iterations=)``)
    jacobians: int = 0
    #: SNES iterations of each solve of the accepted attempt (one per pass, + a final one)
    solve_iterations: list = field(default_factory=list)
    #: the accepted attempt's wall time by STEP_PARTS (s)
    timings: dict = field(default_factory=dict)
