"""Tests of clot_fenicsx.compat on dolfinx 0.5 and 0.9 (serially and under mpirun -n 2)."""

import math

import dolfinx
import dolfinx.fem
import numpy as np
import pytest
import ufl
from mpi4py import MPI

from clot_fenicsx import compat, jit


def global_sum(comm, value):
    return comm.allreduce(value, op=MPI.SUM)


def num_global_cells(mesh):
    return mesh.topology.index_map(mesh.topology.dim).size_global


def num_global_dofs(V):
    return V.dofmap.index_map.size_global * V.dofmap.index_map_bs


def integrate(comm, integrand, name=None):
    return global_sum(comm, dolfinx.fem.assemble_scalar(compat.form(integrand, name=name)))


@pytest.fixture(scope="module")
def mesh():
    return compat.unit_square(MPI.COMM_WORLD, 4, 4)


# --- meshes -----------------------------------------------------------------------------------

def test_unit_square_rectangle_box(comm):
    square = compat.unit_square(comm, 4, 3)
    assert num_global_cells(square) == 4 * 3 * 2
    quads = compat.unit_square(comm, 2, 2, cell="quadrilateral")
    assert num_global_cells(quads) == 4
    rect = compat.rectangle(comm, (1.0, -1.0), (4.0, 1.0), 6, 2, diagonal="crossed")
    assert num_global_cells(rect) == 6 * 2 * 4
    area = integrate(comm, dolfinx.fem.Constant(rect, 1.0) * ufl.dx(domain=rect))
    assert area == pytest.approx(6.0, rel=1e-13)
    cube = compat.box(comm, (0, 0, 0), (1, 2, 3), (1, 2, 1))
    assert num_global_cells(cube) == 6 * 2
    assert cube.geometry.x.shape[1] == 3
    with pytest.raises(ValueError, match="diagonal"):
        compat.unit_square(comm, 1, 1, diagonal="diagonal")


_FFCX_REWRITES_COORDINATE_ELEMENT = compat.DOLFINX_VERSION < (0, 7)


@pytest.mark.skipif(not _FFCX_REWRITES_COORDINATE_ELEMENT,
                    reason="basix coordinate elements (dolfinx >= 0.7) are not rewritten by FFCx")
def test_meshes_have_equispaced_coordinate_element(comm):
    for msh in (compat.unit_square(comm, 1, 1), compat.box(comm, (0, 0, 0), (1, 1, 1), (1, 1, 1))):
        element = msh.ufl_domain().ufl_coordinate_element()
        assert element.sub_elements()[0].variant() == "equispaced"
        assert compat.value_shape(element) == (msh.geometry.dim,)
    # idempotent
    msh = compat.unit_square(comm, 1, 1)
    element = msh.ufl_domain().ufl_coordinate_element()
    assert compat.stabilize_coordinate_element(msh).ufl_domain().ufl_coordinate_element() is element


@pytest.mark.skip_in_parallel  # two cold compiles in private caches; the drift is rank-local
def test_coordinate_element_fix_stops_signature_drift(tmp_path):
    """On a cache miss FFCx 0.5 rewrites the mesh's coordinate element; without the fix the
    same form built afterwards has another signature (and is compiled again). With dolfinx
    >= 0.7 nothing is rewritten: both meshes give stable signatures."""

    def mass_form(msh):
        V = compat.function_space(msh, compat.scalar_element(msh, 1))
        u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
        return u * v * ufl.dx

    def compile_twice(msh, cache):
        """Signatures of two identical forms compiled in sequence into an empty cache, and
        whether the second one was found in the cache."""
        first, second = mass_form(msh), mass_form(msh)
        sig_first = first.signature()
        dolfinx.fem.form(first, **compat.jit_kwargs(cache=cache))
        sig_second = second.signature()
        hit = dolfinx.fem.form(second, **compat.jit_kwargs(cache=cache)).code == (None, None)
        return sig_first, sig_second, hit

    raw = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 2, 2)
    before, after, hit = compile_twice(raw, tmp_path / "raw")
    if _FFCX_REWRITES_COORDINATE_ELEMENT:
        assert before != after and not hit, "FFCx no longer rewrites the coordinate element?"
    else:
        assert before == after and hit

    fixed = compat.unit_square(MPI.COMM_SELF, 2, 2)
    before, after, hit = compile_twice(fixed, tmp_path / "fixed")
    assert before == after and hit


