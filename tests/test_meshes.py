"""Tests of the specimen builders in meshes/ (serially and under ``mpirun -n 2``).

Expected areas and boundary lengths are written out below from the geometry (rectangle minus
holes and notches), not taken from the builders. Every mesh is built at its coarse "quick"
resolution; each specimen is built once on COMM_WORLD and once on COMM_SELF (module-scoped
fixtures), so the suite takes a few seconds. Every assertion compares globally reduced
numbers, so all ranks agree on the outcome.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from mpi4py import MPI

import meshes
from clot_fenicsx import compat
from meshes import double_edge_crack, plate_hole, single_edge_crack
from meshes.common import MeshSizes, RefinementBox, SpecimenError, build_specimen

NAMES = ("plate_hole", "single_edge_crack", "double_edge_crack")
MODULES = {"plate_hole": plate_hole, "single_edge_crack": single_edge_crack,
           "double_edge_crack": double_edge_crack}


# --- expected geometry (mm), from the drawings in the module docstrings --------------------------

def _notch_area(a: float, rho: float) -> float:
    """U-notch: a slit of width 2 rho up to x = a - rho, closed by a half disc."""
    return 2.0 * rho * (a - rho) + 0.5 * math.pi * rho**2


def _notch_length(a: float, rho: float) -> float:
    return 2.0 * (a - rho) + math.pi * rho


def expected(name: str, d) -> tuple[float, dict[str, float], set[str]]:
    """(area, boundary-group lengths, curved groups) of specimen ``name`` with dimensions d."""
    if name == "plate_hole":
        W, H, R = 0.5 * d.width, 0.5 * d.height, d.radius
        area = W * H - 0.25 * math.pi * R**2
        lengths = {"symmetry_y": W - R, "right": H, "top": W, "symmetry_x": H - R,
                   "hole": 0.5 * math.pi * R}
        return area, lengths, {"hole"}
    if name == "single_edge_crack":
        W, H, R, a, rho = d.width, d.height, d.pin_radius, d.crack_length, d.notch_tip_radius
        area = W * H - 2.0 * math.pi * R**2 - _notch_area(a, rho)
        lengths = {"bottom": W, "top": W, "right": H, "left": H - 2.0 * rho,
                   "crack": _notch_length(a, rho), "load_hole": 2.0 * math.pi * R,
                   "fixture_hole": 2.0 * math.pi * R}
        return area, lengths, {"crack", "load_hole", "fixture_hole"}
    if name == "double_edge_crack":
        W, H, a, rho = d.width, d.height, d.crack_length, d.notch_tip_radius
        area = W * H - 2.0 * _notch_area(a, rho)
        lengths = {"bottom": W, "top": W, "left": H - 2.0 * rho, "right": H - 2.0 * rho,
                   "crack_left": _notch_length(a, rho), "crack_right": _notch_length(a, rho)}
        return area, lengths, {"crack_left", "crack_right"}
    raise KeyError(name)


SURFACE = {"plate_hole": "plate", "single_edge_crack": "specimen",
           "double_edge_crack": "specimen"}


# --- mesh measurements (owned entities, reduced over the communicator) ---------------------------

def _owned_cell_points(mesh) -> np.ndarray:
    """Vertex coordinates of the owned cells, (num_owned, 3, 2)."""
    from clot_fenicsx.compat import geometry_dofmap

    n = mesh.topology.index_map(mesh.topology.dim).size_local
    return mesh.geometry.x[:, :2][geometry_dofmap(mesh)[:n]]


def mesh_area(specimen) -> float:
    p = _owned_cell_points(specimen.mesh)
    a = 0.5 * np.abs(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])).sum()
    return specimen.mesh.comm.allreduce(float(a), op=MPI.SUM)


def _owned_facets(specimen, facets: np.ndarray) -> np.ndarray:
    num_owned = specimen.mesh.topology.index_map(specimen.mesh.topology.dim - 1).size_local
    return facets[facets < num_owned]


def _facet_vertex_points(mesh, facets: np.ndarray) -> np.ndarray:
    """Coordinates of the two vertices of each facet, (num_facets, 2, 2); P1 geometry, whose
    nodes are in the cells' topological vertex order."""
    from clot_fenicsx.compat import geometry_dofmap

    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, 0)
    mesh.topology.create_connectivity(tdim, 0)
    cell_vertices = mesh.topology.connectivity(tdim, 0).array
    nodes = geometry_dofmap(mesh)
    num_vertices = mesh.topology.index_map(0).size_local + mesh.topology.index_map(0).num_ghosts
    vertex_to_node = np.empty(num_vertices, dtype=np.int64)
    vertex_to_node[cell_vertices] = nodes.reshape(-1)
    facet_vertices = mesh.topology.connectivity(tdim - 1, 0).array.reshape(-1, 2)[facets]
    return mesh.geometry.x[:, :2][vertex_to_node[facet_vertices]]


