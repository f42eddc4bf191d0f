"""What one bench run does: :class:`BenchOptions`, the presets :data:`FULL` (``clot-fenicsx
bench``) and :data:`QUICK` (``--quick``)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

__all__ = ["FULL", "QUICK", "BenchOptions"]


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
    #: the damage-regime case (clot_fenicsx.bench.damage): the quick plate-with-hole case on
    #: this mesh of its ladder ("h0.3", "h0.2", "h0.15"), loaded to separation; None: none
    damage: str | None = "h0.15"
    #: stop the damage case at this force drop below the maximum (None: at separation)
    damage_stop_drop: float | None = None

    def replace(self, **changes) -> BenchOptions:
        return dataclasses.replace(self, **changes)


#: ``clot-fenicsx bench`` (largest mesh ~200k DOFs).
FULL = BenchOptions()
#: ``clot-fenicsx bench --quick``: the same cases on small meshes (~2.7k to 10.6k DOFs).
QUICK = BenchOptions(cells=(16, 23, 32), steps=3, damage="h0.3")
