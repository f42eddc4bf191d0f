"""Meshes and their arrays: structured and gmsh meshes (with the coordinate element made
stable under FFCx 0.5), local cells, geometry and dof maps, and VTK topology for pyvista."""

from __future__ import annotations

from collections.abc import Sequence

import dolfinx
import dolfinx.fem
import dolfinx.mesh
import dolfinx.plot
import numpy as np
import ufl

from .version import UFL_ELEMENTS

__all__ = ["box", "cell_dofs", "coordinate_element_is_stable", "entities_to_geometry",
           "geometry_dofmap", "local_cells", "model_to_mesh", "rectangle",
           "stabilize_coordinate_element", "unit_square", "vtk_mesh"]


def local_cells(mesh, ghosts: bool = True) -> np.ndarray:
    """Local indices of the owned cells, followed by the ghost cells when ``ghosts``."""
    tdim = mesh.topology.dim
    imap = mesh.topology.index_map(tdim)
    n = imap.size_local + (imap.num_ghosts if ghosts else 0)
    return np.arange(n, dtype=np.int32)


def geometry_dofmap(mesh) -> np.ndarray:
    """Geometry node indices of each local cell, (num_cells, nodes_per_cell), into
    ``mesh.geometry.x`` (which is always (num_nodes, 3))."""
    dofmap = mesh.geometry.dofmap
    if hasattr(dofmap, "links"):  # 0.5-0.6: AdjacencyList
        return dofmap.array.reshape(dofmap.num_nodes, -1)
    return np.asarray(dofmap)


def entities_to_geometry(mesh, dim: int, entities) -> np.ndarray:
    """Geometry node indices (into ``mesh.geometry.x``) of local ``entities`` of dimension
    ``dim``, (num_entities, nodes_per_entity); (0, 0) for no entity (dolfinx 0.9 dies of a
    floating-point exception on an empty list, as happens on a rank that has none)."""
    from dolfinx import cpp

    entities = np.asarray(entities, dtype=np.int32)
    if entities.size == 0:
        return np.zeros((0, 0), dtype=np.int32)
    if dim != mesh.topology.dim:
        mesh.topology.create_connectivity(dim, mesh.topology.dim)
    cpp_mesh = getattr(mesh, "_cpp_object", None) or getattr(mesh, "_mesh", None) or mesh
    return np.asarray(cpp.mesh.entities_to_geometry(cpp_mesh, dim, entities, False))


def cell_dofs(V) -> np.ndarray:
    """Dofs (block indices) of each local cell, (num_cells, dofs_per_cell)."""
    dofmap_list = V.dofmap.list
    if hasattr(dofmap_list, "links"):  # 0.5-0.6: AdjacencyList
        return dofmap_list.array.reshape(dofmap_list.num_nodes, -1)
    return np.asarray(dofmap_list)


def vtk_mesh(V_or_mesh, dim: int | None = None, entities=None):
    """(topology, cell_types, x) for pyvista.UnstructuredGrid from a mesh or a Lagrange space.

    For a mesh, ``dim`` selects sub-entities (default: cells); ``entities`` selects cells.
    """
    create = dolfinx.plot.create_vtk_mesh if UFL_ELEMENTS else dolfinx.plot.vtk_mesh
    if isinstance(V_or_mesh, dolfinx.fem.FunctionSpace):
        return create(V_or_mesh, entities=entities)
    tdim = V_or_mesh.topology.dim
    if dim is not None and dim != tdim:  # dolfinx >= 0.8 no longer computes it on demand
        V_or_mesh.topology.create_connectivity(dim, tdim)
    topology, cell_types, x = create(V_or_mesh, dim, entities)
    # dolfinx >= 0.8 calls every cell a VTK Lagrange cell; a cell with only its vertices as
    # nodes is the same as the linear VTK cell dolfinx 0.5 names, which is returned here
    if cell_types.size:
        nodes = int(topology[0])
        linear = _VTK_LINEAR_OF_LAGRANGE.get(int(cell_types[0]))
        if linear is not None and nodes == linear[1]:
            cell_types = np.full_like(cell_types, linear[0])
    return topology, cell_types, x


#: VTK Lagrange cell type -> (linear VTK cell type, its number of vertices)
_VTK_LINEAR_OF_LAGRANGE = {68: (3, 2), 69: (5, 3), 70: (9, 4), 71: (10, 4), 72: (12, 8)}

