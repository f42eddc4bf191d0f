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

The parts, each importing only from those above it:

* :mod:`~clot_fenicsx.bench.options`: :class:`BenchOptions`, the presets :data:`FULL` and
  :data:`QUICK`;
* :mod:`~clot_fenicsx.bench.strip`: the notched strip, its boundary conditions, the
  baseline model;
* :mod:`~clot_fenicsx.bench.memory`: resident set and its peak (``/proc``), MUMPS's memory;
* :mod:`~clot_fenicsx.bench.cases`: one case (:func:`run_bench_case`): the recording solver,
  :class:`StepTiming`, :class:`BenchResult`, the step-time counters, the tight Newton solve;
* :mod:`~clot_fenicsx.bench.processes`: the sub-processes (compile probe, compile check,
  parallel check);
* :mod:`~clot_fenicsx.bench.summary`: medians per mesh size, the targets, the printed lines;
* :mod:`~clot_fenicsx.bench.plot`: ``bench.png``;
* :mod:`~clot_fenicsx.bench.run`: the whole run (:func:`run_bench`), ``bench.json``.
"""

from __future__ import annotations

# ``X as X``: also used by clot_fenicsx.commands.bench and the tests, not in __all__ (as
# before the split)
from .cases import PARTS as PARTS
from .cases import BenchResult, StepTiming, run_bench_case
from .cases import _orders as _orders
from .options import FULL, QUICK, BenchOptions
from .processes import compile_probe as compile_probe
from .run import _json_default as _json_default
from .run import run_bench
from .strip import baseline_model, notched_strip
from .strip import strip_conditions as strip_conditions
from .summary import summary_lines

__all__ = [
    "FULL",
    "QUICK",
    "BenchOptions",
    "BenchResult",
    "StepTiming",
    "baseline_model",
    "notched_strip",
    "run_bench",
    "run_bench_case",
    "summary_lines",
]
