"""The damage-regime case of the bench (:func:`run_damage_case`): one case of the quick
plate-with-hole demo (``clot_fenicsx.studies.plate_hole``, the mesh ladder at c_d0/beta_d =
0.36 mm^2) loaded through the force maximum down the softening branch (to separation, or to
a force drop), run by the package's case driver exactly as the demo runs it: adaptive steps,
cut-backs, the damage-increment limit, the crack measures after every step.

Every accepted step is recorded as in the strip cases (wall time and its parts, SNES
iterations per solve, staggered passes) plus what the simulation's
:class:`~clot_fenicsx.simulation.StepRecord` keeps of the attempts: the attempts thrown
away before it (failed solves and repeats for a too large damage increment) and their wall
time, the return map's local Newton iterations, the share of damaged points. The steps are
grouped into regimes (:data:`REGIMES`): before any point is damaged, damaging before the
force maximum, after it; the per-iteration cost of each regime is compared with the
pre-damage regime of the same mesh, and the case's wall time is split into accepted steps,
rejected attempts, the driver's work between steps and the rest (set-up, compilation,
commit and field output, the end of the case)."""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import numpy as np

__all__ = ["REGIMES", "regimes", "run_damage_case"]

#: the regimes of a damage run, in this order
REGIMES = ("pre-damage", "damage before the peak", "post-peak")


def _step_row(rec, regime: str) -> dict:
    return {"step": rec.step, "t": rec.t, "dt": rec.dt, "displacement": rec.displacement,
            "force": rec.force, "wall": rec.wall_time, "parts": dict(rec.timings),
            "snes_iterations": rec.snes_iterations, "stagger_passes": rec.stagger_passes,
            "solve_iterations": list(rec.solve_iterations),
            "rejected_attempts": rec.rejected_attempts, "rejected_time": rec.rejected_time,
            "rejected_iterations": rec.rejected_iterations,
            "return_map_iterations": rec.return_map_iterations,
            "jacobians": rec.jacobians,
            "damaged_share": rec.damaged_share, "regime": regime}


def _regime_of(records) -> list:
    """The regime of every record: pre-damage while no point is damaged (damaged_share 0),
    then damaging up to the step of the largest force, post-peak after it."""
    if not records:
        return []
    i_peak = int(np.argmax([r.force for r in records]))
    return [REGIMES[0] if r.damaged_share == 0.0 else REGIMES[1] if i <= i_peak else REGIMES[2]
            for i, r in enumerate(records)]


def _median(values) -> float | None:
    values = list(values)
    return float(np.median(values)) if values else None


def regimes(steps: list) -> dict:
    """Per regime (of the rows of :func:`run_damage_case`): steps, accepted and rejected
    time, medians per step, the cost per Newton iteration (residual + Jacobian + linear
    solve per SNES iteration, and the whole step time per SNES iteration) and its ratio to
    the pre-damage regime's."""
    out = {}
    for name in REGIMES:
        rows = [s for s in steps if s["regime"] == name]
        newton = sum(s["snes_iterations"] for s in rows)
        work = sum(s["parts"].get(k, 0.0) for s in rows
                   for k in ("residual", "jacobian", "linear_solve"))
        wall = sum(s["wall"] for s in rows)
        out[name] = {
            "steps": len(rows),
            "accepted_time": wall,
            "rejected_attempts": sum(s["rejected_attempts"] for s in rows),
            "rejected_time": sum(s["rejected_time"] for s in rows),
            "rejected_iterations": sum(s["rejected_iterations"] for s in rows),
            "median_step_time": _median(s["wall"] for s in rows),
            "median_snes_iterations_per_step": _median(s["snes_iterations"] for s in rows),
            # Jacobian assemblies = LU factorizations (the fresh Newton iterations)
            "median_jacobians_per_step": _median(s["jacobians"] for s in rows),
            "median_stagger_passes": _median(s["stagger_passes"] for s in rows),
            "median_snes_iterations_per_solve": _median(
                i for s in rows for i in s["solve_iterations"]),
            "median_return_map_iterations": _median(s["return_map_iterations"] for s in rows),
            "newton_iterations": newton,
            "time_per_newton": work / newton if newton else None,
            "step_time_per_newton": wall / newton if newton else None,
            "return_map_time": sum(s["parts"].get("return_map", 0.0) for s in rows),
            "damaged_share_end": rows[-1]["damaged_share"] if rows else None,
        }
    ref = out[REGIMES[0]]
    for name in REGIMES:
        for key in ("time_per_newton", "step_time_per_newton"):
            a, b = out[name][key], ref[key]
            out[name][f"{key}_over_pre_damage"] = a / b if a is not None and b else None
    return out


def run_damage_case(comm, mesh: str = "h0.3", out_dir=None, stop_drop: float | None = None,
                    ) -> dict:
    """Run the quick plate's ladder case ``mesh`` to separation (or to a ``stop_drop``
    force drop); collective. Returns the bench.json entry (the same on every rank)."""
    from ..driver import CaseRun
    from ..studies import plate_hole

    case = plate_hole.ladder_case(mesh, quick=True)
    if stop_drop is not None:
        case = dataclasses.replace(case, stop_drop=stop_drop)
    out = Path(out_dir if out_dir is not None else "out/bench") / "damage"
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    comm.Barrier()
    t0 = time.perf_counter()
    run = CaseRun(case, out, comm, prefix="bench_damage_")
    driver_time = _time_calls(run, "after_step")
    result = run.run()
    comm.Barrier()
    wall = time.perf_counter() - t0
    records = run.records
    steps = [_step_row(r, g) for r, g in zip(records, _regime_of(records))]
    accepted = sum(s["wall"] for s in steps)
    rejected = sum(s["rejected_time"] for s in steps)
    newton = sum(s["snes_iterations"] for s in steps)
    newton_rejected = sum(s["rejected_iterations"] for s in steps)
    pk = result.peak
    return {
        "case": case.name, "mesh": mesh, "dofs": result.dofs, "cells": result.cells,
        "ranks": comm.size, "loadavg": load, "status": result.status,
        "separated": result.meta.get("separated"), "stop_drop": stop_drop,
        "peak_force": pk.force if pk else None, "u_c": pk.displacement if pk else None,
        "force_end_over_max": result.meta.get("force_end_over_max"),
        "wall": wall, "accepted_time": accepted, "rejected_time": rejected,
        "driver_time": driver_time[0],
        "other_time": max(0.0, wall - accepted - rejected - driver_time[0]),
        "rejected_share": rejected / wall if wall > 0 else None,
        # machine-independent: Newton iterations (Jacobian assemblies) of accepted and of
        # rejected attempts (wall times on a shared machine vary by 30 % from run to run)
        "newton_iterations": newton, "rejected_newton_iterations": newton_rejected,
        # numeric LU factorizations of the whole case, accepted and rejected attempts (one
        # per Newton iteration unless the linear solver reuses them)
        "factorizations": run.problem.solver.timings.factorizations,
        "rejected_iteration_share": (newton_rejected / (newton + newton_rejected)
                                     if newton + newton_rejected else None),
        "steps": steps, "regimes": regimes(steps),
    }


def _time_calls(obj, name: str) -> list:
    """Wrap the method ``name`` of ``obj`` (on the instance) so that the wall time of its
    calls adds up in the returned one-element list (s)."""
    inner, total = getattr(obj, name), [0.0]

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            total[0] += time.perf_counter() - t0

    setattr(obj, name, timed)
    return total
