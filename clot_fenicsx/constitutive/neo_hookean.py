r"""A plain compressible neo-Hookean skeleton with constant permeability, plugged into the
same coupled solver for verification problems with closed-form solutions (Terzaghi) and
as the performance baseline.

    W = mu/2 (I1 - 3) - mu ln J + lambda/2 (ln J)^2

Small-strain limit: shear modulus mu, Lame constant lambda (``initial_moduli``), constrained
(oedometric) modulus H_A = lambda + 2 mu. It has no internal variables (no return map) and
no damage (Y_eqv = 0). It implements ``protocol.MaterialModel``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import ufl

from .protocol import MaterialState


@dataclass(frozen=True)
class NeoHookeanSolid:
    mu: float  # MPa
    lmbda: float  # MPa
    k: float  # permeability, mm^2/(MPa s)
    n_0S: float = 0.5
    cd0_over_beta: float = 0.0  # mm^2, regularization c_d/beta_d of the (trivial) Ybar equation
    rho_SR: float = 1.4e-9  # t/mm^3, true density of the solid (the clot's default)
    rho_FR: float = 1.0e-9  # t/mm^3, true density of the fluid (water)

    internal_variables = ()

    @property
    def constrained_modulus(self) -> float:
        return self.lmbda + 2.0 * self.mu

    def material_state(self, F, Ybar, current, committed, *, dt, implicit_damage=True,
                       F_switch=None):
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

    def nonlocal_source(self, s, guard):
        """Y = 0 (no damage; no compaction point to guard)."""
        return self.local_driving_force(s)

    def breaking_weight_of(self, s):
        """0.0: no broken points."""
        return 0.0

    def crack_drainage(self, s):
        """None: no broken points."""
        return None

    def crack_storage(self, s):
        """None: no broken points."""
        return None

    def damage_energy_release(self, s):
        """None: no damage."""
        return None

    def regularization(self, d):
        return ufl.as_ufl(self.cd0_over_beta)

    def permeability_of(self, J):
        return self.k + 0.0 * J

    def solid_fraction(self, J):
        return self.n_0S / J

    def mixture_density(self, J):
        n_S = self.solid_fraction(J)
        return n_S * self.rho_SR + (1.0 - n_S) * self.rho_FR

    def initial_moduli(self) -> tuple[float, float]:
        """(mu, lambda): the small-strain moduli of W (its tangent at F = I)."""
        return float(self.mu), float(self.lmbda)

    @property
    def critical_damage(self) -> None:
        """None: no damage."""
        return None

    @property
    def nonlocal_length(self) -> float:
        return math.sqrt(self.cd0_over_beta)

    def parameter_dict(self) -> dict:
        return {"model": "neo-Hookean", **dataclasses.asdict(self)}

    def make_return_map(self, state, F, Ybar, dt, F_switch=None):
        """None: no internal variables."""
        return None
