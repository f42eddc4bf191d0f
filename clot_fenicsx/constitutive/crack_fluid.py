r"""The fluid of broken points (softening control, not in the paper; docs/parameters.md).

A point with drainage weight w_d (``Damage.breaking_ramp`` with ``drain_onset``: the breaking
weight, or its earlier ramp) belongs to an opened crack. Two terms of the volume balance act
there, each per unit reference volume, mu_r the residual solid's shear modulus:

* drainage (``tau_drain`` > 0): a fluid exchange c p with the open crack at the ambient
  pressure 0, c = w_d / (tau_drain mu_r) (1/(MPa s)), assembled as dt c p q. Without it an
  opening band in a specimen with impermeable faces sucks in fluid, and its tangent has a
  mechanism (docs/fracture.md, "Drainage of broken points");
* storage (``crack_storage`` > 0): S (p - p_n) with S = s_crack w_d / mu_r (1/MPa), the
  crack's fluid held with a compliance. Unlike the drainage, scaled by dt and fading as a
  stalled step is cut, it bounds the pressure update of opened cells at any dt; their
  pressure is otherwise a near-null mode of the tangent. Tried on the single-edge specimen,
  it did not cure the stalls behind the crack tip (docs/fracture.md, "A storage of the crack
  fluid does not cure the plateaus").

A uniform broken block expanded from J_n to J over dt holds
p = (S p_n - (J - J_n)) / (S + dt c) (no flux: p uniform; tests/test_softening.py).
"""

from __future__ import annotations

from dataclasses import dataclass

from .backend import ufl_backend


@dataclass(frozen=True)
class CrackFluid:
    damage: object  # constitutive.damage.Damage
    mu_r: float  # MPa, the residual solid's shear modulus
    tau_drain: float  # s
    crack_storage: float  # -
    drain_onset: float  # -

    @classmethod
    def from_parameters(cls, p, damage, mu_r) -> CrackFluid:
        return cls(damage, mu_r, p.tau_drain, p.crack_storage, p.drain_onset)

    @property
    def active(self) -> bool:
        return self.damage.f_res > 0.0 and self.mu_r > 0.0

    def weight(self, d, H_TC):
        """w_d (UFL) of damage d under the tension-compression switch H_TC."""
        return self.damage.breaking_ramp(d, H_TC, self.drain_onset, ufl_backend())

    def drainage(self, d, H_TC):
        """c (1/(MPa s), UFL), or None without drainage."""
        if not (self.active and self.tau_drain > 0.0):
            return None
        return self.weight(d, H_TC) / (self.tau_drain * self.mu_r)

    def storage(self, d, H_TC):
        """S (1/MPa, UFL), or None without storage."""
        if not (self.active and self.crack_storage > 0.0):
            return None
        return self.crack_storage * self.weight(d, H_TC) / self.mu_r
