"""The one module behind which every dolfinx call whose API changed between 0.5 and 0.9 lives.

The project runs on Debian 12's dolfinx 0.5.2 (basix 0.5.1, FFCx 0.5.0, UFL 2022.2) and on
Debian 13's dolfinx 0.9.0 (basix 0.9, FFCx 0.9, UFL 2024.2); CI tests both. Each helper
dispatches on :data:`DOLFINX_VERSION`. Everything else in the package (and the tests) calls
these helpers instead of the version-dependent dolfinx, UFL, basix or FFCx API:

* elements: :func:`scalar_element`, :func:`vector_element`, :func:`tensor_element`,
  :func:`quadrature_element`, :func:`mixed_element`, :func:`value_shape`;
* spaces, forms, expressions, all compiled with the project's JIT options and recorded by
  :data:`clot_fenicsx.jit.compile_timer`: :func:`function_space`, :func:`form`,
  :func:`expression`, :func:`evaluate_expression_on_cells`;
* JIT options: :func:`form_compiler_options`, :func:`jit_kwargs`, :func:`install_jit_defaults`,
  :func:`dolfinx_jit_defaults`, :func:`merged_jit_options`, :func:`ffcx_default_options`, and
  :func:`exact_float_literals` (FFCx 0.9 rounds literals of generated code to 16 digits);
* quadrature and interpolation points: :func:`quadrature_rule`, :func:`quadrature_points`,
  :func:`interpolation_points`;
* meshes, always with :func:`stabilize_coordinate_element` applied: :func:`unit_square`,
  :func:`rectangle`, :func:`box`, :func:`model_to_mesh`; :func:`coordinate_element_is_stable`;
* mesh and dofmap arrays: :func:`local_cells`, :func:`geometry_dofmap`, :func:`cell_dofs`,
  :func:`entities_to_geometry`, :func:`vtk_mesh`;
* PETSc vectors and Dirichlet conditions: :func:`petsc_vector`, :func:`apply_lifting`,
  :func:`set_bc`.

Importing this module makes :func:`clot_fenicsx.jit.jit_options` dolfinx's JIT defaults too
(:func:`install_jit_defaults`), so that a form compiled inside dolfinx itself lands in the
same cache with the same flags, and makes FFCx print float literals exactly
(:func:`exact_float_literals`).
"""

from __future__ import annotations

from collections.abc import Sequence

import basix
import dolfinx
import dolfinx.fem
import dolfinx.mesh
import dolfinx.plot
import numpy as np
import ufl

from clot_fenicsx import jit

__all__ = [
    "DOLFINX_VERSION",
    "apply_lifting",
    "box",
    "cell_dofs",
    "coordinate_element_is_stable",
    "dolfinx_jit_defaults",
    "entities_to_geometry",
    "evaluate_expression_on_cells",
    "exact_float_literals",
    "expression",
    "ffcx_default_options",
    "form",
    "form_compiler_options",
    "function_space",
    "geometry_dofmap",
    "install_jit_defaults",
    "interpolation_points",
    "jit_kwargs",
    "local_cells",
    "merged_jit_options",
    "mixed_element",
    "model_to_mesh",
    "petsc_vector",
    "quadrature_element",
    "quadrature_points",
    "quadrature_rule",
    "rectangle",
    "scalar_element",
    "set_bc",
    "stabilize_coordinate_element",
    "tensor_element",
    "unit_square",
    "value_shape",
    "vector_element",
    "vtk_mesh",
]

#: (major, minor, patch) of the dolfinx in use.
DOLFINX_VERSION: tuple[int, int, int] = tuple(
    int("".join(ch for ch in part if ch.isdigit()) or 0)
    for part in dolfinx.__version__.split(".")[:3])

# API eras: UFL elements and ``*_params`` keywords (0.5), ``*_options`` keywords (>= 0.6),
# basix.ufl elements and ``plot.vtk_mesh`` (>= 0.7), ``fem.functionspace`` and
# ``Expression.eval(mesh, cells)`` (>= 0.8).
_V05 = DOLFINX_VERSION < (0, 6)
_UFL_ELEMENTS = DOLFINX_VERSION < (0, 7)
_V08 = DOLFINX_VERSION >= (0, 8)


# --- JIT options ------------------------------------------------------------------------------