def group_stats(specimen, name: str) -> tuple[int, float]:
    """(number of facets, total length) of boundary group ``name`` over all ranks."""
    facets = _owned_facets(specimen, specimen.facets(name))
    x = _facet_vertex_points(specimen.mesh, facets)
    length = float(np.linalg.norm(x[:, 1] - x[:, 0], axis=1).sum())
    comm = specimen.mesh.comm
    return comm.allreduce(int(facets.size), op=MPI.SUM), comm.allreduce(length, op=MPI.SUM)


def cell_sizes(specimen) -> tuple[np.ndarray, np.ndarray]:
    """(longest edge, centroid) of each owned cell."""
    p = _owned_cell_points(specimen.mesh)
    edges = np.linalg.norm(p - np.roll(p, 1, axis=1), axis=2)
    return edges.max(axis=1), p.mean(axis=1)


# --- fixtures -------------------------------------------------------------------------------------

_CACHE: dict[tuple[str, str], object] = {}


def _built(name: str, which: str):
    key = (name, which)
    if key not in _CACHE:
        comm = MPI.COMM_WORLD if which == "world" else MPI.COMM_SELF
        _CACHE[key] = meshes.build(name, comm, resolution="quick")
    return _CACHE[key]


@pytest.fixture(scope="module", params=NAMES)
def specimen(request):
    return _built(request.param, "world")


# --- tests ----------------------------------------------------------------------------------------

def test_specimen_basics(specimen):
    mesh = specimen.mesh
    assert mesh.geometry.dim == 2
    assert mesh.topology.cell_type.name == "triangle"
    assert specimen.thickness == 6.5
    # coordinate element stabilised (compat.stabilize_coordinate_element)
    assert compat.coordinate_element_is_stable(mesh)
    assert specimen.dimensions == type(specimen.dimensions)()  # the documented defaults


def test_group_names_and_tags(specimen):
    module = MODULES[specimen.name]
    assert tuple(specimen.groups) == module.GROUPS
    assert len(set(specimen.groups.values())) == len(specimen.groups)  # unique over dims
    assert specimen.group_dims[SURFACE[specimen.name]] == 2
    assert set(specimen.boundary_groups) == set(module.GROUPS) - {SURFACE[specimen.name]}
    everyone = specimen.mesh.comm.allgather(specimen.groups)
    assert all(g == everyone[0] for g in everyone)
    with pytest.raises(KeyError, match="known"):
        specimen.tag("no_such_group")


def _bounding_area(specimen) -> float:
    d = specimen.dimensions
    scale = 0.25 if specimen.name == "plate_hole" else 1.0  # the quarter plate
    return scale * d.width * d.height


