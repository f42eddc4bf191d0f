"""Edge-notched plane-strain strip in tension, the specimen of demos/notched_strip.py.

A strip ``width`` wide and 2 x ``height`` high with an edge notch of ``notch_length`` a at mid
height, modelled by symmetry about y = 0: only the upper half [0, W] x [0, H] is meshed, and
the notch is the free part 0 <= x < a of the symmetry line (a sharp, zero-width crack)::

    (0, H) ________top________ (W, H)
          |                   |
     left |                   | right
          |                   |
          |____.______________|
    (0, 0) notch (a, 0) ligament (W, 0)

Boundary groups (tags 1-5 in this order, as the demo's ``tag_boundary`` call): ``ligament``
(y = 0, x >= a: the symmetry plane ahead of the notch), ``notch`` (y = 0, x < a: the free
notch face), ``top`` (y = H, the grip), ``left``, ``right``; surface group ``specimen`` (tag
6, every cell).

The mesh is not made by gmsh but by dolfinx (``compat.rectangle``): a structured mesh of nx x
ny rectangles, each cut into two triangles ("right" diagonals). ``cells`` (the demo's
``--cells``) gives nx = ny = cells; without it nx = ceil(W / h_min), ny = ceil(H / h_min). The
mesh is uniform, so the whole strip is the refinement box.

The facets are named by :func:`clot_fenicsx.boundary.tag_boundary` with the demo's predicates,
so the groups are the demo's facet for facet. ``tag_boundary`` takes a facet when BOTH its
vertices satisfy a predicate, so the facet of y = 0 that ends at the notch tip (from x = a - h
to a) is in neither ``ligament`` (x >= a) nor ``notch`` (x < a): it is left untagged, as in
the demo (traction free and impermeable there instead of drained). With a on a grid line, the
ligament has (W - a)/h facets and the notch a/h - 1.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from meshes.common import (
    THICKNESS,
    MeshSizes,
    RefinementBox,
    Specimen,
    SpecimenError,
    check_positive,
    replace_dimensions,
)

__all__ = ["GROUPS", "NAME", "RESOLUTIONS", "NotchedStripDimensions", "build", "predicates"]

logger = logging.getLogger(__name__)

NAME = "notched_strip"

#: Physical-group names: boundary groups (tags 1-5), then the surface group (tag 6).
GROUPS = ("ligament", "notch", "top", "left", "right", "specimen")

#: Tolerance (mm) of the demo's predicates on x = a.
_TOL = 1e-9


@dataclass(frozen=True)
class NotchedStripDimensions:
    """Geometry of the meshed upper half of the notched strip, mm (demos/notched_strip.py).

    Attributes:
        width: strip width along x (the notch direction), W.
        height: height of the meshed upper half, H (the full strip is 2H high).
        notch_length: edge notch length from the left edge along y = 0, a.
    """

    width: float = 10.0
    height: float = 10.0
    notch_length: float = 2.0

    def __post_init__(self):
        owner = "NotchedStripDimensions"
        check_positive(owner, width=self.width, height=self.height,
                       notch_length=self.notch_length)
        if self.notch_length >= self.width:
            raise SpecimenError(f"{owner}: notch_length = {self.notch_length} mm must be < "
                                f"width = {self.width} mm")

    @property
    def ligament(self) -> float:
        """Uncracked width ahead of the notch tip, mm."""
        return self.width - self.notch_length

    @property
    def notch_tip(self) -> tuple[float, float]:
        """Notch tip, mm."""
        return (self.notch_length, 0.0)


#: Element sizes (mm), the grid spacing: "quick" and "default" are both the demo's mesh (20
#: cells per side of the 10 mm half strip, 800 triangles), which is small enough for CI.
RESOLUTIONS: dict[str, MeshSizes] = {
    "quick": MeshSizes(h_min=0.5, h_max=0.5),
    "default": MeshSizes(h_min=0.5, h_max=0.5),
}


def predicates(dim: NotchedStripDimensions) -> dict:
    """The demo's ``tag_boundary`` predicates (name -> predicate on coordinates x (3, N)),
    in tag order; a facet is taken when both its vertices satisfy one (the first one: the
    facet beyond the tip, with a vertex at x = a, is ligament)."""
    W, H, a = dim.width, dim.height, dim.notch_length
    return {
        "ligament": lambda x: np.isclose(x[1], 0.0) & (x[0] >= a - _TOL),
        # <= a: the facet that ends at the notch tip is a notch face (drained) too
        "notch": lambda x: np.isclose(x[1], 0.0) & (x[0] <= a + _TOL),
        "top": lambda x: np.isclose(x[1], H),
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], W),
    }


def _cell_counts(dim: NotchedStripDimensions, h_min: float,
                 cells: int | None) -> tuple[int, int]:
    if cells is not None:
        if isinstance(cells, bool) or not isinstance(cells, (int, np.integer)) or cells < 1:
            raise SpecimenError(f"{NAME}: cells = {cells!r}; must be an integer >= 1 (cells "
                                "per side of the half strip)")
        return int(cells), int(cells)
    # ceil with a little slack so that W / h_min = 20.000000000000004 gives 20
    return (max(1, math.ceil(dim.width / h_min - 1e-9)),
            max(1, math.ceil(dim.height / h_min - 1e-9)))


def build(comm=None, h_min: float = 0.5, h_max: float = 0.5, h_hole: float | None = None,
          transition: float | None = None, *, dimensions: NotchedStripDimensions | None = None,
          cells: int | None = None, write_msh: str | Path | None = None, verbosity: int = 0,
          **dimension_overrides: float) -> Specimen:
    """Mesh the upper half of the notched strip (collective; no gmsh).

    Args:
        comm: MPI communicator (default COMM_WORLD).
        h_min: grid spacing, mm: nx = ceil(W / h_min), ny = ceil(H / h_min) (ignored when
            ``cells`` is given).
        h_max: must be >= h_min (the mesh is uniform at h_min; accepted for a uniform
            signature with the other builders).
        h_hole: must be None (no holes).
        transition: must be None (no graded layer: the mesh is uniform).
        dimensions: a :class:`NotchedStripDimensions` (default: the demo's values).
        cells: cells per side, nx = ny = cells (the demo's ``--cells``, default there 20);
            overrides h_min and h_max.
        write_msh: must be None (the mesh is made by dolfinx, not gmsh).
        verbosity: ignored (no gmsh).
        **dimension_overrides: fields of :class:`NotchedStripDimensions`, e.g. ``width=12``.

    Returns:
        :class:`~meshes.common.Specimen` with groups :data:`GROUPS`; ``sizes`` holds the grid
        spacing actually used (h_min = min(W/nx, H/ny), h_max = max(W/nx, H/ny); the
        triangles' diagonals are longer by up to sqrt(2)), ``refinement`` the whole strip.
    """
    from dolfinx import mesh as dmesh
    from mpi4py import MPI

    from clot_fenicsx import compat
    from clot_fenicsx.boundary import tag_boundary

    dim = replace_dimensions(NotchedStripDimensions, dimensions, dimension_overrides)
    if h_hole is not None:
        raise SpecimenError(f"{NAME}: h_hole = {h_hole!r}, but the specimen has no holes")
    if transition is not None:
        raise SpecimenError(f"{NAME}: transition = {transition!r}, but the mesh is uniform "
                            "(no graded layer); leave it None")
    if write_msh is not None:
        raise SpecimenError(f"{NAME}: write_msh = {str(write_msh)!r} is not supported: the "
                            "strip is meshed by dolfinx (compat.rectangle), not by gmsh")
    if cells is None:
        MeshSizes(h_min=h_min, h_max=h_max)  # validates both (SpecimenError naming the field)
    nx, ny = _cell_counts(dim, h_min, cells)
    hx, hy = dim.width / nx, dim.height / ny
    sizes = MeshSizes(h_min=min(hx, hy), h_max=max(hx, hy))
    box = RefinementBox(x_min=0.0, x_max=dim.width, y_min=0.0, y_max=dim.height)

    if comm is None:
        comm = MPI.COMM_WORLD
    t0 = time.perf_counter()
    msh = compat.rectangle(comm, (0.0, 0.0), (dim.width, dim.height), nx, ny)
    facet_tags, boundary = tag_boundary(msh, predicates(dim))
    tdim = msh.topology.dim
    cell_map = msh.topology.index_map(tdim)
    num_cells = cell_map.size_local + cell_map.num_ghosts
    surface_tag = max(boundary.values()) + 1
    cell_tags = dmesh.meshtags(msh, tdim, np.arange(num_cells, dtype=np.int32),
                               np.full(num_cells, surface_tag, dtype=np.int32))
    groups = dict(boundary) | {"specimen": surface_tag}
    dims = {name: tdim - 1 for name in boundary} | {"specimen": tdim}
    build_time = time.perf_counter() - t0
    specimen = Specimen(name=NAME, mesh=msh, facet_tags=facet_tags, cell_tags=cell_tags,
                        groups=groups, group_dims=dims, dimensions=dim, sizes=sizes,
                        refinement=box, thickness=THICKNESS, build_time=build_time)
    if comm.rank == 0:
        logger.info("%s: %d x %d grid, %d cells, h %.3g mm, %.2f s", NAME, nx, ny,
                    specimen.num_cells_global(), sizes.h_max, build_time)
    return specimen