def test_identical_forms_compile_once(mesh):
    V = compat.function_space(mesh, compat.scalar_element(mesh, 2))
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    a1 = ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx
    compat.form(a1, name="stiffness P2 (first)")
    a2 = ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx
    assert a2.signature() == a1.signature()
    compat.form(a2, name="stiffness P2 (second)")
    second = jit.compile_timer.records()[-1]
    assert (second.name, second.kind) == ("stiffness P2 (second)", "form")
    assert second.cache_hit is True


# --- elements and spaces ----------------------------------------------------------------------

def test_function_space_dofs(mesh):
    n_vertices = 5 * 5
    n_p2 = 9 * 9
    P1 = compat.scalar_element(mesh, 1)
    P2v = compat.vector_element(mesh, 2)
    assert compat.value_shape(P2v) == (2,)
    assert compat.value_shape(compat.vector_element("triangle", 1, dim=3)) == (3,)
    T = compat.tensor_element(mesh, 1, family="DG", shape=(3, 3))
    assert compat.value_shape(T) == (3, 3)
    symmetric = compat.tensor_element(mesh, 0, family="DG", symmetry=True)
    assert compat.value_shape(symmetric) == (3, 3)
    assert num_global_dofs(compat.function_space(mesh, P1)) == n_vertices
    assert num_global_dofs(compat.function_space(mesh, P2v)) == 2 * n_p2
    W = compat.function_space(mesh, compat.mixed_element([P2v, P1, P1]))
    assert num_global_dofs(W) == 2 * n_p2 + 2 * n_vertices
    assert W.num_sub_spaces == 3
    assert num_global_dofs(compat.function_space(mesh, T)) == 9 * 3 * num_global_cells(mesh)


@pytest.mark.parametrize("degree, num_points", [(2, 3), (4, 6)])
@pytest.mark.parametrize("shape", [(), (2,), (3, 3)])
def test_quadrature_space_dofs(mesh, degree, num_points, shape):
    points = compat.quadrature_points(mesh.topology.cell_type, degree)
    assert points.shape == (num_points, 2)
    Q = compat.function_space(mesh, compat.quadrature_element(mesh, degree, shape=shape))
    assert Q.dofmap.index_map_bs == int(np.prod(shape))
    assert Q.dofmap.index_map.size_global == num_global_cells(mesh) * num_points
    assert compat.cell_dofs(Q).shape == (compat.local_cells(mesh).size, num_points)


def test_quadrature_points_and_weights():
    points, weights = compat.quadrature_rule("triangle", 2)
    assert weights.sum() == pytest.approx(0.5, rel=1e-14)  # area of the reference triangle
    assert np.all(points >= 0) and np.all(points.sum(axis=1) <= 1)
    for cell in ("triangle", dolfinx.mesh.CellType.triangle, ufl.triangle):
        np.testing.assert_array_equal(compat.quadrature_points(cell, 2), points)


