"""The one package behind which every dolfinx call whose API changed between 0.5 and 0.9 lives.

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

The helpers live in modules by job and are all re-exported here (``from clot_fenicsx import
compat; compat.form(...)``): :mod:`.version` (:data:`DOLFINX_VERSION` and the API eras),
:mod:`.compiler` (JIT options), :mod:`.elements` (cells, elements, value shapes),
:mod:`.fem` (spaces, forms, expressions, quadrature points), :mod:`.mesh` (meshes and their
arrays), :mod:`.petsc` (PETSc vectors, lifting). A helper that does not depend on the
dolfinx version does not belong here.

Importing this package makes :func:`clot_fenicsx.jit.jit_options` dolfinx's JIT defaults too
(:func:`install_jit_defaults`), so that a form compiled inside dolfinx itself lands in the
same cache with the same flags, and makes FFCx print float literals exactly
(:func:`exact_float_literals`).
"""

from __future__ import annotations

from .compiler import (
    dolfinx_jit_defaults,
    exact_float_literals,
    ffcx_default_options,
    form_compiler_options,
    install_jit_defaults,
    jit_kwargs,
    merged_jit_options,
)
from .elements import (
    mixed_element,
    quadrature_element,
    scalar_element,
    tensor_element,
    value_shape,
    vector_element,
)
from .fem import (
    evaluate_expression_on_cells,
    expression,
    form,
    function_space,
    interpolation_points,
    quadrature_points,
    quadrature_rule,
)
from .mesh import (
    box,
    cell_dofs,
    coordinate_element_is_stable,
    entities_to_geometry,
    geometry_dofmap,
    local_cells,
    model_to_mesh,
    rectangle,
    stabilize_coordinate_element,
    unit_square,
    vtk_mesh,
)
from .petsc import apply_lifting, petsc_vector, set_bc
from .version import DOLFINX_VERSION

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
