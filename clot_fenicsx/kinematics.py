"""Kinematics of the solid skeleton (UFL only).

Plane strain embeds the in-plane 2x2 displacement gradient in a 3x3 deformation
gradient with F33 = 1, so every constitutive formula is written once, in 3D.
"""

from __future__ import annotations

import ufl


def embed_plane_strain(A2):
    """3x3 tensor [[A, 0], [0, 1]] from a 2x2 UFL tensor A (F33 = 1)."""
    return ufl.as_matrix(
        [
            [A2[0, 0], A2[0, 1], 0.0],
            [A2[1, 0], A2[1, 1], 0.0],
            [0.0, 0.0, 1.0],
        ]
    )


def deformation_gradient(u):
    """F = I + Grad u as a 3x3 UFL tensor (plane strain for 2D displacements)."""
    gdim = u.ufl_shape[0]
    F = ufl.Identity(gdim) + ufl.grad(u)
    if gdim == 2:
        return embed_plane_strain(F)
    if gdim == 3:
        return F
    raise ValueError(f"displacement must have 2 or 3 components, got {gdim}")


def in_plane(T3, gdim: int):
    """The gdim x gdim block of a 3x3 tensor (for contracting with 2D test gradients)."""
    if gdim == 3:
        return T3
    return ufl.as_matrix([[T3[i, j] for j in range(gdim)] for i in range(gdim)])


def in_plane_transpose(T3, gdim: int):
    """The transpose of the gdim x gdim block of a 3x3 tensor, e.g. F^T for the Cauchy
    stress T = P F^T / J of a plane-strain problem (P holds the in-plane columns)."""
    return in_plane(T3, gdim).T


def spatial_gradient(F3, grad_X, gdim: int):
    """grad_x f = F^{-T} Grad_X f for a scalar field (in-plane part in 2D)."""
    Finv = ufl.inv(in_plane(F3, gdim))
    return Finv.T * grad_X