def form_compiler_options() -> dict:
    """FFCx options of the project (``form_compiler_params`` in 0.5): float64 kernels, which
    FFCx 0.5 spells ``"double"`` and later versions as the numpy type. A fresh dict on every
    call: dolfinx 0.5 writes into the dict it is given."""
    if _V05:
        return {"scalar_type": "double"}
    return {"scalar_type": np.float64}


def dolfinx_jit_defaults() -> dict:
    """dolfinx's table of default JIT options, ``{name: (value, description)}``."""
    import dolfinx.jit

    for name in ("DOLFINX_DEFAULT_JIT_PARAMETERS", "DOLFINX_DEFAULT_JIT_OPTIONS"):
        table = getattr(dolfinx.jit, name, None)
        if table is not None:
            return table
    raise RuntimeError(f"dolfinx {dolfinx.__version__}: no table of default JIT options")


def merged_jit_options() -> dict:
    """The JIT options dolfinx uses when a call passes none (defaults, then JSON files)."""
    import dolfinx.jit

    if _V05:
        return dolfinx.jit.get_parameters()
    return dolfinx.jit.get_options()


def ffcx_default_options() -> dict:
    """FFCx's table of default options, ``{name: (value, description)}``."""
    if _V05:
        import ffcx.parameters

        return ffcx.parameters.FFCX_DEFAULT_PARAMETERS
    import ffcx.options

    return ffcx.options.FFCX_DEFAULT_OPTIONS


def install_jit_defaults() -> None:
    """Make :func:`clot_fenicsx.jit.jit_options` dolfinx's defaults, so that a form compiled
    by dolfinx itself (e.g. inside ``dolfinx.fem.petsc.LinearProblem``) uses the same cache
    and flags."""
    defaults = dolfinx_jit_defaults()
    for key, value in jit.jit_options().items():
        if key in defaults:
            defaults[key] = (value, defaults[key][1])


def exact_float_literals() -> bool:
    """Make FFCx (>= 0.8) write float literals of generated C code with all the digits of
    their float64 value; returns True when FFCx's code printer is (now) exact.

    FFCx 0.8-0.9 prints every literal and table value with 16 significant digits
    (``f"{x:.16}"`` in ``CFormatter._format_number``), which rounds float64 values that need
    17, e.g. sqrt(216) = 14.696938456699069 becomes 14.69693845669907 (1.2e-16 relative). FFCx
    0.5 prints ``repr(x)`` (shortest round trip). Most results do not notice; ill-conditioned
    ones do: the inverse Langevin function near locking amplifies a one-ulp change of its
    argument by 1/(1 - x) (1e-13 at x = 0.999). Printing ``repr`` as FFCx 0.5 does keeps the
    compiled kernels' constants identical on both versions. No-op for FFCx 0.5.
    """
    if _V05:
        return True
    try:
        from ffcx.codegeneration.C import c_implementation
    except ImportError:  # pragma: no cover - another FFCx layout
        return False
    formatter = getattr(c_implementation, "CFormatter", None)
    original = getattr(formatter, "_format_number", None)
    if original is None:  # pragma: no cover - another FFCx layout
        return False
    if getattr(original, "_clot_exact", False):
        return True

    def _format_number(self, x):
        if isinstance(x, complex):
            return f"({float(x.real)!r}+I*{float(x.imag)!r})"
        if isinstance(x, float):
            return repr(float(x))
        return original(self, x)

    _format_number._clot_exact = True
    formatter._format_number = _format_number
    return True


install_jit_defaults()
exact_float_literals()


def _jit_kwargs() -> dict:
    """Keyword arguments carrying the project's JIT options, named for this dolfinx."""
    if _V05:
        return {"form_compiler_params": form_compiler_options(),
                "jit_params": jit.jit_options()}
    return {"form_compiler_options": form_compiler_options(),
            "jit_options": jit.jit_options()}


def jit_kwargs(cache=None) -> dict:
    """Keyword arguments for a direct ``dolfinx.fem.form``/``Expression`` call with the
    project's options (``cache`` overrides the directory, e.g. to force a cold compile)."""
    kwargs = _jit_kwargs()
    key = "jit_params" if _V05 else "jit_options"
    kwargs[key] = jit.jit_options(cache=cache)
    return kwargs


def _is_cache_hit(compiled) -> bool | None:
    """True when FFCx loaded ``compiled`` from the cache (its generated code is then None)."""
    code = getattr(compiled, "code", None)  # (declarations, implementation) from FFCx
    if isinstance(code, tuple):
        return all(c is None for c in code)
    return None