def stabilize_coordinate_element(mesh):
    """Work around FFCx 0.5's signature drift; returns ``mesh``.

    On a JIT cache miss, FFCx 0.5 (``ffcx.analysis._analyze_form``) replaces the mesh's UFL
    coordinate element by the same Lagrange element with ``variant="equispaced"``. Forms and
    Expressions built on that mesh afterwards then get signatures that depend on whether
    earlier forms were cache hits: spurious recompiles, and under MPI each rank compiling its
    own copy. Doing the same replacement right after the mesh is made (on every rank) makes
    signatures stable; results are unchanged (P1/P2 equispaced = default points). No-op when
    the variant is already set and for dolfinx >= 0.7 (basix coordinate elements).
    """
    if not UFL_ELEMENTS:
        return mesh
    domain = mesh.ufl_domain()
    element = domain.ufl_coordinate_element()
    sub_element = getattr(element, "_sub_element", None)
    if sub_element is None or getattr(sub_element, "_variant", None) is not None:
        return mesh
    equispaced = ufl.FiniteElement(element.family(), element.cell(), element.degree(),
                                   element.quadrature_scheme(), variant="equispaced")
    domain._ufl_coordinate_element = ufl.VectorElement(equispaced)
    return mesh


def coordinate_element_is_stable(mesh) -> bool:
    """True when forms on ``mesh`` get signatures that do not drift with the JIT cache: in
    dolfinx 0.5 when :func:`stabilize_coordinate_element` was applied (equispaced variant);
    always with basix coordinate elements (dolfinx >= 0.7), which FFCx does not rewrite."""
    if not UFL_ELEMENTS:
        return True
    sub_element = getattr(mesh.ufl_domain().ufl_coordinate_element(), "_sub_element", None)
    return getattr(sub_element, "_variant", None) == "equispaced"


_DIAGONALS = {"right", "left", "crossed", "left_right", "right_left"}


def rectangle(comm, p0: Sequence[float], p1: Sequence[float], nx: int, ny: int,
              cell: str = "triangle", diagonal: str = "right"):
    """Structured mesh of the rectangle [p0, p1] (2D points, mm) with nx x ny cells
    (triangles: 2 per cell)."""
    if diagonal not in _DIAGONALS:
        raise ValueError(f"diagonal={diagonal!r}; allowed: {sorted(_DIAGONALS)}")
    cell_type = getattr(dolfinx.mesh.CellType, cell)
    points = [np.asarray(p0, dtype=np.float64)[:2], np.asarray(p1, dtype=np.float64)[:2]]
    kwargs = {"cell_type": cell_type}
    if cell_type == dolfinx.mesh.CellType.triangle:
        kwargs["diagonal"] = getattr(dolfinx.mesh.DiagonalType, diagonal)
    msh = dolfinx.mesh.create_rectangle(comm, points, [nx, ny], **kwargs)
    return stabilize_coordinate_element(msh)


def unit_square(comm, nx: int, ny: int, cell: str = "triangle", diagonal: str = "right"):
    """Structured mesh of [0, 1]² with nx x ny cells."""
    return rectangle(comm, (0.0, 0.0), (1.0, 1.0), nx, ny, cell=cell, diagonal=diagonal)


def box(comm, p0: Sequence[float], p1: Sequence[float], n: Sequence[int],
        cell: str = "tetrahedron"):
    """Structured mesh of the box [p0, p1] with n = (nx, ny, nz) cells."""
    cell_type = getattr(dolfinx.mesh.CellType, cell)
    points = [np.asarray(p0, dtype=np.float64), np.asarray(p1, dtype=np.float64)]
    msh = dolfinx.mesh.create_box(comm, points, list(n), cell_type=cell_type)
    return stabilize_coordinate_element(msh)


def model_to_mesh(gmsh_model, comm, rank: int = 0, gdim: int = 2):
    """(mesh, cell_tags, facet_tags) from a gmsh model that exists on ``rank`` only.

    Only cells in a physical group of the highest dimension are taken: add one. Other ranks
    pass ``gmsh_model=None`` or whatever they have; only ``rank``'s model is read. (Use this
    rather than ``gmshio.read_from_msh``, which raises NameError in dolfinx 0.5.2: open the
    file with gmsh on ``rank`` and pass ``gmsh.model``.)
    """
    from dolfinx.io import gmshio  # not imported by ``import dolfinx.io`` in 0.5

    result = gmshio.model_to_mesh(gmsh_model, comm, rank, gdim=gdim)
    if isinstance(result, tuple):
        msh, cell_tags, facet_tags = result[:3]
    else:  # dolfinx >= 0.10: MeshData
        msh, cell_tags, facet_tags = result.mesh, result.cell_tags, result.facet_tags
    return stabilize_coordinate_element(msh), cell_tags, facet_tags
