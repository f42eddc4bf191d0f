"""A :class:`~meshes.common.Specimen` from a gmsh ``.msh`` file with named physical groups.

:func:`read_msh` opens the file with the gmsh API on one rank only (as the builders mesh on
one rank), checks it, broadcasts the physical-group names, tags and dimensions (and any error,
which is then raised on every rank), and distributes the mesh with
:func:`clot_fenicsx.compat.model_to_mesh`.

What is read:

* the cells of the physical groups of the highest dimension, which must be 2 (3-node
  triangles in the plane z = 0: a 2D plane-strain mesh, gdim 2) or 3 (4-node tetrahedra: a 3D
  mesh, gdim 3); every element of that dimension must be in exactly one such group (gmsh
  writes only the elements of physical groups unless Mesh.SaveAll is set);
* the facets of the physical groups one dimension lower (2-node lines in 2D, 3-node triangles
  in 3D) as facet tags; a facet in no group is untagged;
* physical groups of still lower dimension (points; curves of a 3D mesh) are not tags of the
  dolfinx mesh: they are left out of ``groups`` (a warning names them).

Every group must have a name, names and tags must be unique (tags across dimensions too, as
for the builders' specimens). Units: the file's coordinates are taken as mm.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import math
import time
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from meshes.common import (
    THICKNESS,
    MeshSizes,
    RefinementBox,
    Specimen,
    SpecimenError,
    check_positive,
    gmsh_session,
)

__all__ = ["MeshFileSpecimen", "read_msh"]

logger = logging.getLogger(__name__)

#: cell dimension -> {dimension: (gmsh element type, what it is)} of the supported meshes.
_SUPPORTED = {
    2: {2: (2, "3-node triangles"), 1: (1, "2-node lines")},
    3: {3: (4, "4-node tetrahedra"), 2: (2, "3-node triangles")},
}
_WHAT_IS_SUPPORTED = ("supported: first-order simplex meshes, i.e. 3-node triangles in the plane "
                      "z = 0 with 2-node lines as boundary groups (2D, plane strain), or 4-node "
                      "tetrahedra with 3-node triangles as boundary groups (3D); mesh with "
                      "Mesh.ElementOrder = 1 and without recombination into quadrilaterals")


@dataclasses.dataclass(frozen=True, eq=False)
class MeshFileSpecimen(Specimen):
    """A :class:`Specimen` read by :func:`read_msh`: the same fields (``dimensions`` is None),
    with the boundary groups those of dimension ``mesh.topology.dim - 1`` (1 for a triangle
    mesh, 2 for a tetrahedral one) instead of always 1."""

    @property
    def facet_dim(self) -> int:
        return self.mesh.topology.dim - 1

    @property
    def boundary_groups(self) -> dict[str, int]:
        """Name -> tag of the boundary (facet) groups."""
        return {n: t for n, t in self.groups.items() if self.group_dims[n] == self.facet_dim}

    def facets(self, name: str) -> np.ndarray:
        """Local indices (owned and ghost) of the facets of the boundary group ``name``."""
        tag = self.tag(name)
        if self.group_dims[name] != self.facet_dim:
            raise KeyError(f"{self.name}: {name!r} is a group of cells, not of facets")
        return self.facet_tags.indices[self.facet_tags.values == tag]


def _type_names(gmsh, types) -> str:
    return ", ".join(f"{gmsh.model.mesh.getElementProperties(int(t))[0]} (gmsh type {int(t)})"
                     for t in types)


def _inspect(gmsh, path: Path, gdim: int | None) -> tuple[dict[str, int], dict[str, int], int]:
    """Check the opened model; (name -> tag, name -> dim, cell dimension). Raises
    :class:`SpecimenError` naming the file, what is wrong and what would be right."""
    model = gmsh.model
    where = f"{path}"
    physical = sorted(model.getPhysicalGroups())
    if not physical:
        raise SpecimenError(
            f"{where}: the file has no physical groups. The mesh is made of the elements of the "
            "physical groups of the highest dimension and its boundaries are named by those one "
            "dimension lower: add named groups, e.g. Physical Surface(\"specimen\") = {1}; "
            "Physical Curve(\"top\") = {3}; in the .geo file (or gmsh.model.addPhysicalGroup "
            "and setPhysicalName) and write the .msh again")
    tdim = max(d for d, _ in physical)
    if tdim not in _SUPPORTED:
        raise SpecimenError(f"{where}: the highest physical group dimension is {tdim}; need a "
                            "physical surface (2D mesh) or volume (3D mesh) group; "
                            + _WHAT_IS_SUPPORTED)
    names: dict[tuple[int, int], str] = {}
    for d, t in physical:
        name = model.getPhysicalName(d, t)
        if not name:
            raise SpecimenError(
                f"{where}: physical group {t} of dimension {d} has no name; every physical group "
                f"must be named, e.g. Physical {('Point', 'Curve', 'Surface', 'Volume')[d]}"
                f"(\"name\") = {{...}}; in the .geo file (or gmsh.model.setPhysicalName)")
        names[(d, t)] = name
    seen_names: dict[str, tuple[int, int]] = {}
    seen_tags: dict[int, str] = {}
    for (d, t), name in names.items():
        if name in seen_names:
            raise SpecimenError(f"{where}: two physical groups are named {name!r} (dimension "
                                f"{seen_names[name][0]} tag {seen_names[name][1]} and dimension "
                                f"{d} tag {t}); names must be unique")
        seen_names[name] = (d, t)
        if d >= tdim - 1:
            if t in seen_tags:
                raise SpecimenError(
                    f"{where}: physical groups {seen_tags[t]!r} and {name!r} share tag {t}; tags "
                    "must be unique across dimensions (number the groups 1, 2, 3, ... over all "
                    "dimensions, or leave the numbers to gmsh)")
            seen_tags[t] = name

    expected = _SUPPORTED[tdim]
    groups: dict[str, int] = {}
    dims: dict[str, int] = {}
    owner: dict[tuple[int, int], str] = {}
    ignored = []
    for (d, t), name in names.items():
        if d < tdim - 1:
            ignored.append(f"{name!r} (dimension {d})")
            continue
        entities = list(model.getEntitiesForPhysicalGroup(d, t))
        if not entities:
            raise SpecimenError(f"{where}: physical group {name!r} (dimension {d}) contains no "
                                "entity")
        for entity in entities:
            if (d, entity) in owner:
                what = "cells" if d == tdim else "facets"
                raise SpecimenError(
                    f"{where}: entity {entity} of dimension {d} is in the physical groups "
                    f"{owner[(d, entity)]!r} and {name!r}; each entity may be in one group of "
                    f"its dimension only (its {what} would be "
                    f"{'duplicated' if d == tdim else 'tagged twice'})")
            owner[(d, entity)] = name
            types = list(model.mesh.getElements(d, entity)[0])
            if not types:
                raise SpecimenError(f"{where}: entity {entity} of dimension {d} in physical group "
                                    f"{name!r} has no elements (was the file meshed?)")
            if types != [expected[d][0]]:
                raise SpecimenError(
                    f"{where}: physical group {name!r} (dimension {d}) has elements "
                    f"{_type_names(gmsh, types)}, expected {expected[d][1]} for a "
                    f"{tdim}D mesh; {_WHAT_IS_SUPPORTED}")
        groups[name], dims[name] = t, d
    if ignored:
        logger.warning("%s: physical groups %s are not facets or cells of the %dD mesh; left out",
                       where, ", ".join(ignored), tdim)

    # every cell in a group: model_to_mesh would silently leave out the others
    total = sum(len(tags) for tags in model.mesh.getElements(tdim)[1])
    in_groups = sum(len(tags) for (d, e) in owner if d == tdim
                    for tags in model.mesh.getElements(d, e)[1])
    if in_groups != total:
        what = {2: "surface", 3: "volume"}[tdim]
        raise SpecimenError(
            f"{where}: {total - in_groups} of {total} elements of dimension {tdim} are in no "
            f"physical {what} group and would be left out of the mesh; put every {what} in a "
            f"physical group (e.g. Physical {what.capitalize()}(\"specimen\") = {{...}};)")

    _, coords, _ = model.mesh.getNodes()
    coords = np.asarray(coords).reshape(-1, 3)
    if tdim == 2:
        extent = float(np.ptp(coords[:, :2], axis=0).max()) if coords.size else 0.0
        z_max = float(np.abs(coords[:, 2]).max()) if coords.size else 0.0
        if z_max > 1e-10 * max(extent, 1.0):
            raise SpecimenError(
                f"{where}: a triangle mesh must lie in the plane z = 0 (2D plane strain), but "
                f"nodes have |z| up to {z_max:g}; surfaces in 3D space are not supported")
    if gdim is not None and gdim != tdim:
        raise SpecimenError(
            f"{where}: gdim = {gdim!r}, but the file holds a {tdim}D mesh "
            f"({expected[tdim][1]}); gdim must be {tdim} (or None: from the file)")

    # gmshio wants node tags 1..N (it asserts so, which would leave the other ranks waiting)
    tags = np.asarray(model.mesh.getNodes()[0])
    if tags.size and not np.array_equal(np.sort(tags), np.arange(1, tags.size + 1)):
        model.mesh.renumberNodes()
    return groups, dims, tdim


def _edge_lengths(mesh) -> tuple[float, float]:
    """(shortest, longest) edge over the local cells (owned and ghost) of a P1 simplex mesh;
    (inf, 0) on a rank without cells."""
    from clot_fenicsx.compat import geometry_dofmap

    nodes = geometry_dofmap(mesh)
    if nodes.size == 0:
        return math.inf, 0.0
    x = mesh.geometry.x[nodes]  # (num_cells, vertices, 3)
    n = nodes.shape[1]
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
    lengths = np.stack([np.linalg.norm(x[:, i] - x[:, j], axis=1) for i, j in pairs])
    return float(lengths.min()), float(lengths.max())


def read_msh(path: str | Path, comm=None, rank: int = 0, gdim: int | None = None,
             thickness: float | None = None) -> Specimen:
    """Read the gmsh mesh file ``path`` into a distributed :class:`Specimen` (collective).

    Args:
        path: a gmsh ``.msh`` file (MSH 2.2 or 4.x, ASCII or binary) with named physical
            groups, read on rank ``rank`` (relative paths from that rank's working directory).
        comm: MPI communicator (default COMM_WORLD).
        rank: the rank that runs gmsh.
        gdim: geometric dimension; None: 2 for a triangle mesh, 3 for a tetrahedral one
            (anything else is an error).
        thickness: out-of-plane thickness, mm; None: :data:`~meshes.common.THICKNESS` (6.5 mm)
            for a 2D mesh, 1 for a 3D mesh (whose reactions are whole forces; another value
            is an error).

    Returns:
        A :class:`MeshFileSpecimen`: ``name`` the file stem, ``groups``/``group_dims`` the
        physical groups of the cell and facet dimensions, ``dimensions`` None, ``sizes`` the
        shortest and longest cell edge of the mesh (over all ranks), ``refinement`` the
        bounding box.

    Raises:
        SpecimenError on every rank, naming the file and what is wrong: a missing or unreadable
        file, no physical groups, a group without a name, other elements than first-order
        simplices, cells in no group or in two, a triangle mesh outside the plane z = 0.
    """
    from mpi4py import MPI

    from clot_fenicsx.compat import model_to_mesh

    if comm is None:
        comm = MPI.COMM_WORLD
    path = Path(path)
    if not (isinstance(rank, int) and 0 <= rank < comm.size):
        raise SpecimenError(f"{path}: rank = {rank!r} must be a rank of the communicator, "
                            f"0 ... {comm.size - 1}")
    t0 = time.perf_counter()
    payload: tuple[str | None, Any, Any, Any] = (None, None, None, None)
    with contextlib.ExitStack() as stack:
        gmsh = None
        if comm.rank == rank:
            try:
                if not path.is_file():
                    state = "is not a file" if path.exists() else "does not exist"
                    raise SpecimenError(f"{path}: the mesh file {state} (working directory "
                                        f"{Path.cwd()}); give the path of a gmsh .msh file")
                if path.suffix.lower() != ".msh":
                    raise SpecimenError(
                        f"{path}: not a .msh file; give a gmsh mesh file (MSH 2.2 or 4.x), e.g. "
                        f"made by `gmsh -2 -format msh41 {path.stem}.geo -o {path.stem}.msh`")
                gmsh = stack.enter_context(gmsh_session(path.stem))
                try:
                    gmsh.open(str(path))
                except Exception as exc:
                    raise SpecimenError(f"{path}: gmsh could not read the file: {exc}; it must "
                                        "be a gmsh .msh file (MSH 2.2 or 4.x)") from exc
                groups, dims, tdim = _inspect(gmsh, path, gdim)
                payload = (None, groups, dims, tdim)
            except SpecimenError as exc:
                payload = (str(exc), None, None, None)
            except Exception as exc:  # re-raised on every rank below
                payload = (f"{path}: reading the mesh on rank {rank} failed: "
                           f"{type(exc).__name__}: {exc}\n{traceback.format_exc()}",
                           None, None, None)
        error, groups, dims, tdim = comm.bcast(payload, root=rank)
        if error is not None:
            raise SpecimenError(error)
        if thickness is None:
            thickness = THICKNESS if tdim == 2 else 1.0
        check_positive(f"read_msh({path})", thickness=thickness)
        if tdim == 3 and thickness != 1.0:
            raise SpecimenError(f"{path}: thickness = {thickness} mm for a 3D mesh, which has no "
                                "out-of-plane thickness; leave it None (1)")
        mesh, cell_tags, facet_tags = model_to_mesh(gmsh.model if gmsh is not None else None,
                                                    comm, rank, gdim=tdim)
    h_local = _edge_lengths(mesh)
    h_min = comm.allreduce(h_local[0], op=MPI.MIN)
    h_max = comm.allreduce(h_local[1], op=MPI.MAX)
    if facet_tags is None:  # no facet groups (dolfinx >= 0.10 gives None)
        from dolfinx.mesh import meshtags

        empty = np.empty(0, dtype=np.int32)
        facet_tags = meshtags(mesh, mesh.topology.dim - 1, empty, empty)
    x = mesh.geometry.x[:, :2]
    lo, hi = np.full(2, np.inf), np.full(2, -np.inf)
    comm.Allreduce(x.min(axis=0) if x.size else lo.copy(), lo, op=MPI.MIN)
    comm.Allreduce(x.max(axis=0) if x.size else hi.copy(), hi, op=MPI.MAX)
    box = RefinementBox(x_min=float(lo[0]), x_max=float(hi[0]), y_min=float(lo[1]),
                        y_max=float(hi[1]))
    build_time = time.perf_counter() - t0
    specimen = MeshFileSpecimen(name=path.stem, mesh=mesh, facet_tags=facet_tags,
                                cell_tags=cell_tags, groups=groups, group_dims=dims,
                                dimensions=None, sizes=MeshSizes(h_min=h_min, h_max=h_max),
                                refinement=box, thickness=thickness, build_time=build_time)
    if comm.rank == 0:
        logger.info("%s: %d cells (%dD), edges %.3g-%.3g mm, %.2f s", path,
                    specimen.num_cells_global(), tdim, h_min, h_max, build_time)
    return specimen