def test_area(specimen):
    area, _, _ = expected(specimen.name, specimen.dimensions)
    measured = mesh_area(specimen)
    assert measured == pytest.approx(area, rel=5e-3)
    # The holes and notches alone: their boundaries are polygons inscribed in the arcs, so
    # the mesh removes slightly less than the exact shapes (a missing notch fails here).
    removed, removed_exact = (_bounding_area(specimen) - a for a in (measured, area))
    assert removed <= removed_exact * (1 + 1e-9)
    assert removed == pytest.approx(removed_exact, rel=2e-2)


def test_every_boundary_facet_is_tagged_once(specimen):
    from dolfinx.mesh import exterior_facet_indices

    mesh = specimen.mesh
    mesh.topology.create_connectivity(1, 2)
    exterior = _owned_facets(specimen, exterior_facet_indices(mesh.topology))
    tagged = _owned_facets(specimen, specimen.facet_tags.indices)
    comm = mesh.comm
    assert comm.allreduce(np.unique(tagged).size, op=MPI.SUM) == comm.allreduce(
        tagged.size, op=MPI.SUM)
    assert comm.allreduce(np.setxor1d(exterior, tagged).size, op=MPI.SUM) == 0
    surface_tag = specimen.tag(SURFACE[specimen.name])
    n_cells = mesh.topology.index_map(2).size_local
    owned_cell_tags = specimen.cell_tags.values[specimen.cell_tags.indices < n_cells]
    assert comm.allreduce(int(np.sum(owned_cell_tags == surface_tag)), op=MPI.SUM) == \
        specimen.num_cells_global()


def test_group_lengths(specimen):
    _, lengths, curved = expected(specimen.name, specimen.dimensions)
    assert set(lengths) == set(specimen.boundary_groups)
    for name, length in lengths.items():
        n_facets, measured = group_stats(specimen, name)
        assert n_facets > 0, name
        # straight groups are exact; arcs are polygons inscribed in the circle (shorter)
        rel = 1e-2 if name in curved else 1e-9
        assert measured == pytest.approx(length, rel=rel), name
        if name in curved:
            assert measured <= length * (1 + 1e-12), name


def test_refinement_along_crack_path(specimen):
    h_min, h_max = specimen.sizes.h_min, specimen.sizes.h_max
    h, centroid = cell_sizes(specimen)
    core = specimen.refinement.contains(centroid, margin=h_min)
    comm = specimen.mesh.comm
    n_core = comm.allreduce(int(core.sum()), op=MPI.SUM)
    assert n_core > 20
    h_core_min = comm.allreduce(float(h[core].min()) if core.any() else np.inf, op=MPI.MIN)
    h_core_max = comm.allreduce(float(h[core].max()) if core.any() else 0.0, op=MPI.MAX)
    h_core_mean = comm.allreduce(float(h[core].sum()), op=MPI.SUM) / n_core
    assert h_core_min <= 1.5 * h_min
    assert h_core_max <= 1.5 * h_min  # every cell along the path is refined
    assert 0.85 * h_min <= h_core_mean <= 1.15 * h_min
    far = ~specimen.refinement.contains(centroid, margin=-specimen.sizes.transition_width)
    h_far_max = comm.allreduce(float(h[far].max()) if far.any() else 0.0, op=MPI.MAX)
    assert h_far_max >= 0.75 * h_max  # graded to h_max away from the path


def test_expected_crack_path_is_in_refinement_box(specimen):
    d, box = specimen.dimensions, specimen.refinement
    if specimen.name == "plate_hole":
        path = [(d.radius, 0.0), (0.5 * d.width, 0.0)]
    elif specimen.name == "single_edge_crack":
        path = [d.crack_tip, (d.width, 0.0)]
    else:
        path = [d.left_tip, d.right_tip]
    assert box.contains(np.array(path)).all()


@pytest.mark.parametrize("name", NAMES)
def test_same_mesh_on_one_and_all_ranks(name):
    world, serial = _built(name, "world"), _built(name, "self")
    assert world.num_cells_global() == serial.num_cells_global()
    assert serial.num_cells_global() == serial.mesh.topology.index_map(2).size_local
    assert mesh_area(world) == pytest.approx(mesh_area(serial), rel=1e-12)
    for group in world.boundary_groups:
        assert group_stats(world, group)[0] == group_stats(serial, group)[0], group
    assert world.groups == serial.groups
    owned = world.mesh.comm.allgather(world.mesh.topology.index_map(2).size_local)
    assert min(owned) > 0  # the mesh is really distributed over all ranks


