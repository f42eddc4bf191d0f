"""Small mesh and facet-tag builders shared by the solver tests.

Every builder returns ``(mesh, facet_tags, groups)`` with ``groups`` mapping boundary-group
names to tags, as :class:`clot_fenicsx.simulation.CoupledProblem` expects. Meshes come from
:mod:`clot_fenicsx.compat` (stable coordinate element). Collective on ``comm``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from dolfinx import fem
from dolfinx import mesh as dmesh
from mpi4py import MPI

from clot_fenicsx import compat


def tag_facets(msh, predicates: dict[str, Callable]):
    """Facet tags of the boundary facets selected by ``predicates`` (name -> x -> bool mask,
    as for ``dolfinx.mesh.locate_entities_boundary``); tags 1, 2, ... in the given order.
    A facet selected by two predicates keeps the first tag."""
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    groups, indices, values = {}, [], []
    seen = np.zeros(0, dtype=np.int32)
    for tag, (name, where) in enumerate(predicates.items(), start=1):
        facets = dmesh.locate_entities_boundary(msh, fdim, where)
        facets = np.setdiff1d(facets, seen).astype(np.int32)
        seen = np.union1d(seen, facets)
        groups[name] = tag
        indices.append(facets)
        values.append(np.full(facets.size, tag, dtype=np.int32))
    idx = np.concatenate(indices)
    val = np.concatenate(values)
    order = np.argsort(idx)
    return dmesh.meshtags(msh, fdim, idx[order], val[order]), groups


def tagged_rectangle(comm, L: float, H: float, nx: int, ny: int, diagonal: str = "right"):
    """[0, L] x [0, H] (mm) with groups left, right, bottom, top."""
    msh = compat.rectangle(comm, (0.0, 0.0), (L, H), nx, ny, diagonal=diagonal)
    tags, groups = tag_facets(msh, {
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], L),
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "top": lambda x: np.isclose(x[1], H),
    })
    return msh, tags, groups


def tagged_box(comm, L: float, H: float, T: float, n=(1, 1, 1)):
    """[0, L] x [0, H] x [0, T] (mm, tetrahedra) with groups left, right (x), bottom, top (y),
    back, front (z)."""
    msh = compat.box(comm, (0.0, 0.0, 0.0), (L, H, T), n)
    tags, groups = tag_facets(msh, {
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], L),
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "top": lambda x: np.isclose(x[1], H),
        "back": lambda x: np.isclose(x[2], 0.0),
        "front": lambda x: np.isclose(x[2], T),
    })
    return msh, tags, groups


def notched_half_strip(comm, W: float = 10.0, H: float = 10.0, notch: float = 2.0,
                       nx: int = 8, ny: int = 8):
    """Upper half of a strip [0, W] x [-H, H] with an edge notch of length ``notch`` on the
    symmetry line y = 0: groups ligament (y = 0, x > notch: the symmetry plane), notch (crack
    face, free), top, left, right."""
    msh = compat.rectangle(comm, (0.0, 0.0), (W, H), nx, ny)
    tags, groups = tag_facets(msh, {
        "ligament": lambda x: np.isclose(x[1], 0.0) & (x[0] > notch - 1e-9),
        "notch": lambda x: np.isclose(x[1], 0.0),
        "top": lambda x: np.isclose(x[1], H),
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], W),
    })
    return msh, tags, groups


# --- reading the solution ----------------------------------------------------------------------

class SubField:
    """Owned dof values and coordinates of one scalar sub-space of the mixed space, e.g.
    ``SubField(problem.W.sub(1), problem.w)`` for the pore pressure (collective to build)."""

    def __init__(self, W_sub, w):
        V, dofs = W_sub.collapse()
        self.w = w
        self.dofs = np.asarray(dofs)
        n_owned = V.dofmap.index_map.size_local * V.dofmap.index_map_bs
        self.owned = self.dofs[:n_owned]
        self.x = V.tabulate_dof_coordinates()[:n_owned]

    def values(self) -> np.ndarray:
        return self.w.x.array[self.owned]


def global_max(comm, a) -> float:
    a = np.asarray(a, dtype=float)
    return comm.allreduce(float(np.max(a)) if a.size else -np.inf, op=MPI.MAX)


def global_min(comm, a) -> float:
    a = np.asarray(a, dtype=float)
    return comm.allreduce(float(np.min(a)) if a.size else np.inf, op=MPI.MIN)


def integral(msh, expr, measure) -> float:
    """Global integral of a UFL expression (collective)."""
    value = fem.assemble_scalar(compat.form(expr * measure, name="test_integral"))
    return msh.comm.allreduce(value, op=MPI.SUM)


def grid_points(nx: int, ny: int, x=(0.0, 10.0), y=(-2.0, 2.0)) -> np.ndarray:
    """(nx+1)(ny+1) x 2 points of a structured grid on [x0, x1] x [y0, y1] (x-major)."""
    X, Y = np.meshgrid(np.linspace(*x, nx + 1), np.linspace(*y, ny + 1), indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel()])


def structured_snapshot(nx: int, ny: int, x=(0.0, 10.0), y=(-2.0, 2.0)):
    """A FieldSnapshot without fields on the structured grid, each square split into two
    triangles (for post-processing tests on synthetic fields)."""
    from clot_fenicsx.postprocess import FieldSnapshot

    pts = grid_points(nx, ny, x, y)
    idx = np.arange(pts.shape[0]).reshape(nx + 1, ny + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    cells = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return FieldSnapshot(pts, cells)