# --- cells ------------------------------------------------------------------------------------

def _cell_name(cell) -> str:
    """Cell name from a str, ufl.Cell, dolfinx/basix CellType or dolfinx Mesh."""
    if isinstance(cell, str):
        return cell
    if hasattr(cell, "topology") and hasattr(cell, "geometry"):  # a dolfinx Mesh
        return cell.topology.cell_type.name
    if hasattr(cell, "cellname"):  # ufl.Cell
        return cell.cellname()
    if hasattr(cell, "name"):  # dolfinx.mesh.CellType / basix.CellType
        return cell.name
    raise TypeError(f"cannot tell the cell type of {cell!r}")


def _ufl_cell(cell):
    """A ufl.Cell; a mesh gives its own cell (with its geometric dimension)."""
    if hasattr(cell, "ufl_cell"):
        return cell.ufl_cell()
    if isinstance(cell, ufl.Cell):
        return cell
    return ufl.Cell(_cell_name(cell))


def _gdim(cell) -> int:
    """Geometric dimension of a mesh; for a cell (which in UFL >= 2023.2 has none of its own),
    that of a mesh of such cells embedded in their own dimension (the topological one)."""
    if hasattr(cell, "geometry"):
        return cell.geometry.dim
    c = _ufl_cell(cell)
    if hasattr(c, "geometric_dimension"):  # UFL 2022
        return c.geometric_dimension()
    return c.topological_dimension()


# --- elements ---------------------------------------------------------------------------------

def _basix_family(family: str) -> str:
    """basix.ufl's name of a UFL family name ("CG" is deprecated there)."""
    return {"CG": "Lagrange", "Q": "Lagrange"}.get(family, family)


def scalar_element(cell, degree: int, family: str = "CG"):
    """Scalar element; ``cell`` is a name ("triangle"), ufl.Cell, CellType or a mesh."""
    if family == "Quadrature":
        return quadrature_element(cell, degree)
    if _UFL_ELEMENTS:
        return ufl.FiniteElement(family, _ufl_cell(cell), degree)
    import basix.ufl
    return basix.ufl.element(_basix_family(family), _cell_name(cell), degree)


def vector_element(cell, degree: int, family: str = "CG", dim: int | None = None):
    """Vector element with ``dim`` components (default: the geometric dimension)."""
    if family == "Quadrature":
        return quadrature_element(cell, degree, shape=(dim or _gdim(cell),))
    if _UFL_ELEMENTS:
        return ufl.VectorElement(family, _ufl_cell(cell), degree, dim=dim)
    import basix.ufl
    return basix.ufl.element(_basix_family(family), _cell_name(cell), degree,
                             shape=(dim or _gdim(cell),))


def tensor_element(cell, degree: int, family: str = "CG", shape: tuple[int, int] = (3, 3),
                   symmetry: bool | None = None):
    """Tensor element of ``shape`` (default 3x3, e.g. the plane-strain-embedded Be)."""
    if family == "Quadrature":
        if symmetry:
            raise ValueError("symmetric quadrature tensor elements are not supported")
        return quadrature_element(cell, degree, shape=tuple(shape))
    if _UFL_ELEMENTS:
        return ufl.TensorElement(family, _ufl_cell(cell), degree, shape=tuple(shape),
                                 symmetry=symmetry)
    import basix.ufl
    return basix.ufl.element(_basix_family(family), _cell_name(cell), degree, shape=tuple(shape),
                             symmetry=symmetry)


def quadrature_element(cell, degree: int, shape: tuple[int, ...] = ()):
    """Quadrature element (scheme "default") of value ``shape``: (), (n,) or (m, n).

    Its points are :func:`quadrature_points` ``(cell, degree)``. Forms using a coefficient in
    this space need ``metadata={"quadrature_degree": degree, "quadrature_scheme": "default"}``.
    """
    shape = tuple(shape)
    if _UFL_ELEMENTS:
        c = _ufl_cell(cell)
        if shape == ():
            return ufl.FiniteElement("Quadrature", c, degree, quad_scheme="default")
        if len(shape) == 1:
            return ufl.VectorElement("Quadrature", c, degree, dim=shape[0],
                                     quad_scheme="default")
        return ufl.TensorElement("Quadrature", c, degree, shape=shape, quad_scheme="default")
    import basix.ufl
    return basix.ufl.quadrature_element(_cell_name(cell), value_shape=shape, degree=degree)


