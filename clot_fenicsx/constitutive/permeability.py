r"""Fluid-fraction dependent permeability (paper equ:permeability, extended Davies).

    k = D_eqv^2 / (64 (1 - n_F)^1.5 [1 + 56 (1 - n_F)^3] eta_F)
    D_eqv = 2 { 1/([n^fib (1-n_F)]^(-1/3) D_fib) + 1/([n^m (1-n_F)]^(-1/3) D_m) }^(-1)

with 1 - n_F = n^S = n_0S / J.  With ``permeability_cap`` J_k > 0 (not in the paper;
docs/parameters.md) k is taken at J/(1 + (J/J_k)^4)^(1/4), a smoothed min(J, J_k): a crack
opened to J >> J_k keeps k ~ k(J_k).  Units: D in mm, eta_F in MPa s (docs/model.md reading 11),
k in mm^2/(MPa s) (= mm^4/(N s)), the Darcy flux being w_F = -k grad p.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Permeability:
    n_0S: float
    n_fib: float
    D_fib: float  # mm
    D_m: float  # mm
    eta_F: float  # MPa s
    J_cap: float = 0.0  # - (0: off)

    @classmethod
    def from_parameters(cls, p) -> Permeability:
        return cls(n_0S=p.n_0S, n_fib=p.n_fib, D_fib=p.D_fib, D_m=p.D_m, eta_F=p.eta_F,
                   J_cap=p.permeability_cap)

    def from_solid_fraction(self, n_S):
        """k(n^S) in mm^2/(MPa s); works on floats, numpy arrays and UFL expressions."""
        n_m = 1.0 - self.n_fib
        inv_fib = (self.n_fib * n_S) ** (1.0 / 3.0) / self.D_fib
        inv_m = (n_m * n_S) ** (1.0 / 3.0) / self.D_m
        D_eqv = 2.0 / (inv_fib + inv_m)
        return D_eqv * D_eqv / (64.0 * n_S * n_S**0.5 * (1.0 + 56.0 * n_S**3) * self.eta_F)

    def __call__(self, J):
        """k as a function of the volume ratio J (n^S = n_0S / J), capped above J_cap."""
        if self.J_cap > 0.0:
            J = J / (1.0 + (J / self.J_cap) ** 4) ** 0.25
        return self.from_solid_fraction(self.n_0S / J)

    @property
    def reference(self) -> float:
        """k at the reference state n_F = 1 - n_0S."""
        return float(self.from_solid_fraction(self.n_0S))
