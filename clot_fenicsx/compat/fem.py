"""Function spaces, forms and expressions compiled with the project's JIT options (and
recorded by :data:`clot_fenicsx.jit.compile_timer`); expression evaluation on cells; the
quadrature and interpolation points of the reference cell."""

from __future__ import annotations

import basix
import dolfinx
import dolfinx.fem
import dolfinx.mesh
import numpy as np
import ufl

from clot_fenicsx import jit

from .compiler import compile_kwargs, is_cache_hit
from .elements import cell_name
from .mesh import local_cells
from .version import V05, V08

__all__ = ["evaluate_expression_on_cells", "expression", "form", "function_space",
           "interpolation_points", "quadrature_points", "quadrature_rule"]


def function_space(mesh, element, name: str | None = None):
    """Function space on ``mesh``; the element's dofmap is JIT-compiled with the project's
    options in dolfinx 0.5 (recorded by the compile timer as kind "element")."""
    label = name or str(element)
    with jit.compile_timer.measure(label, "element"):
        if V08:
            return dolfinx.fem.functionspace(mesh, element)
        return dolfinx.fem.FunctionSpace(mesh, element, **compile_kwargs())


def form(ufl_form, name: str | None = None, dtype=np.float64):
    """``dolfinx.fem.form`` with the project's JIT options, timed under ``name``.

    ``ufl_form`` may be a form or a (nested) list of forms, as for ``dolfinx.fem.form``.
    """
    with jit.compile_timer.measure(name or "form", "form") as rec:
        compiled = dolfinx.fem.form(ufl_form, dtype=dtype, **compile_kwargs())
        first = compiled
        while isinstance(first, list) and first:
            first = first[0]
        rec.cache_hit = is_cache_hit(first)
    return compiled


def expression(ufl_expr, points: np.ndarray, name: str | None = None):
    """``dolfinx.fem.Expression`` of ``ufl_expr`` at reference ``points`` (num_points, tdim),
    with the project's JIT options, timed under ``name``."""
    points = np.asarray(points, dtype=np.float64)
    with jit.compile_timer.measure(name or "expression", "expression") as rec:
        if not V05:
            ufl_expr = _without_variables(ufl_expr)
        else:
            ufl_expr = _constants_aligned(ufl_expr)
        compiled = dolfinx.fem.Expression(ufl_expr, points, **compile_kwargs())
        rec.cache_hit = is_cache_hit(compiled)
    return compiled


def _constants_aligned(ufl_expr):
    """``ufl_expr``, or its derivative-applied form if that has fewer ``fem.Constant`` objects.

    dolfinx 0.5 packs the constants of the expression it is given, FFCx 0.5 numbers those of
    the expression after applying the derivatives: a constant that only a derivative removes
    (``diff(3 c, c)``) shifts every later constant, which is then read at a wrong offset
    without an error. Giving FFCx the expression with the derivatives applied makes both
    count the same constants (tests/test_compat.py).
    """
    from ufl.algorithms.analysis import extract_constants

    before = extract_constants(ufl_expr)
    if not before:
        return ufl_expr
    applied = _without_variables(ufl_expr)
    return applied if extract_constants(applied) != before else ufl_expr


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
        if V08 and not hasattr(mesh, "_cpp_object"):  # the C++ mesh: wrap it as eval wants
            mesh = dolfinx.mesh.Mesh(mesh, domain)
    if cells is None:
        cells = local_cells(mesh)
    cells = np.asarray(cells, dtype=np.int32)
    values = expr.eval(mesh, cells) if V08 else expr.eval(cells)
    num_points = expr.X().shape[0]
    return np.asarray(values).reshape(cells.size, num_points, *expr.ufl_expression.ufl_shape)

def _basix_cell(cell_type) -> basix.CellType:
    return getattr(basix.CellType, cell_name(cell_type))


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
