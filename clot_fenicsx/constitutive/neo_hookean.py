r"""A plain compressible neo-Hookean skeleton with constant permeability, plugged into the
same coupled solver for verification problems with closed-form solutions (Terzaghi) and
as the performance baseline.

    W = mu/2 (I1 - 3) - mu ln J + lambda/2 (ln J)^2

Small-strain limit: constrained (oedometric) modulus H_A = lambda + 2 mu.
It has no internal variables and no damage (Y_eqv = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import ufl


@dataclass(frozen=True)
class NeoHookeanSolid:
    mu: float  # MPa
    lmbda: float  # MPa
    k: float  # permeability, mm^2/(MPa s)
    n_0S: float = 0.5
    cd0_over_beta: float = 0.0  # mm^2, regularisation of the (trivial) Ybar equation

    internal_variables = ()

    @property
    def constrained_modulus(self) -> float:
        return self.lmbda + 2.0 * self.mu

    def material_state(self, F, Ybar, current, committed, implicit_damage=True):
        from . import MaterialState

        return MaterialState(F, None, None, None, None)

    def energy_of_F(self, F):
        J = ufl.det(F)
        lnJ = ufl.ln(J)
        return (0.5 * self.mu * (ufl.tr(F.T * F) - 3.0) - self.mu * lnJ
                + 0.5 * self.lmbda * lnJ * lnJ)

    def effective_first_piola(self, s):
        F = s.F
        J = ufl.det(F)
        FinvT = ufl.inv(F).T
        # chain rule over the invariants, derivatives by ufl.diff
        I1v, Jv = ufl.variable(ufl.tr(F.T * F)), ufl.variable(J)
        lnJ = ufl.ln(Jv)
        W = 0.5 * self.mu * (I1v - 3.0) - self.mu * lnJ + 0.5 * self.lmbda * lnJ * lnJ
        return 2.0 * ufl.diff(W, I1v) * F + J * ufl.diff(W, Jv) * FinvT

    def local_driving_force(self, s):
        return 0.0 * ufl.det(s.F)

    def damage_from_driving_force(self, Ybar, d_n):
        return d_n

    def regularization(self, d):
        return ufl.as_ufl(self.cd0_over_beta)

    def permeability_of(self, J):
        return self.k + 0.0 * J
