"""Tests of the two specimen sources of the case-file runner: :func:`meshes.read_msh` (a gmsh
.msh file with named physical groups) and the :mod:`meshes.notched_strip` builder (serially
and under ``mpirun -n 2``).

The .msh files are written by gmsh on rank 0 only, then all ranks meet at a barrier and read
them. The rectangle and box are transfinite (structured) meshes, so their cell and facet
counts and edge lengths are known exactly. Every assertion compares globally reduced numbers,
so all ranks agree on the outcome.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

import meshes
from clot_fenicsx import compat
from clot_fenicsx.boundary import tag_boundary
from meshes import notched_strip, read_msh
from meshes.common import SpecimenError, gmsh_session

# --- measurements (owned entities, reduced over the communicator) -------------------------------


def measure(specimen) -> float:
    """Area (triangles) or volume (tetrahedra) of the owned cells, over all ranks."""
    mesh = specimen.mesh
    tdim = mesh.topology.dim
    n = mesh.topology.index_map(tdim).size_local
    p = mesh.geometry.x[:, :tdim][compat.geometry_dofmap(mesh)[:n]]  # (n, tdim + 1, tdim)
    edges = p[:, 1:] - p[:, :1]
    local = float(np.abs(np.linalg.det(edges)).sum()) / math.factorial(tdim) if n else 0.0
    return mesh.comm.allreduce(local, op=MPI.SUM)


def _owned(mesh, dim: int, entities: np.ndarray) -> np.ndarray:
    return entities[entities < mesh.topology.index_map(dim).size_local]


def facet_counts(specimen) -> dict[str, int]:
    """Boundary-group name -> number of facets over all ranks."""
    mesh = specimen.mesh
    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, mesh.topology.dim)
    return {name: mesh.comm.allreduce(int(_owned(mesh, fdim, specimen.facets(name)).size),
                                      op=MPI.SUM)
            for name in specimen.boundary_groups}


def untagged_exterior_facets(specimen) -> np.ndarray:
    """Midpoints of the exterior facets in no boundary group, over all ranks."""
    from dolfinx.mesh import exterior_facet_indices

    mesh = specimen.mesh
    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, mesh.topology.dim)
    exterior = _owned(mesh, fdim, exterior_facet_indices(mesh.topology))
    untagged = np.setdiff1d(exterior, specimen.facet_tags.indices)
    mids = midpoints(mesh, untagged)
    return np.concatenate(mesh.comm.allgather(mids)).reshape(-1, 3)


def midpoints(mesh, facets: np.ndarray) -> np.ndarray:
    nodes = compat.entities_to_geometry(mesh, mesh.topology.dim - 1, facets)
    if nodes.size == 0:
        return np.zeros((0, 3))
    return mesh.geometry.x[nodes].mean(axis=1)


def tagged_facets(mesh, facet_tags) -> set[tuple[float, float, int]]:
    """{(midpoint x, midpoint y, tag)} of the owned tagged facets, over all ranks."""
    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, mesh.topology.dim)
    owned = facet_tags.indices < mesh.topology.index_map(fdim).size_local
    mids = midpoints(mesh, facet_tags.indices[owned])
    local = {(round(float(m[0]), 9), round(float(m[1]), 9), int(v))
             for m, v in zip(mids, facet_tags.values[owned])}
    return set().union(*mesh.comm.allgather(local))


# --- .msh files written on rank 0 -----------------------------------------------------------------

def write_on_rank0(comm, path: Path, draw) -> Path:
    """Run ``draw(gmsh)`` in a gmsh session on rank 0, write ``path``; all ranks wait."""
    error = None
    if comm.rank == 0:
        try:
            with gmsh_session(path.stem) as gmsh:
                draw(gmsh)
                gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
                gmsh.write(str(path))
        except Exception as exc:  # reported on every rank instead of a hang
            error = repr(exc)
    error = comm.bcast(error, root=0)
    comm.Barrier()
    if error is not None:
        raise RuntimeError(f"writing {path} on rank 0 failed: {error}")
    return path


W, H, NX, NY = 4.0, 3.0, 8, 6  # the transfinite rectangle: 8 x 6 squares of 0.5 mm


def rectangle(gmsh, name_groups: bool = True, physical: bool = True, order: int = 1,
              recombine: bool = False, tilt: float = 0.0) -> None:
    """[0, W] x [0, H] meshed as NX x NY squares of two triangles, with physical groups
    bottom, right, top, left (tags chosen by gmsh) and the surface "plate"; ``tilt`` lifts
    the top edge to z = tilt."""
    geo = gmsh.model.geo
    pts = [geo.addPoint(x, y, tilt * y / H) for x, y in ((0, 0), (W, 0), (W, H), (0, H))]
    lines = [geo.addLine(pts[i], pts[(i + 1) % 4]) for i in range(4)]
    surface = geo.addPlaneSurface([geo.addCurveLoop(lines)])
    geo.synchronize()
    for line, n in zip(lines, (NX, NY, NX, NY)):
        gmsh.model.mesh.setTransfiniteCurve(line, n + 1)
    gmsh.model.mesh.setTransfiniteSurface(surface)
    if recombine:
        gmsh.model.mesh.setRecombine(2, surface)
    if physical:
        for line, name in zip(lines, ("bottom", "right", "top", "left")):
            tag = gmsh.model.addPhysicalGroup(1, [line])
            if name_groups:
                gmsh.model.setPhysicalName(1, tag, name)
        tag = gmsh.model.addPhysicalGroup(2, [surface])
        gmsh.model.setPhysicalName(2, tag, "plate")
    gmsh.model.mesh.generate(2)
    if order > 1:
        gmsh.model.mesh.setOrder(order)


# --- (a) a gmsh rectangle with named groups -------------------------------------------------------

def test_read_named_rectangle(comm, mpi_tmp_path):
    path = write_on_rank0(comm, mpi_tmp_path / "plate.msh", rectangle)
    s = read_msh(path, comm)
    assert s.name == "plate"
    assert s.mesh.geometry.dim == 2 and s.mesh.topology.cell_type.name == "triangle"
    assert compat.coordinate_element_is_stable(s.mesh)
    assert set(s.groups) == {"bottom", "right", "top", "left", "plate"}
    assert s.group_dims == {"bottom": 1, "right": 1, "top": 1, "left": 1, "plate": 2}
    assert len(set(s.groups.values())) == len(s.groups)
    everyone = comm.allgather(s.groups)
    assert all(g == everyone[0] for g in everyone)
    assert set(s.boundary_groups) == {"bottom", "right", "top", "left"}
    assert s.num_cells_global() == 2 * NX * NY
    assert facet_counts(s) == {"bottom": NX, "right": NY, "top": NX, "left": NY}
    assert untagged_exterior_facets(s).size == 0
    assert measure(s) == pytest.approx(W * H, rel=1e-12)
    # squares of 0.5 mm cut by a diagonal
    assert s.sizes.h_min == pytest.approx(0.5, rel=1e-9)  # gmsh places nodes to ~1e-11
    assert s.sizes.h_max == pytest.approx(0.5 * math.sqrt(2.0), rel=1e-9)
    assert s.refinement == meshes.RefinementBox(0.0, W, 0.0, H)
    assert s.dimensions is None
    assert s.thickness == meshes.THICKNESS == 6.5
    n_cells = s.mesh.topology.index_map(2).size_local
    owned = s.cell_tags.values[s.cell_tags.indices < n_cells]
    assert comm.allreduce(int(np.sum(owned == s.tag("plate"))), op=MPI.SUM) == 2 * NX * NY
    if comm.size > 1:
        assert min(comm.allgather(n_cells)) > 0  # really distributed


def test_read_on_another_rank_and_communicator(comm, mpi_tmp_path):
    """gmsh on the last rank; and the same file on COMM_SELF (each rank reads it whole)."""
    path = write_on_rank0(comm, mpi_tmp_path / "plate.msh", rectangle)
    s = read_msh(str(path), comm, rank=comm.size - 1)
    assert s.num_cells_global() == 2 * NX * NY
    serial = read_msh(path, MPI.COMM_SELF)
    assert serial.num_cells_global() == 2 * NX * NY
    assert serial.groups == s.groups
    assert facet_counts(serial) == facet_counts(s)


# --- (b) a builder's write_msh read back ----------------------------------------------------------

def test_built_specimen_reads_back(comm, mpi_tmp_path):
    path = mpi_tmp_path / "sec.msh"
    built = meshes.build("single_edge_crack", comm, resolution="quick", write_msh=path)
    comm.Barrier()
    read = read_msh(path, comm)
    assert read.name == "sec"
    assert read.groups == built.groups
    assert read.group_dims == built.group_dims
    assert read.num_cells_global() == built.num_cells_global()
    assert measure(read) == pytest.approx(measure(built), rel=1e-12)
    assert facet_counts(read) == facet_counts(built)
    assert read.sizes.h_min <= built.sizes.h_min <= read.sizes.h_max
    box = read.refinement
    d = built.dimensions
    assert (box.x_min, box.x_max) == pytest.approx((0.0, d.width), abs=1e-12)
    assert (box.y_min, box.y_max) == pytest.approx((-0.5 * d.height, 0.5 * d.height), abs=1e-12)


# --- (c) errors, raised on every rank and naming the file -----------------------------------------

def _quads(gmsh):
    rectangle(gmsh, recombine=True)


def _second_order(gmsh):
    rectangle(gmsh, order=2)


def _shared_tag(gmsh):
    rectangle(gmsh, physical=False)
    gmsh.model.addPhysicalGroup(1, [1], 1)
    gmsh.model.setPhysicalName(1, 1, "bottom")
    gmsh.model.addPhysicalGroup(2, [1], 1)
    gmsh.model.setPhysicalName(2, 1, "plate")


def _surface_outside_groups(gmsh):
    """Two squares, only the first in a physical group; written with Mesh.SaveAll."""
    occ = gmsh.model.occ
    a, b = occ.addRectangle(0, 0, 0, 1, 1), occ.addRectangle(1, 0, 0, 1, 1)
    occ.fragment([(2, a)], [(2, b)])
    occ.synchronize()
    gmsh.model.addPhysicalGroup(2, [a], 1)
    gmsh.model.setPhysicalName(2, 1, "left_square")
    gmsh.option.setNumber("Mesh.SaveAll", 1)
    gmsh.option.setNumber("Mesh.MeshSizeMax", 0.5)
    gmsh.model.mesh.generate(2)


@pytest.mark.parametrize("case, match", [
    ("missing", "does not exist"),
    ("no_groups", "no physical groups"),
    ("unnamed", "physical group .* of dimension 1 has no name"),
    ("quads", "Quadrilateral.*expected 3-node triangles"),
    ("second_order", "Line 3 .*expected 2-node lines"),
    ("shared_tag", "share tag 1"),
    ("outside", "are in no physical surface group"),
    ("tilted", "plane z = 0"),
    ("garbage", "gmsh could not read"),
    ("not_msh", "not a .msh file"),
])
def test_errors_raise_on_every_rank(comm, mpi_tmp_path, case, match):
    path = mpi_tmp_path / f"{case}.msh"
    draws = {
        "no_groups": lambda gmsh: rectangle(gmsh, physical=False),
        "unnamed": lambda gmsh: rectangle(gmsh, name_groups=False),
        "quads": _quads, "second_order": _second_order, "shared_tag": _shared_tag,
        "outside": _surface_outside_groups, "tilted": lambda gmsh: rectangle(gmsh, tilt=1.0),
    }
    if case in draws:
        write_on_rank0(comm, path, draws[case])
    elif case in ("garbage", "not_msh"):
        if case == "not_msh":
            path = path.with_suffix(".geo")
        if comm.rank == 0:
            path.write_text("$MeshFormat\n4.1 0 8\n$EndMeshFormat\n$Nodes\nnot a node\n")
        comm.Barrier()
    with pytest.raises(SpecimenError, match=match) as info:
        read_msh(path, comm)
    assert str(path) in str(info.value)  # names the file


def test_error_on_another_rank_reaches_all(comm, mpi_tmp_path):
    path = mpi_tmp_path / "nowhere" / "missing.msh"
    with pytest.raises(SpecimenError, match=re.escape(str(path))):
        read_msh(path, comm, rank=comm.size - 1)


def test_gdim_thickness_and_rank_checks(comm, mpi_tmp_path):
    path = write_on_rank0(comm, mpi_tmp_path / "plate.msh", rectangle)
    with pytest.raises(SpecimenError, match="rank = "):
        read_msh(path, comm, rank=comm.size)
    with pytest.raises(SpecimenError, match="gdim must be 2"):
        read_msh(path, comm, gdim=3)
    with pytest.raises(SpecimenError, match="thickness"):
        read_msh(path, comm, thickness=-1.0)
    assert read_msh(path, comm, gdim=2, thickness=1.0).thickness == 1.0


# --- other files: MSH 2.2 with sparse node numbers and a physical point; tetrahedra ---------------

MSH22 = """$MeshFormat
2.2 0 8
$EndMeshFormat
$PhysicalNames
4
0 7 "corner"
1 3 "bottom"
1 4 "top"
2 5 "square"
$EndPhysicalNames
$Nodes
5
10 0 0 0
20 2 0 0
30 2 2 0
40 0 2 0
77 1 1 0
$EndNodes
$Elements
7
1 15 2 7 1 10
2 1 2 3 1 10 20
3 1 2 4 3 30 40
4 2 2 5 1 10 20 77
5 2 2 5 1 20 30 77
6 2 2 5 1 30 40 77
7 2 2 5 1 40 10 77
$EndElements
"""


def test_msh22_sparse_nodes_and_point_group(comm, mpi_tmp_path):
    path = mpi_tmp_path / "square22.msh"
    if comm.rank == 0:
        path.write_text(MSH22)
    comm.Barrier()
    s = read_msh(path, comm)
    assert s.groups == {"bottom": 3, "top": 4, "square": 5}  # the point group is left out
    assert s.num_cells_global() == 4
    assert measure(s) == pytest.approx(4.0, rel=1e-12)
    assert facet_counts(s) == {"bottom": 1, "top": 1}
    assert s.sizes.h_min == pytest.approx(math.sqrt(2.0))
    assert s.sizes.h_max == pytest.approx(2.0)


def _box(gmsh):
    """[0, 2] x [0, 1] x [0, 1], transfinite 2 x 1 x 1 cubes of 6 tetrahedra; faces "x0",
    "x1" and a volume "block"."""
    occ = gmsh.model.occ
    v = occ.addBox(0, 0, 0, 2, 1, 1)
    occ.synchronize()
    for _, c in gmsh.model.getEntities(1):
        lo, hi = gmsh.model.getBoundingBox(1, c)[0], gmsh.model.getBoundingBox(1, c)[3]
        gmsh.model.mesh.setTransfiniteCurve(c, 3 if hi - lo > 1.5 else 2)
    for _, f in gmsh.model.getEntities(2):
        gmsh.model.mesh.setTransfiniteSurface(f)
    gmsh.model.mesh.setTransfiniteVolume(v)
    faces = {}
    for _, f in gmsh.model.getEntities(2):
        x = gmsh.model.occ.getCenterOfMass(2, f)[0]
        if abs(x) < 1e-9:
            faces["x0"] = f
        elif abs(x - 2.0) < 1e-9:
            faces["x1"] = f
    for name, f in faces.items():
        gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, [f]), name)
    gmsh.model.setPhysicalName(3, gmsh.model.addPhysicalGroup(3, [v]), "block")
    gmsh.model.mesh.generate(3)


def test_read_tetrahedra(comm, mpi_tmp_path):
    path = write_on_rank0(comm, mpi_tmp_path / "block.msh", _box)
    s = read_msh(path, comm)
    assert s.mesh.geometry.dim == 3 and s.mesh.topology.cell_type.name == "tetrahedron"
    assert s.group_dims == {"x0": 2, "x1": 2, "block": 3}
    assert set(s.boundary_groups) == {"x0", "x1"}
    assert s.thickness == 1.0
    assert measure(s) == pytest.approx(2.0, rel=1e-12)
    counts = facet_counts(s)
    assert counts["x0"] == counts["x1"] == 2  # a unit square face: two triangles
    assert s.num_cells_global() % 2 == 0 and s.num_cells_global() >= 12
    assert s.sizes.h_min == pytest.approx(1.0)
    with pytest.raises(SpecimenError, match="3D mesh"):
        read_msh(path, comm, thickness=6.5)
    with pytest.raises(KeyError, match="not of facets"):
        s.facets("block")


# --- (d) the notched strip ------------------------------------------------------------------------

def demo_predicates(W: float, H: float, notch: float) -> dict:
    """As written in demos/notched_strip.py."""
    return {
        "ligament": lambda x: np.isclose(x[1], 0.0) & (x[0] >= notch - 1e-9),
        "notch": lambda x: np.isclose(x[1], 0.0) & (x[0] <= notch + 1e-9),
        "top": lambda x: np.isclose(x[1], H),
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], W),
    }


@pytest.mark.parametrize("kwargs, W, n", [
    ({}, 10.0, (20, 20)),
    ({"cells": 10}, 10.0, (10, 10)),
    ({"width": 12.0}, 12.0, (24, 20)),
])
def test_notched_strip(comm, kwargs, W, n):
    H, a = 10.0, 2.0
    s = meshes.build("notched_strip", comm, resolution="quick", **kwargs)
    assert s.name == "notched_strip"
    assert tuple(s.groups) == notched_strip.GROUPS
    assert s.groups == {name: k + 1 for k, name in enumerate(notched_strip.GROUPS)}
    assert s.group_dims["specimen"] == 2
    assert s.dimensions == notched_strip.NotchedStripDimensions(width=W)
    h = W / n[0]
    assert s.sizes == meshes.MeshSizes(h_min=min(h, H / n[1]), h_max=max(h, H / n[1]))
    assert s.refinement == meshes.RefinementBox(0.0, W, 0.0, H)
    assert s.thickness == 6.5
    assert s.num_cells_global() == 2 * n[0] * n[1]
    assert measure(s) == pytest.approx(W * H, rel=1e-12)
    counts = facet_counts(s)
    assert counts == {"ligament": round((W - a) / h), "notch": round(a / h),
                      "top": n[0], "left": n[1], "right": n[1]}
    # every exterior facet is named, the one ending at the notch tip a notch face
    assert untagged_exterior_facets(s).size == 0
    # the same facets and tags as tag_boundary with the demo's predicates
    reference = compat.rectangle(comm, (0.0, 0.0), (W, H), *n)
    ref_tags, ref_groups = tag_boundary(reference, demo_predicates(W, H, a))
    assert ref_groups == s.boundary_groups
    assert tagged_facets(s.mesh, s.facet_tags) == tagged_facets(reference, ref_tags)
    n_cells = s.mesh.topology.index_map(2).size_local
    owned = s.cell_tags.values[s.cell_tags.indices < n_cells]
    assert comm.allreduce(int(np.sum(owned == 6)), op=MPI.SUM) == s.num_cells_global()


def test_notched_strip_resolutions_and_h_min():
    assert meshes.resolutions("notched_strip")["quick"] == meshes.MeshSizes(0.5, 0.5)
    assert "notched_strip" in meshes.BUILDERS
    s = notched_strip.build(MPI.COMM_SELF, h_min=0.3, h_max=1.0)  # ceil(10 / 0.3) = 34
    assert s.num_cells_global() == 2 * 34 * 34
    assert s.sizes.h_min == pytest.approx(10.0 / 34)


@pytest.mark.parametrize("kwargs, match", [
    ({"notch_length": 10.0}, "notch_length"),
    ({"width": -1.0}, "width"),
    ({"depth": 1.0}, "unknown dimension"),
    ({"h_min": 1.0, "h_max": 0.5}, "h_min"),
    ({"h_hole": 0.1}, "no holes"),
    ({"transition": 1.0}, "uniform"),
    ({"cells": 0}, "cells"),
    ({"write_msh": "strip.msh"}, "not supported"),
])
def test_notched_strip_invalid_input(comm, kwargs, match):
    with pytest.raises(SpecimenError, match=match):
        notched_strip.build(comm, **kwargs)