def test_interpolation_points(mesh):
    P1 = compat.function_space(mesh, compat.scalar_element(mesh, 1))
    np.testing.assert_allclose(compat.interpolation_points(P1),
                               [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    P2 = compat.function_space(mesh, compat.scalar_element(mesh, 2))
    assert compat.interpolation_points(P2).shape == (6, 2)


# --- expressions ------------------------------------------------------------------------------

def _physical_points(mesh, cells, X):
    """Affine map of reference points X to cells (triangles)."""
    nodes = mesh.geometry.x[compat.geometry_dofmap(mesh)[cells]][:, :, :2]  # (cells, 3, 2)
    x0, x1, x2 = nodes[:, 0], nodes[:, 1], nodes[:, 2]
    return (x0[:, None, :] + X[None, :, 0, None] * (x1 - x0)[:, None, :]
            + X[None, :, 1, None] * (x2 - x0)[:, None, :])


def test_expression_of_p1_function_is_exact(mesh):
    V = compat.function_space(mesh, compat.scalar_element(mesh, 1))
    u = dolfinx.fem.Function(V)
    u.interpolate(lambda x: 1.0 + 2.0 * x[0] - 3.0 * x[1])
    X = compat.quadrature_points(mesh.topology.cell_type, 2)
    cells = compat.local_cells(mesh)

    values = compat.evaluate_expression_on_cells(compat.expression(u, X, name="u at qp"), cells)
    assert values.shape == (cells.size, X.shape[0])
    x = _physical_points(mesh, cells, X)
    np.testing.assert_allclose(values, 1.0 + 2.0 * x[..., 0] - 3.0 * x[..., 1], atol=1e-13)

    grad = compat.evaluate_expression_on_cells(compat.expression(ufl.grad(u), X))
    assert grad.shape == (cells.size, X.shape[0], 2)
    np.testing.assert_allclose(grad, np.broadcast_to([2.0, -3.0], grad.shape), atol=1e-12)

    sub = cells[::3]
    tensor = ufl.as_matrix([[u, 0, 0], [0, 2 * u, 0], [0, 0, 1]])
    t = compat.evaluate_expression_on_cells(compat.expression(tensor, X), sub)
    assert t.shape == (sub.size, X.shape[0], 3, 3)
    np.testing.assert_allclose(t[..., 1, 1], 2 * values[::3], atol=1e-12)
    assert jit.compile_timer.records()[-3].name == "u at qp"


def test_expression_constants_that_a_derivative_removes(mesh):
    # d(3a)/da + b = 3 + b: ``a`` is gone after differentiation, ``b`` must still be read as
    # b (dolfinx 0.5 / FFCx 0.5 counted the constants differently and gave 3 + a = 4.5)
    a = dolfinx.fem.Constant(mesh, 1.5)
    b = dolfinx.fem.Constant(mesh, 2.0)
    c = dolfinx.fem.Constant(mesh, 7.0)
    va = ufl.variable(a)
    expr = ufl.as_vector([ufl.diff(3.0 * va, va) + b, c * b])
    X = compat.quadrature_points(mesh.topology.cell_type, 1)
    compiled = compat.expression(expr, X)
    values = compat.evaluate_expression_on_cells(compiled)
    np.testing.assert_allclose(values[..., 0], 5.0, rtol=1e-14)
    np.testing.assert_allclose(values[..., 1], 14.0, rtol=1e-14)
    b.value = -1.0  # a new value is read without recompiling
    values = compat.evaluate_expression_on_cells(compiled)
    np.testing.assert_allclose(values[..., 0], 2.0, rtol=1e-14)
    np.testing.assert_allclose(values[..., 1], -7.0, rtol=1e-14)


def test_quadrature_function_from_expression_integrates_like_the_integrand(comm, mesh):
    """Values written cell by cell into a quadrature space integrate exactly like the UFL
    integrand at the same points: points, weights and dof layout agree."""
    degree = 2
    Q = compat.function_space(mesh, compat.quadrature_element(mesh, degree))
    q = dolfinx.fem.Function(Q)
    x = ufl.SpatialCoordinate(mesh)
    integrand = x[0] * x[0] * x[1] + ufl.sin(3 * x[1])  # not integrated exactly at degree 2
    X = compat.quadrature_points(mesh.topology.cell_type, degree)
    values = compat.evaluate_expression_on_cells(compat.expression(integrand, X))
    q.x.array[compat.cell_dofs(Q)] = values  # owned and ghost cells: no scatter needed
    dx = ufl.dx(metadata={"quadrature_degree": degree, "quadrature_scheme": "default"})
    from_q = integrate(comm, q * dx, name="quadrature function")
    direct = integrate(comm, integrand * dx, name="integrand")
    assert from_q == pytest.approx(direct, rel=1e-13)
    exact = 1.0 / 6.0 + (1.0 - np.cos(3.0)) / 3.0
    assert from_q == pytest.approx(exact, rel=1e-2) and from_q != pytest.approx(exact, rel=1e-9)


def test_float_literals_are_compiled_exactly(mesh):
    """Literals that need 17 significant digits reach the kernel unrounded (FFCx 0.9 prints
    16 unless compat.exact_float_literals is in force)."""
    assert compat.exact_float_literals()
    one = dolfinx.fem.Constant(mesh, 1.0)
    literals = [math.sqrt(216.0), 0.1 + 0.2, 1.0 / 3.0, 297.0 / 175.0, -2.0 / 3.0 * 1e-7]
    assert repr(literals[0]) != f"{literals[0]:.16}"  # the data need the 17th digit
    X = compat.quadrature_points(mesh.topology.cell_type, 1)
    expr = compat.expression(ufl.as_vector([one * v for v in literals]), X, name="literals")
    values = compat.evaluate_expression_on_cells(expr, np.array([0], dtype=np.int32), mesh=mesh)
    assert values[0, 0].tolist() == literals  # bit for bit


# --- plotting and gmsh ------------------------------------------------------------------------

def test_vtk_mesh(mesh):
    n_local = mesh.topology.index_map(2).size_local
    topology, cell_types, x = compat.vtk_mesh(mesh)
    assert topology.shape == (n_local * 4,)
    assert np.all(topology.reshape(-1, 4)[:, 0] == 3)
    assert np.all(cell_types == 5)  # VTK_TRIANGLE
    assert x.shape[1] == 3 and topology.reshape(-1, 4)[:, 1:].max() < x.shape[0]
    V = compat.function_space(mesh, compat.scalar_element(mesh, 2))
    topology, cell_types, x = compat.vtk_mesh(V)
    assert topology.shape == (n_local * 7,)
    assert np.all(cell_types == 69)  # VTK_LAGRANGE_TRIANGLE
    assert x.shape == (V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts, 3)
    facets, facet_types, _ = compat.vtk_mesh(mesh, dim=1, entities=np.arange(2, dtype=np.int32))
    assert facets.shape == (2 * 3,) and np.all(facet_types == 3)  # VTK_LINE


def test_model_to_mesh_rectangle_with_physical_groups(comm):
    import gmsh

    nx, ny = 4, 2
    LEFT, BOTTOM, CLOT = 11, 12, 1
    if comm.rank == 0:
        gmsh.initialize()
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("rectangle")
        geo = gmsh.model.geo
        p = [geo.addPoint(0, 0, 0), geo.addPoint(2, 0, 0), geo.addPoint(2, 1, 0),
             geo.addPoint(0, 1, 0)]
        lines = [geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
        surface = geo.addPlaneSurface([geo.addCurveLoop(lines)])
        for line, n in zip(lines, (nx, ny, nx, ny)):
            geo.mesh.setTransfiniteCurve(line, n + 1)
        geo.mesh.setTransfiniteSurface(surface)
        geo.synchronize()
        gmsh.model.addPhysicalGroup(2, [surface], CLOT)
        gmsh.model.setPhysicalName(2, CLOT, "clot")
        gmsh.model.addPhysicalGroup(1, [lines[3]], LEFT)
        gmsh.model.setPhysicalName(1, LEFT, "left")
        gmsh.model.addPhysicalGroup(1, [lines[0]], BOTTOM)
        gmsh.model.setPhysicalName(1, BOTTOM, "bottom")
        gmsh.model.mesh.generate(2)
    try:
        msh, cell_tags, facet_tags = compat.model_to_mesh(
            gmsh.model if comm.rank == 0 else None, comm, 0, gdim=2)
    finally:
        if comm.rank == 0:
            gmsh.finalize()

    assert num_global_cells(msh) == 2 * nx * ny
    assert msh.geometry.dim == 2
    if _FFCX_REWRITES_COORDINATE_ELEMENT:
        element = msh.ufl_domain().ufl_coordinate_element()
        assert element.sub_elements()[0].variant() == "equispaced"
    n_owned_cells = msh.topology.index_map(2).size_local
    owned = cell_tags.indices < n_owned_cells
    assert global_sum(comm, int(np.count_nonzero(cell_tags.values[owned] == CLOT))) == 2 * nx * ny
    n_owned_facets = msh.topology.index_map(1).size_local
    owned = facet_tags.indices < n_owned_facets
    for tag, expected in ((LEFT, ny), (BOTTOM, nx)):
        count = int(np.count_nonzero(facet_tags.values[owned] == tag))
        assert global_sum(comm, count) == expected
    area = integrate(comm, dolfinx.fem.Constant(msh, 1.0) * ufl.dx(domain=msh))
    assert area == pytest.approx(2.0, rel=1e-13)
