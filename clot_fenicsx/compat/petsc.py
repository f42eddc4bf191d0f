"""PETSc vectors of dolfinx Functions, and the Dirichlet lifting and setting of PETSc
vectors (the factor's keyword changed in dolfinx 0.8)."""

from __future__ import annotations

from collections.abc import Sequence

__all__ = ["apply_lifting", "petsc_vector", "set_bc"]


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
