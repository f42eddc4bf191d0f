"""Output: the force-displacement history as CSV (rank 0) and fields as XDMF.

Quadrature data and other pointwise expressions are never written raw: they are projected
to cell averages (DG0, an exact L2 projection with a diagonal mass matrix), and the
displacement is interpolated to P1 (what XDMF can show).
"""

from __future__ import annotations

import csv
import math
import os
from pathlib import Path

import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from dolfinx.io import XDMFFile
from petsc4py import PETSc

from . import compat


class HistoryWriter:
    """CSV rows written and flushed by rank 0 as they come (nothing is lost on a crash).

    ``comments``: metadata written above the column names as ``# key: value`` lines (read
    the file with :func:`read_history` or ``pandas.read_csv(path, comment="#")``)."""

    def __init__(self, path, columns, comm, comments: dict | None = None):
        self.columns = list(columns)
        self.comm = comm
        self.path = Path(path)
        self._fh = None
        if comm.rank == 0:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._fh = open(self.path, "w", newline="")
            for key, value in (comments or {}).items():
                text = " ".join(str(value).split())  # one line per entry
                self._fh.write(f"# {key}: {text}\n")
            self._writer = csv.writer(self._fh)
            self._writer.writerow(self.columns)
            self._fh.flush()

    def write(self, row: dict) -> None:
        if self._fh is not None:
            self._writer.writerow([_fmt(row[c]) for c in self.columns])
            self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None


def read_history(path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Columns (name -> float array) and metadata (the ``# key: value`` lines) of a
    history.csv written by :class:`HistoryWriter`."""
    meta, rows, names = {}, [], None
    with open(path, newline="") as fh:
        for line in fh:
            if line.startswith("#"):
                key, _, value = line[1:].partition(":")
                meta[key.strip()] = value.strip()
            elif names is None:
                names = next(csv.reader([line]))
            elif line.strip():
                rows.append([float(v) for v in next(csv.reader([line]))])
    if names is None:
        raise ValueError(f"{path}: no column names (not a history file)")
    data = np.array(rows, dtype=float).reshape(len(rows), len(names))
    return {n: data[:, i] for i, n in enumerate(names)}, meta


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.10g}"
    return v


class CellAverage:
    """Exact L2 projection of a UFL expression onto DG0 (cell averages)."""

    def __init__(self, mesh, expr, name, dx):
        shape = expr.ufl_shape
        cell = mesh.ufl_cell()
        if shape == ():
            el = compat.scalar_element(cell, 0, family="DG")
        elif len(shape) == 1:
            el = compat.vector_element(cell, 0, family="DG", dim=shape[0])
        else:
            el = compat.tensor_element(cell, 0, family="DG", shape=shape)
        V = compat.function_space(mesh, el)
        self.function = fem.Function(V, name=name)
        v = ufl.TestFunction(V)
        self._L = compat.form(ufl.inner(expr, v) * dx, name=f"output_{name}")
        one = ufl.TestFunction(compat.function_space(mesh, compat.scalar_element(cell, 0, "DG")))
        vol = fem_petsc.assemble_vector(compat.form(one * ufl.dx(domain=mesh), name="cell_volume"))
        vol.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        self._vol = vol.array.copy()
        self._bs = V.dofmap.index_map_bs
        self._b = fem_petsc.create_vector(self._L)

    def update(self):
        with self._b.localForm() as bl:
            bl.set(0.0)
        fem_petsc.assemble_vector(self._b, self._L)
        self._b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        n = self._vol.size
        arr = self._b.array.reshape(n, self._bs) / self._vol[:, None]
        self.function.x.array[: arr.size] = arr.ravel()
        self.function.x.scatter_forward()
        return self.function


class FieldWriter:
    """Writes u (P1), p, Ybar (P1) and projected DG0 fields to one XDMF time series."""

    def __init__(self, path, mesh, w, derived: dict, dx):
        self.mesh = mesh
        self.w = w
        self.path = Path(path)
        if mesh.comm.rank == 0:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        mesh.comm.barrier()
        gdim = mesh.geometry.dim
        cell = mesh.ufl_cell()
        self._u1 = fem.Function(
            compat.function_space(mesh, compat.vector_element(cell, 1, dim=gdim)), name="u"
        )
        W = w.function_space
        self._subs = []
        for i, name in ((1, "p"), (2, "Ybar")):
            Vi, dofs = W.sub(i).collapse()
            self._subs.append((fem.Function(Vi, name=name), np.asarray(dofs)))
        Vu, udofs = W.sub(0).collapse()
        self._u2 = fem.Function(Vu, name="u_P2")
        self._udofs = np.asarray(udofs)
        self._derived = [CellAverage(mesh, e, name, dx) for name, e in derived.items()]
        self._file = XDMFFile(mesh.comm, os.fspath(self.path), "w")
        self._file.write_mesh(mesh)

    def write(self, t: float) -> None:
        self._u2.x.array[:] = self.w.x.array[self._udofs]
        self._u1.interpolate(self._u2)
        self._file.write_function(self._u1, t)
        for f, dofs in self._subs:
            f.x.array[:] = self.w.x.array[dofs]
            self._file.write_function(f, t)
        for ca in self._derived:
            self._file.write_function(ca.update(), t)

    def fields(self) -> dict:
        """The latest output functions by name (u P1, p, Ybar, derived DG0 fields)."""
        out = {"u": self._u1}
        out.update({f.name: f for f, _ in self._subs})
        out.update({ca.function.name: ca.function for ca in self._derived})
        return out

    def close(self) -> None:
        self._file.close()


def jsonable(x):
    """``x`` with numpy scalars and arrays as Python numbers and lists, tuples as lists, dict
    keys as strings, and non-finite floats as None: what ``json.dump`` writes as valid JSON."""
    if isinstance(x, dict):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    return x