def mixed_element(elements: Sequence):
    """Mixed element of ``elements`` (use ``ufl.split(w)`` in forms, not ``w.split()``)."""
    if _UFL_ELEMENTS:
        return ufl.MixedElement(list(elements))
    import basix.ufl
    return basix.ufl.mixed_element(list(elements))


# --- spaces, forms, expressions ---------------------------------------------------------------

def function_space(mesh, element, name: str | None = None):
    """Function space on ``mesh``; the element's dofmap is JIT-compiled with the project's
    options in dolfinx 0.5 (recorded by the compile timer as kind "element")."""
    label = name or str(element)
    with jit.compile_timer.measure(label, "element"):
        if _V08:
            return dolfinx.fem.functionspace(mesh, element)
        return dolfinx.fem.FunctionSpace(mesh, element, **_jit_kwargs())


def form(ufl_form, name: str | None = None, dtype=np.float64):
    """``dolfinx.fem.form`` with the project's JIT options, timed under ``name``.

    ``ufl_form`` may be a form or a (nested) list of forms, as for ``dolfinx.fem.form``.
    """
    with jit.compile_timer.measure(name or "form", "form") as rec:
        compiled = dolfinx.fem.form(ufl_form, dtype=dtype, **_jit_kwargs())
        first = compiled
        while isinstance(first, list) and first:
            first = first[0]
        rec.cache_hit = _is_cache_hit(first)
    return compiled


def expression(ufl_expr, points: np.ndarray, name: str | None = None):
    """``dolfinx.fem.Expression`` of ``ufl_expr`` at reference ``points`` (num_points, tdim),
    with the project's JIT options, timed under ``name``."""
    points = np.asarray(points, dtype=np.float64)
    with jit.compile_timer.measure(name or "expression", "expression") as rec:
        if not _V05:
            ufl_expr = _without_variables(ufl_expr)
        compiled = dolfinx.fem.Expression(ufl_expr, points, **_jit_kwargs())
        rec.cache_hit = _is_cache_hit(compiled)
    return compiled


def _without_variables(ufl_expr):
    """``ufl_expr`` with its derivatives applied and its ``ufl.variable`` labels removed.

    FFCx >= 0.8 hashes an Expression with UFL >= 2023's ``compute_expression_signature``,
    which identifies a variable's label by its global creation count: the same expression
    built twice in one process (after other variables were made) gets another signature and
    is compiled again (FFCx 0.5 numbered labels in order of appearance). FFCx itself lowers
    the algebra and applies the derivatives first, then ignores variables, so doing it here
    changes nothing in the generated code, only makes its signature stable.
    """
    from ufl.algorithms.apply_algebra_lowering import apply_algebra_lowering
    from ufl.algorithms.apply_derivatives import apply_derivatives
    from ufl.corealg.map_dag import map_expr_dag
    from ufl.corealg.multifunction import MultiFunction

    class _StripVariables(MultiFunction):  # over the DAG: each node once (UFL's
        expr = MultiFunction.reuse_if_untouched  # strip_variables walks the tree)

        def variable(self, o, operand, label):
            return operand

    lowered = apply_derivatives(apply_algebra_lowering(ufl_expr))
    return map_expr_dag(_StripVariables(), lowered)


def evaluate_expression_on_cells(expr, cells: np.ndarray | None = None,
                                 mesh=None) -> np.ndarray:
    """Values of a compiled Expression (without Argument) in ``cells`` (local indices; default
    all owned and ghost cells), shaped ``(num_cells, num_points, *value_shape)``.

    Tensor components are row-major, as in a blocked quadrature space's ``x.array``.
    ``mesh`` (the dolfinx Mesh) is taken from the expression's domain when not given.
    """
    if getattr(expr, "argument_function_space", None) is not None:
        raise ValueError("evaluate_expression_on_cells: the Expression has an Argument")
    if mesh is None:
        domain = ufl.domain.extract_unique_domain(expr.ufl_expression)
        mesh = domain.ufl_cargo()
        if _V08 and not hasattr(mesh, "_cpp_object"):  # the C++ mesh: wrap it as eval wants
            mesh = dolfinx.mesh.Mesh(mesh, domain)
    if cells is None:
        cells = local_cells(mesh)
    cells = np.asarray(cells, dtype=np.int32)
    values = expr.eval(mesh, cells) if _V08 else expr.eval(cells)
    num_points = expr.X().shape[0]
    return np.asarray(values).reshape(cells.size, num_points, *expr.ufl_expression.ufl_shape)


