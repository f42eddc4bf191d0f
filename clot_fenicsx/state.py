"""Internal variables at quadrature points: spaces, current and committed copies,
and vectorised evaluation of UFL expressions at every quadrature point.

Values are handled as point-major numpy arrays of shape ``(n_points, *shape)``, where the
points are those of all local cells (owned and ghost), so no scatter is needed after an
update as long as the inputs (displacement, Ybar, ...) are ghost-updated.
"""

from __future__ import annotations

import numpy as np
import ufl

from . import compat


class QuadratureLayout:
    """Quadrature rule of degree ``degree`` on every local cell of ``mesh``."""

    def __init__(self, mesh, degree: int):
        self.mesh = mesh
        self.degree = degree
        tdim = mesh.topology.dim
        imap = mesh.topology.index_map(tdim)
        self.num_cells = imap.size_local + imap.num_ghosts
        self.num_owned_cells = imap.size_local
        self.cells = np.arange(self.num_cells, dtype=np.int32)
        self.points, self.weights = compat.quadrature_rule(mesh.topology.cell_type, degree)
        self.points_per_cell = self.points.shape[0]
        self.num_points = self.num_cells * self.points_per_cell
        self._spaces = {}
        self._index_cache = {}

    @property
    def metadata(self) -> dict:
        return {"quadrature_degree": self.degree, "quadrature_scheme": "default"}

    def dx(self):
        return ufl.Measure("dx", domain=self.mesh, metadata=self.metadata)

    def space(self, shape: tuple):
        if shape not in self._spaces:
            el = compat.quadrature_element(self.mesh.ufl_cell(), self.degree, shape)
            V = compat.function_space(self.mesh, el)
            dofs = compat.cell_dofs(V)[: self.num_cells].ravel()
            bs = V.dofmap.index_map_bs
            self._spaces[shape] = (V, dofs, bs)
        return self._spaces[shape]

    def _indices(self, shape):
        """Entries of ``x.array`` in point-major order; None when that is the identity (the
        usual layout of a quadrature space), so get/set are plain slices. Built once."""
        if shape not in self._index_cache:
            _, dofs, bs = self.space(shape)
            idx = (dofs[:, None] * bs + np.arange(bs)[None, :]).ravel()
            self._index_cache[shape] = (
                None if np.array_equal(idx, np.arange(idx.size)) else idx, idx.size)
        return self._index_cache[shape]

    def function(self, shape: tuple, name: str):
        from dolfinx import fem

        V, _, _ = self.space(shape)
        f = fem.Function(V, name=name)
        return f

    def get(self, f, shape) -> np.ndarray:
        idx, n = self._indices(shape)
        values = f.x.array[:n].copy() if idx is None else f.x.array[idx]
        return values.reshape((self.num_points, *shape))

    def set(self, f, shape, values: np.ndarray) -> None:
        idx, n = self._indices(shape)
        if idx is None:
            f.x.array[:n] = np.asarray(values).reshape(-1)
        else:
            f.x.array[idx] = np.asarray(values).reshape(-1)

    def evaluator(self, expr):
        """A callable returning ``expr`` at all points as (n_points, *expr.ufl_shape)."""
        return ExpressionEvaluator(self, expr)


class ExpressionEvaluator:
    def __init__(self, layout: QuadratureLayout, expr):
        self.layout = layout
        self.shape = tuple(expr.ufl_shape)
        self._expr = compat.expression(expr, layout.points)

    def __call__(self) -> np.ndarray:
        # pass the mesh: without it every call traverses the whole UFL expression (~0.1 s)
        vals = compat.evaluate_expression_on_cells(self._expr, self.layout.cells,
                                                   mesh=self.layout.mesh)
        return np.asarray(vals).reshape((self.layout.num_points, *self.shape))


class InternalState:
    """Current (trial) and committed copies of every internal variable of a model."""

    def __init__(self, layout: QuadratureLayout, internal_variables):
        self.layout = layout
        self.specs = {iv.name: iv for iv in internal_variables}
        self.current = {}
        self.committed = {}
        for iv in internal_variables:
            self.current[iv.name] = layout.function(iv.shape, iv.name)
            self.committed[iv.name] = layout.function(iv.shape, iv.name + "_n")
            init = iv.initial_value(layout.num_points)
            layout.set(self.current[iv.name], iv.shape, init)
            layout.set(self.committed[iv.name], iv.shape, init)

    def get(self, name, committed=False) -> np.ndarray:
        f = (self.committed if committed else self.current)[name]
        return self.layout.get(f, self.specs[name].shape)

    def set(self, name, values) -> None:
        self.layout.set(self.current[name], self.specs[name].shape, values)

    def commit(self) -> None:
        for name, f in self.current.items():
            self.committed[name].x.array[:] = f.x.array

    def rollback(self) -> None:
        for name, f in self.committed.items():
            self.current[name].x.array[:] = f.x.array

    def snapshot(self) -> dict:
        return {name: f.x.array.copy() for name, f in self.current.items()}
