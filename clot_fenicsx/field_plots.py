r"""Field snapshots gathered on rank 0 and contour plots of them (pyvista, off-screen); the
curves of material-point results are plotted by :mod:`clot_fenicsx.curve_plots`.

:class:`SnapshotProbe` compiles, once per problem, the projections of the fields to plot --
cell averages (DG0, the exact L2 projection of :class:`clot_fenicsx.io.CellAverage`) of damage,
void ratio, fluid fraction, Darcy velocity and J, and the vertex values (P1) of u, p and Ybar
-- and :meth:`SnapshotProbe.take` gathers them with the mesh to rank 0 as a
:class:`clot_fenicsx.postprocess.FieldSnapshot` (``None`` on the other ranks). It is
collective: call it on every rank. Owned cells only are gathered, so a snapshot is the same on
any number of ranks (up to the order of the cells).

:func:`plot_field` draws one field of one or several snapshots side by side (shared colour
range, colour bar with the unit, axes in mm), on the deformed (x = X + u) or undeformed mesh;
:func:`plot_vectors` draws the fluid velocity as arrows in a window (Fig. 17b). Call the plot
functions on rank 0 only.

The field is rendered by pyvista off-screen through EGL
(``VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow``, set here unless the environment sets it)
with a parallel camera fitted to the plotted region, and the image is placed in a matplotlib
figure at its true extent in mm, which adds the axes, titles and the colour bar. VTK's own
scalar bar is not used: with the vtk 9.7 wheel, any ``vtkScalarBarActor`` aborts the process
(``std::bad_alloc`` in ``vtk::is_printf_format``) once dolfinx has been imported before vtk
-- as in every simulation script -- while rendering the mesh itself is unaffected.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .postprocess import FieldSnapshot

__all__ = ["FIELD_STYLES", "FieldStyle", "SnapshotProbe", "plot_field", "plot_vectors"]


@dataclass(frozen=True)
class FieldStyle:
    """How a field is shown: colour-bar title, unit, factor from model units, colour map."""

    title: str
    unit: str
    factor: float = 1.0
    cmap: str = "viridis"
    magnitude: bool = False  # plot |v| of a vector field


#: Plot styles of the snapshot fields (model units mm, MPa, s).
FIELD_STYLES = {
    "damage": FieldStyle("damage d", "-", 1.0, "inferno_r"),
    "p": FieldStyle("pore pressure p", "kPa", 1e3, "coolwarm"),
    "Ybar": FieldStyle("nonlocal driving force Ybar", "-", 1.0, "viridis"),
    "fluid_fraction": FieldStyle("fluid volume fraction n^F", "-", 1.0, "Blues"),
    "void_ratio": FieldStyle("void ratio e", "-", 1.0, "Blues"),
    "darcy_velocity": FieldStyle("fluid velocity |w_F|", "um/s", 1e3, "plasma", True),
    "J": FieldStyle("volume ratio J", "-", 1.0, "viridis"),
    "u": FieldStyle("displacement |u|", "mm", 1.0, "viridis", True),
}

_CELL_FIELDS = ("damage", "void_ratio", "fluid_fraction", "darcy_velocity", "J")
_POINT_FIELDS = ("u", "p", "Ybar")


class SnapshotProbe:
    """Compiled field projections of a :class:`~clot_fenicsx.simulation.CoupledProblem` and
    their gathering to rank 0. Collective (construction and :meth:`take`)."""

    def __init__(self, problem, cell_fields=_CELL_FIELDS, point_fields=_POINT_FIELDS):
        from dolfinx import fem

        from . import compat
        from .io import CellAverage

        self.problem = problem
        mesh = problem.mesh
        self.comm = mesh.comm
        exprs = problem.output_fields()
        self._cell = {}
        for name in cell_fields:
            if name in exprs:
                self._cell[name] = CellAverage(mesh, exprs[name], f"snapshot_{name}", problem.dx)
        W = problem.W
        cell = mesh.ufl_cell()
        self._n_owned = mesh.topology.index_map(mesh.topology.dim).size_local
        self._point = {}
        index = {"u": 0, "p": 1, "Ybar": 2}
        for name in point_fields:
            Vi, dofs = W.sub(index[name]).collapse()
            f = fem.Function(Vi, name=name)
            target = None
            if name == "u":  # P2 -> P1 at the vertices
                V1 = compat.function_space(mesh, compat.vector_element(cell, 1,
                                                                        dim=mesh.geometry.dim))
                target = fem.Function(V1, name="u1")
            self._point[name] = (f, np.asarray(dofs), target)
        geo = compat.geometry_dofmap(mesh)[: self._n_owned]
        x_local = mesh.geometry.x[geo.ravel(), :2]  # (3 n, 2) in cell order
        gathered = self.comm.gather(x_local, root=0)
        self._inverse = None
        self._points = None
        if self.comm.rank == 0:
            x_all = np.concatenate(gathered)
            scale = max(1.0, float(np.ptp(x_all)))
            key = np.round(x_all / (1e-9 * scale)).astype(np.int64)
            _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
            self._points = x_all[first]
            self._inverse = inverse.ravel()
            self._cells = self._inverse.reshape(-1, 3)

    def _vertex_values(self, name) -> np.ndarray:
        from . import compat

        f, dofs, target = self._point[name]
        f.x.array[:] = self.problem.w.x.array[dofs]
        f.x.scatter_forward()
        g = f
        if target is not None:
            target.interpolate(f)
            g = target
        V = g.function_space
        bs = V.dofmap.index_map_bs
        cd = compat.cell_dofs(V)[: self._n_owned]  # P1: vertex order = geometry order
        vals = g.x.array.reshape(-1, bs)[cd.ravel()]
        return vals if bs > 1 else vals.ravel()

    def take(self, time: float = 0.0, displacement: float = 0.0,
             label: str = "") -> FieldSnapshot | None:
        """The fields at the current solution ``problem.w`` (and internal state); a
        FieldSnapshot on rank 0, None elsewhere. Collective."""
        local_cell = {}
        for name, ca in self._cell.items():
            fn = ca.update()
            bs = fn.function_space.dofmap.index_map_bs
            v = fn.x.array[: self._n_owned * bs].reshape(self._n_owned, bs)
            local_cell[name] = v if bs > 1 else v.ravel()
        local_point = {name: self._vertex_values(name) for name in self._point}
        cell_g = self.comm.gather(local_cell, root=0)
        point_g = self.comm.gather(local_point, root=0)
        if self.comm.rank != 0:
            return None
        cell_data = {k: np.concatenate([g[k] for g in cell_g]) for k in self._cell}
        point_data = {}
        n = len(self._points)
        for k in self._point:
            vals = np.concatenate([g[k] for g in point_g])
            out = np.zeros((n,) + vals.shape[1:])
            out[self._inverse] = vals  # duplicates carry the same (continuous) value
            point_data[k] = out
        return FieldSnapshot(self._points.copy(), self._cells.copy(), point_data, cell_data,
                             float(time), float(displacement), label)


# --------------------------------------------------------------------------- plotting

def _pyvista():
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista

    pyvista.OFF_SCREEN = True
    return pyvista


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _values(snapshot: FieldSnapshot, name: str, style: FieldStyle):
    if name in snapshot.cell_data:
        v, where = np.asarray(snapshot.cell_data[name], dtype=float), "cell"
    elif name in snapshot.point_data:
        v, where = np.asarray(snapshot.point_data[name], dtype=float), "point"
    else:
        raise KeyError(f"snapshot has no field {name!r}")
    if v.ndim > 1:
        v = np.linalg.norm(v, axis=1)
    return v * style.factor, where


def _xy(snapshot: FieldSnapshot, deformed: bool) -> np.ndarray:
    if deformed and "u" in snapshot.point_data:
        return snapshot.deformed_points()
    return snapshot.points


def _polydata(pv, snapshot: FieldSnapshot, deformed: bool):
    xy = _xy(snapshot, deformed)
    pts = np.column_stack([xy, np.zeros(len(xy))])
    faces = np.column_stack([np.full(snapshot.num_cells, 3), snapshot.cells]).ravel()
    return pv.PolyData(pts, faces)


def _render(pv, grid, bounds, pixels_per_mm, *, scalars=None, cmap=None, clim=None,
            show_edges=False, extra=()):
    """Render ``grid`` (and ``extra`` (mesh, kwargs) pairs) with a parallel camera looking
    down z onto ``bounds`` = (x0, x1, y0, y1); returns (image, extent in mm)."""
    x0, x1, y0, y1 = bounds
    w, h = max(x1 - x0, 1e-9), max(y1 - y0, 1e-9)
    scale = pixels_per_mm
    size = (int(np.clip(w * scale, 80, 2400)), int(np.clip(h * scale, 80, 2400)))
    plotter = pv.Plotter(off_screen=True, window_size=size)
    plotter.set_background("white")
    plotter.add_mesh(grid, scalars=scalars, cmap=cmap, clim=clim, show_edges=show_edges,
                     edge_color="grey", line_width=0.3, show_scalar_bar=False,
                     lighting=False)
    for mesh, kwargs in extra:
        plotter.add_mesh(mesh, show_scalar_bar=False, **kwargs)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    cam = plotter.camera
    cam.parallel_projection = True
    cam.focal_point = (cx, cy, 0.0)
    cam.position = (cx, cy, 10.0 * max(w, h))
    cam.up = (0.0, 1.0, 0.0)
    cam.parallel_scale = 0.5 * max(h, w * size[1] / size[0])
    plotter.renderer.ResetCameraClippingRange()
    img = plotter.screenshot(return_img=True)
    plotter.close()
    half_h = cam.parallel_scale
    half_w = half_h * img.shape[1] / img.shape[0]
    return img, (cx - half_w, cx + half_w, cy - half_h, cy + half_h)


def _bounds(xy, window):
    if window is not None:
        return tuple(float(v) for v in window)
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    pad = 0.02 * float(np.max(hi - lo))
    return (lo[0] - pad, hi[0] + pad, lo[1] - pad, hi[1] + pad)


def plot_field(snapshots, name: str, path, *, deformed: bool = True, titles=None,
               clim=None, style: FieldStyle | None = None, window=None,
               show_edges: bool = False, suptitle: str | None = None,
               panel_width: float = 3.2, pixels: int = 900) -> Path:
    """Contour plot of field ``name`` of one or several snapshots side by side (PNG).

    ``clim``: colour range in plotted units (default: common min/max of all panels);
    ``window``: (x_min, x_max, y_min, y_max) in mm, in the plotted (deformed if ``deformed``)
    coordinates (default: the whole mesh); ``titles``: one per snapshot (default: labels);
    ``pixels``: rendered size of the longer side of a panel. Rank 0 only.
    """
    pv = _pyvista()
    plt = _pyplot()
    from matplotlib import cm, colors

    snaps = [snapshots] if isinstance(snapshots, FieldSnapshot) else list(snapshots)
    style = style or FIELD_STYLES.get(name, FieldStyle(name, "-"))
    titles = list(titles) if titles is not None else [s.label for s in snaps]
    vals = [_values(s, name, style) for s in snaps]
    if clim is None:
        lo = min(float(np.nanmin(v)) for v, _ in vals)
        hi = max(float(np.nanmax(v)) for v, _ in vals)
        clim = (lo, hi)
    if not clim[1] > clim[0]:
        clim = (clim[0], clim[0] + max(abs(clim[0]), 1.0) * 1e-6)
    images = []
    for s, (v, where) in zip(snaps, vals):
        xy = _xy(s, deformed)
        b = _bounds(xy, window)
        grid = _polydata(pv, s, deformed)
        (grid.cell_data if where == "cell" else grid.point_data)[name] = v
        ppm = pixels / max(b[1] - b[0], b[3] - b[2])
        images.append(_render(pv, grid, b, ppm, scalars=name, cmap=style.cmap, clim=clim,
                              show_edges=show_edges) + (b,))
    n = len(snaps)
    aspect = max((b[3] - b[2]) / (b[1] - b[0]) for _, _, b in images)
    height = min(max(panel_width * aspect, 2.0), 7.0) + 1.2
    fig, axes = plt.subplots(1, n, figsize=(panel_width * n + 1.0, height), squeeze=False,
                             constrained_layout=True)
    for ax, (img, extent, b), title in zip(axes[0], images, titles + [""] * n):
        ax.imshow(img, extent=extent, origin="upper", interpolation="antialiased")
        ax.set_xlim(b[0], b[1])
        ax.set_ylim(b[2], b[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x (mm)")
        ax.set_title(title, fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0][0].set_ylabel("y (mm)" + (" (deformed)" if deformed else " (undeformed)"))
    mappable = cm.ScalarMappable(norm=colors.Normalize(*clim), cmap=style.cmap)
    fig.colorbar(mappable, ax=list(axes[0]), orientation="vertical", shrink=0.85,
                 label=f"{style.title} ({style.unit})")
    if suptitle:
        fig.suptitle(suptitle, fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def plot_vectors(snapshot: FieldSnapshot, path, name: str = "darcy_velocity", *, window=None,
                 deformed: bool = True, max_arrows: int = 400, title: str = "",
                 pixels: int = 900) -> Path:
    """Magnitude contour of a DG0 vector field with arrows (direction, length ~ magnitude) at
    cell centroids in ``window`` (at most ``max_arrows``, thinned uniformly), e.g. the fluid
    velocity around a crack tip (Fig. 17b). Rank 0 only."""
    pv = _pyvista()
    plt = _pyplot()
    from matplotlib import cm, colors

    style = FIELD_STYLES.get(name, FieldStyle(name, "-", magnitude=True))
    v = np.asarray(snapshot.cell_data[name], dtype=float)[:, :2] * style.factor
    mag = np.linalg.norm(v, axis=1)
    xy = _xy(snapshot, deformed)
    b = _bounds(xy, window)
    centres = xy[snapshot.cells].mean(axis=1)
    sel = ((centres[:, 0] >= b[0]) & (centres[:, 0] <= b[1])
           & (centres[:, 1] >= b[2]) & (centres[:, 1] <= b[3]))
    clim = (0.0, float(mag[sel].max()) if sel.any() and mag[sel].max() > 0 else 1.0)
    grid = _polydata(pv, snapshot, deformed)
    grid.cell_data["magnitude"] = mag
    ppm = pixels / max(b[1] - b[0], b[3] - b[2])
    img, extent = _render(pv, grid, b, ppm, scalars="magnitude", cmap=style.cmap, clim=clim)
    fig, ax = plt.subplots(figsize=(5.6, 5.6 * (b[3] - b[2]) / (b[1] - b[0]) + 0.8),
                           constrained_layout=True)
    ax.imshow(img, extent=extent, origin="upper")
    idx = np.flatnonzero(sel)
    if idx.size > max_arrows:
        idx = idx[np.linspace(0, idx.size - 1, max_arrows).astype(int)]
    if idx.size:
        ax.quiver(centres[idx, 0], centres[idx, 1], v[idx, 0], v[idx, 1], color="black",
                  angles="xy", pivot="mid", width=0.003)
    ax.set_xlim(b[0], b[1])
    ax.set_ylim(b[2], b[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)" + (" (deformed)" if deformed else ""))
    ax.set_title(title, fontsize=9)
    fig.colorbar(cm.ScalarMappable(norm=colors.Normalize(*clim), cmap=style.cmap), ax=ax,
                 shrink=0.85, label=f"{style.title} ({style.unit})")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path