# --- quadrature and interpolation points ------------------------------------------------------

def _basix_cell(cell_type) -> basix.CellType:
    return getattr(basix.CellType, _cell_name(cell_type))


def quadrature_rule(cell_type, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Default basix quadrature (points (num_points, tdim), weights) on the reference cell;
    the same points as :func:`quadrature_element` and a ``dx`` of ``quadrature_degree``."""
    points, weights = basix.make_quadrature(_basix_cell(cell_type), degree)
    return np.asarray(points), np.asarray(weights)


def quadrature_points(cell_type, degree: int) -> np.ndarray:
    """Reference points of :func:`quadrature_rule`."""
    return quadrature_rule(cell_type, degree)[0]


def interpolation_points(V) -> np.ndarray:
    """Reference interpolation points of the element of ``V`` (not for quadrature spaces in
    0.5: evaluate an :func:`expression` at :func:`quadrature_points` instead)."""
    return np.asarray(V.element.interpolation_points())


# --- mesh and dofmap arrays -------------------------------------------------------------------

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
    create = dolfinx.plot.create_vtk_mesh if _UFL_ELEMENTS else dolfinx.plot.vtk_mesh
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


# --- PETSc vectors, Dirichlet lifting, value shapes ------------------------------------------

def petsc_vector(u) -> "PETSc.Vec":  # noqa: F821 (petsc4py is imported by dolfinx.fem.petsc)
    """The PETSc vector that shares memory with the dolfinx Function ``u``'s dof array
    (``u.vector`` in 0.5-0.7, ``u.x.petsc_vec`` from 0.8 on); ghosts are updated by
    ``u.x.scatter_forward()`` as usual."""
    x = u.x
    if hasattr(x, "petsc_vec"):
        return x.petsc_vec
    return u.vector


def apply_lifting(b, a: Sequence, bcs: Sequence, x0: Sequence = (), alpha: float = 1.0) -> None:
    """``b -= alpha * sum_j A_j (g_j - x0_j)`` on the Dirichlet dofs' columns (PETSc ``b``;
    ``a`` a list of compiled bilinear forms, ``bcs`` one list of conditions per form).

    The factor is the keyword ``scale`` in dolfinx 0.5-0.7 and ``alpha`` from 0.8 on; it is
    passed by position here, the same place in both."""
    import dolfinx.fem.petsc

    dolfinx.fem.petsc.apply_lifting(b, list(a), [list(c) for c in bcs], list(x0), alpha)


def set_bc(b, bcs: Sequence, x0=None, alpha: float = 1.0) -> None:
    """``b[dofs] = alpha * (g - x0[dofs])`` on the Dirichlet dofs (PETSc ``b`` and ``x0``)."""
    import dolfinx.fem.petsc

    dolfinx.fem.petsc.set_bc(b, list(bcs), x0, alpha)


def value_shape(V_or_element) -> tuple[int, ...]:
    """Value shape of a function space, a sub-space (``W.sub(0)``) or an element made by this
    module: (), (n,) or (m, n). UFL 2022 asks the element (``value_shape()``); UFL >= 2023.2
    the space (a property), and a basix.ufl element the shape its pull-back gives."""
    obj = V_or_element
    shape = getattr(obj, "value_shape", None)
    if callable(shape):  # UFL 2022 element
        return tuple(shape())
    if shape is not None:  # UFL >= 2023.2 / dolfinx >= 0.8 space
        return tuple(shape)
    if hasattr(obj, "pullback"):
        # basix.ufl element: the physical shape on a cell of its own dimension (a symmetric
        # tensor element stores 6 of its 3 x 3 values)
        import basix.ufl

        cell = obj.cell
        domain = ufl.Mesh(basix.ufl.element("Lagrange", cell.cellname(), 1,
                                            shape=(cell.topological_dimension(),)))
        return tuple(obj.pullback.physical_value_shape(obj, domain))
    return tuple(obj.ufl_element().value_shape())  # dolfinx 0.5 space


# --- meshes -----------------------------------------------------------------------------------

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
    if not _UFL_ELEMENTS:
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
    if not _UFL_ELEMENTS:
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