def test_single_edge_pins(comm):
    d = _built("single_edge_crack", "world").dimensions
    assert d.load_hole_centre == (0.5 * d.width, d.pin_offset)
    assert d.fixture_hole_centre == (0.5 * d.width, -d.pin_offset)
    assert d.grip_gap == pytest.approx(2 * (d.pin_offset - d.pin_radius))


def test_facet_tags_in_ufl_measure(comm):
    """The tags work as ``ds`` subdomain data: the length of ``top`` by assembly."""
    import ufl
    from dolfinx import fem

    from clot_fenicsx.compat import form

    specimen = _built("single_edge_crack", "world")
    one = fem.Constant(specimen.mesh, 1.0)
    length = fem.assemble_scalar(form(one * specimen.ds()(specimen.tag("top")),
                                      name="test_meshes: length of top"))
    length = comm.allreduce(length, op=MPI.SUM)
    assert length == pytest.approx(specimen.dimensions.width, rel=1e-12)
    assert isinstance(specimen.ds(), ufl.Measure)


def test_dimension_overrides_and_write_msh(comm, mpi_tmp_path):
    path = mpi_tmp_path / "plate.msh"
    specimen = plate_hole.build(comm, h_min=0.5, h_max=2.0, radius=3.0, refine_height=1.0,
                                write_msh=path)
    assert specimen.dimensions.radius == 3.0
    assert specimen.dimensions.refine_height == 1.0
    area, _, _ = expected("plate_hole", specimen.dimensions)
    assert mesh_area(specimen) == pytest.approx(area, rel=5e-3)
    ok = True
    if comm.rank == 0:
        text = path.read_text()
        ok = all(f'"{name}"' in text for name in plate_hole.GROUPS)
    assert comm.bcast(ok, root=0)


def test_named_resolutions():
    for name in NAMES:
        res = meshes.resolutions(name)
        assert "quick" in res
        assert all(isinstance(s, MeshSizes) for s in res.values())
    assert [meshes.resolutions("plate_hole")[k].h_min for k in ("coarse", "moderate", "fine")] \
        == [0.2, 0.1, 0.05]
    assert meshes.resolutions("single_edge_crack")["paper"].h_min == 0.05
    assert meshes.resolutions("double_edge_crack")["paper"].h_min == 0.05


@pytest.mark.parametrize("builder, kwargs, match", [
    (plate_hole.build, {"radius": 12.0}, "radius"),
    (plate_hole.build, {"thickness": 1.0}, "unknown dimension"),
    (plate_hole.build, {"h_min": 2.0, "h_max": 1.0}, "h_min"),
    (single_edge_crack.build, {"crack_length": 25.0}, "crack_length"),
    (single_edge_crack.build, {"pin_offset": 27.0}, "pin_offset"),
    (double_edge_crack.build, {"crack_length": 11.0}, "crack_length"),
    (double_edge_crack.build, {"h_hole": 0.5}, "no holes"),
])
def test_invalid_input_raises_before_meshing(comm, builder, kwargs, match):
    with pytest.raises(SpecimenError, match=match):
        builder(comm, **kwargs)


def test_gmsh_failure_raises_on_every_rank(comm):
    """An error while drawing on rank 0 must not leave the other ranks waiting."""
    def draw(gmsh):
        raise RuntimeError("drawing failed on purpose")

    box = RefinementBox(0.0, 1.0, 0.0, 1.0)
    with pytest.raises(SpecimenError, match="drawing failed on purpose"):
        build_specimen(comm, "broken", draw, None, MeshSizes(0.1, 0.2), box)
