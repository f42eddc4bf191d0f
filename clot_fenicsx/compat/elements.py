"""Cells and finite elements: UFL elements in dolfinx 0.5-0.6, basix.ufl elements from 0.7 on;
and the value shape of a space or element, which each UFL version asks differently."""

from __future__ import annotations

from collections.abc import Sequence

import ufl

from .version import UFL_ELEMENTS

__all__ = ["cell_name", "gdim", "mixed_element", "quadrature_element", "scalar_element",
           "tensor_element", "ufl_cell", "value_shape", "vector_element"]


def cell_name(cell) -> str:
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


def ufl_cell(cell):
    """A ufl.Cell; a mesh gives its own cell (with its geometric dimension)."""
    if hasattr(cell, "ufl_cell"):
        return cell.ufl_cell()
    if isinstance(cell, ufl.Cell):
        return cell
    return ufl.Cell(cell_name(cell))


def gdim(cell) -> int:
    """Geometric dimension of a mesh; for a cell (which in UFL >= 2023.2 has none of its own),
    that of a mesh of such cells embedded in their own dimension (the topological one)."""
    if hasattr(cell, "geometry"):
        return cell.geometry.dim
    c = ufl_cell(cell)
    if hasattr(c, "geometric_dimension"):  # UFL 2022
        return c.geometric_dimension()
    return c.topological_dimension()

def _basix_family(family: str) -> str:
    """basix.ufl's name of a UFL family name ("CG" is deprecated there)."""
    return {"CG": "Lagrange", "Q": "Lagrange"}.get(family, family)


def scalar_element(cell, degree: int, family: str = "CG"):
    """Scalar element; ``cell`` is a name ("triangle"), ufl.Cell, CellType or a mesh."""
    if family == "Quadrature":
        return quadrature_element(cell, degree)
    if UFL_ELEMENTS:
        return ufl.FiniteElement(family, ufl_cell(cell), degree)
    import basix.ufl
    return basix.ufl.element(_basix_family(family), cell_name(cell), degree)


def vector_element(cell, degree: int, family: str = "CG", dim: int | None = None):
    """Vector element with ``dim`` components (default: the geometric dimension)."""
    if family == "Quadrature":
        return quadrature_element(cell, degree, shape=(dim or gdim(cell),))
    if UFL_ELEMENTS:
        return ufl.VectorElement(family, ufl_cell(cell), degree, dim=dim)
    import basix.ufl
    return basix.ufl.element(_basix_family(family), cell_name(cell), degree,
                             shape=(dim or gdim(cell),))


def tensor_element(cell, degree: int, family: str = "CG", shape: tuple[int, int] = (3, 3),
                   symmetry: bool | None = None):
    """Tensor element of ``shape`` (default 3x3, e.g. the plane-strain-embedded Be)."""
    if family == "Quadrature":
        if symmetry:
            raise ValueError("symmetric quadrature tensor elements are not supported")
        return quadrature_element(cell, degree, shape=tuple(shape))
    if UFL_ELEMENTS:
        return ufl.TensorElement(family, ufl_cell(cell), degree, shape=tuple(shape),
                                 symmetry=symmetry)
    import basix.ufl
    return basix.ufl.element(_basix_family(family), cell_name(cell), degree, shape=tuple(shape),
                             symmetry=symmetry)


def quadrature_element(cell, degree: int, shape: tuple[int, ...] = ()):
    """Quadrature element (scheme "default") of value ``shape``: (), (n,) or (m, n).

    Its points are :func:`quadrature_points` ``(cell, degree)``. Forms using a coefficient in
    this space need ``metadata={"quadrature_degree": degree, "quadrature_scheme": "default"}``.
    """
    shape = tuple(shape)
    if UFL_ELEMENTS:
        c = ufl_cell(cell)
        if shape == ():
            return ufl.FiniteElement("Quadrature", c, degree, quad_scheme="default")
        if len(shape) == 1:
            return ufl.VectorElement("Quadrature", c, degree, dim=shape[0],
                                     quad_scheme="default")
        return ufl.TensorElement("Quadrature", c, degree, shape=shape, quad_scheme="default")
    import basix.ufl
    return basix.ufl.quadrature_element(cell_name(cell), value_shape=shape, degree=degree)


def mixed_element(elements: Sequence):
    """Mixed element of ``elements`` (use ``ufl.split(w)`` in forms, not ``w.split()``)."""
    if UFL_ELEMENTS:
        return ufl.MixedElement(list(elements))
    import basix.ufl
    return basix.ufl.mixed_element(list(elements))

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
