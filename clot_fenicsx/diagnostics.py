"""What a failed solve looked like: where the residual is, and the local state there.

``failure_summary(problem)`` is evaluated at the last Newton iterate of a step that could
not be solved (before the roll-back), and its one-line text ends the ``SimulationError``
message, e.g.::

    largest residual: Ybar at (3.42, 0.474) mm (|R| = 2.6e-03: u 1.7e-03, p 4.2e-04,
    Ybar 2.0e-03); min J = 0.832 (J/J_cp = 1.58) at (3.62, 0.296) mm; max d/d_cri = 0.997

These are the quantities that docs/fracture.md uses to tell the causes of a stagnating
Newton solve apart (a compaction point reached, a band of broken points, a field whose
equation does not converge). Collective: call on every rank; the text is the same on all.
"""

from __future__ import annotations

import numpy as np
import ufl
from mpi4py import MPI

FIELDS = ("u", "p", "Ybar")


class _Probe:
    """Dof coordinates per field and a compiled evaluator of (J, d) at quadrature points,
    built on first use (only when a run fails)."""

    def __init__(self, problem):
        W = problem.W
        self.fields = []
        n_owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        for i, name in enumerate(FIELDS):
            V, dofs = W.sub(i).collapse()
            dofs = np.asarray(dofs)
            x = V.tabulate_dof_coordinates()
            bs = V.dofmap.index_map_bs
            xs = np.repeat(x, bs, axis=0)[: dofs.size]
            owned = dofs < n_owned
            self.fields.append((name, dofs[owned], xs[owned]))
        f = problem.forms
        d = f.material.d if problem.state is not None else 0.0 * f.J
        self.values = problem.layout.evaluator(ufl.as_vector([f.J, d + 0.0 * f.J]))
        self.points = problem.layout.evaluator(ufl.SpatialCoordinate(problem.mesh))
        self.n_owned_points = problem.layout.num_owned_cells * problem.layout.points_per_cell


def _global_extreme(comm, value, where, largest=True):
    """(value, where) of the largest (or smallest) value over all ranks."""
    items = comm.allgather((value, where))
    items = [it for it in items if np.isfinite(it[0])]
    if not items:
        return float("nan"), None
    return (max if largest else min)(items, key=lambda it: it[0])


def _fmt(x):
    return "(" + ", ".join(f"{float(c):.3g}" for c in x[:2]) + ")"


def failure_summary(problem) -> str:
    """One line: the field and place of the largest residual entry, the residual norm per
    field, min J (and J/J_cp) with its place, and the largest d/d_cri."""
    comm = problem.mesh.comm
    probe = getattr(problem, "_failure_probe", None)
    if probe is None:
        probe = problem._failure_probe = _Probe(problem)
    r = problem.solver.current_residual()
    norms = {}
    best = (-1.0, None)
    for name, dofs, xs in probe.fields:
        part = r[dofs]
        norms[name] = np.sqrt(comm.allreduce(float(np.dot(part, part)), op=MPI.SUM))
        if part.size:
            k = int(np.argmax(np.abs(part)))
            if abs(part[k]) > best[0] or not np.isfinite(part[k]):
                best = (float(abs(part[k])), (name, xs[k]))
    value, where = _global_extreme(comm, *best)
    total = np.sqrt(sum(v * v for v in norms.values()))
    parts = ", ".join(f"{k} {v:.1e}" for k, v in norms.items())
    text = (f"largest residual: {where[0]} at {_fmt(where[1])} mm (|R| = {total:.2e}: {parts})"
            if where is not None else f"residual not finite (|R|: {parts})")
    vals = probe.values()[: probe.n_owned_points]
    pts = probe.points()[: probe.n_owned_points]
    J, d = vals[:, 0], vals[:, 1]
    if J.size and np.isfinite(J).any():
        i = int(np.nanargmin(J))
        minJ, at = float(J[i]), pts[i]
    else:
        minJ, at = float("nan"), None
    minJ, at = _global_extreme(comm, minJ, at, largest=False)
    J_cp = problem.model.n_0S
    if at is not None:
        ratio = f" (J/J_cp = {minJ / J_cp:.3g})" if J_cp else ""
        text += f"; min J = {minJ:.3g}{ratio} at {_fmt(at)} mm"
    d_cri = problem.model.critical_damage
    if d_cri and problem.state is not None:
        dmax = comm.allreduce(float(np.nanmax(d, initial=0.0)), op=MPI.MAX)
        text += f"; max d/d_cri = {dmax / d_cri:.3g}"
    return text


__all__ = ["failure_summary"]
