"""The dolfinx version in use and the API eras the compatibility helpers dispatch on."""

from __future__ import annotations

import dolfinx

__all__ = ["DOLFINX_VERSION", "UFL_ELEMENTS", "V05", "V08"]

#: (major, minor, patch) of the dolfinx in use.
DOLFINX_VERSION: tuple[int, int, int] = tuple(
    int("".join(ch for ch in part if ch.isdigit()) or 0)
    for part in dolfinx.__version__.split(".")[:3])

# API eras: UFL elements and ``*_params`` keywords (0.5), ``*_options`` keywords (>= 0.6),
# basix.ufl elements and ``plot.vtk_mesh`` (>= 0.7), ``fem.functionspace`` and
# ``Expression.eval(mesh, cells)`` (>= 0.8).
V05 = DOLFINX_VERSION < (0, 6)
UFL_ELEMENTS = DOLFINX_VERSION < (0, 7)
V08 = DOLFINX_VERSION >= (0, 8)
