r"""Fibrin network: extended Arruda-Boyce 8-chain model with protein unfolding,
swelling stretch, compaction point and tension-compression asymmetry
(paper Section 3.1; MODEL-NOTES items 2-5, 12, 14).

All energies are per unit *reference mixture volume* (W = rho_0S^S psi, MPa) and are
damage-free; the fibrin fraction n^fib, the damage function f^fib and H_TCA are applied
by the composition in ``constitutive/__init__.py``.

Stretches (MODEL-NOTES item 4):
    lambda_md   = sqrt(I1/3)                 mechanical 8-chain stretch
    lambda_sw   = n_0S^(-1/3)  (default)     swelling stretch, or (n_0S/J)^(-1/3) ("current")
    Lambda_0    = lambda_sw lambda_md        rigid-monomer fibre stretch (switches H, H_TC, H_TCA)
    Lambda      = Lambda_0 / lambda_fm       entropic fibre stretch (equ:decomposition_stretch)
    Lambda_00   = lambda_sw0 / lambda_fm     undeformed-state fibre stretch (p_0, beta_0)

Equilibrium part (equ:free_energy_component_physical_chain_eq):
    W_eq0 = n_0S mu [chi(Lambda) - chi(Lambda_00)] - z ln J
            + lambda_cp[(ln^2 J + (J-1)^2)/4 + xi(J)]
    z     = (n_0S mu / 3) sqrt(n) beta_0 Lambda_00        (zero-stress term, item 2)
Non-equilibrium part (equ:free_energy_component_physical_chain_neq), Be = elastic left
Cauchy-Green tensor, I1e = tr Be, Je = sqrt(det Be), J_cp^e = n_0S / J_v:
    W_neq0 = n_0S mu_e [chi(Lambda_e) - chi(Lambda_00)] - z_e ln Je
             + lambda_cp^e [(ln^2 Je + (Je-1)^2)/4 + xi^e(Je)]
Monomer internal energy (equ:internal_energy_total, equ:internal_energy_a_monomer):
    W_fm0 = n_0S Ebar_fm (ln lambda_fm)^2 / 2,   Ebar_fm = N_t0 n E_fm.
"""

from __future__ import annotations

from dataclasses import dataclass

from .backend import NUMPY
from .compaction import fibrin_volumetric
from .langevin import chain_entropy_term


@dataclass(frozen=True)
class FibrinNetwork:
    n_0S: float
    mu: float  # MPa, equilibrium shear modulus mu^fib
    lambda_l: float  # MPa
    mu_e: float  # MPa, non-equilibrium shear modulus mu^{e,fib}
    lambda_l_e: float  # MPa
    n_monomer: int
    E_fm_bar: float  # MPa
    J_cp: float
    Lambda_cri: float
    R_TC: float
    hbar_TC: float
    swelling: str = "reference"

    @classmethod
    def from_parameters(cls, p) -> FibrinNetwork:
        return cls(
            n_0S=p.n_0S,
            mu=p.mu_fib,
            lambda_l=p.lambda_fib,
            mu_e=p.mu_e_fib,
            lambda_l_e=p.lambda_e_fib,
            n_monomer=p.n_monomer,
            E_fm_bar=p.E_fm_bar,
            J_cp=p.J_cp,
            Lambda_cri=p.Lambda_cri,
            R_TC=p.R_TC,
            hbar_TC=p.hbar_TC,
            swelling=p.swelling,
        )

    # ---- stretches -------------------------------------------------------------------
    @property
    def lambda_sw0(self) -> float:
        return self.n_0S ** (-1.0 / 3.0)

    @property
    def current_swelling(self) -> bool:
        return self.swelling == "current"

    def swelling_stretch_sq(self, J, m=NUMPY):
        """lambda_sw^2 (squared, so that switches compare squares and need no roots)."""
        if self.swelling == "current":
            return self.lambda_sw0**2 * J ** (2.0 / 3.0)
        return self.lambda_sw0**2

    def rigid_stretch_sq(self, I1, J, m=NUMPY):
        """(Lambda_0^fib)^2 = lambda_sw^2 I1/3: the fibre stretch with rigid monomers."""
        return self.swelling_stretch_sq(J, m) * I1 / 3.0

    # ---- switches (piecewise constants, held fixed when differentiating) -------------
    def H_TCA(self, Lam0_sq, m=NUMPY):
        """Tension-compression asymmetry: R_TC below the buckling switch Lambda_cri."""
        return m.where_lt(Lam0_sq, self.Lambda_cri**2, self.R_TC, 1.0)

    def H_TC(self, Lam0_sq, m=NUMPY):
        """Damage asymmetry: hbar_TC for compressed fibres (Lambda_0 < 1)."""
        return m.where_lt(Lam0_sq, 1.0, self.hbar_TC, 1.0)

    def H_unfold(self, Lam0_sq, m=NUMPY):
        """Heaviside H(Lambda_0 - 1): monomers unfold only in tension."""
        return m.where_lt(Lam0_sq, 1.0, 0.0, 1.0)

    # ---- energies --------------------------------------------------------------------
    def _reference_chain(self, lam_fm, m):
        """chi(Lambda_00) and the zero-stress coefficient z/(n_0S mu)."""
        Lam00 = self.lambda_sw0 / lam_fm
        chi00, beta0 = chain_entropy_term(Lam00, self.n_monomer, m)
        z_unit = (self.n_monomer**0.5) * beta0 * Lam00 / 3.0
        return chi00, z_unit

    def _zero_stress_log(self, J_branch, J, m):
        """ln J_branch, plus ln J with the current-swelling reading: lambda_sw ~ J^(1/3) then
        adds an isotropic stress z at F = I to every branch, which this term removes, so
        that F = I, Be = I is stress-free and no viscous flow starts at rest."""
        if self.current_swelling:
            return m.ln(J_branch) + m.ln(J)
        return m.ln(J_branch)

    def _entropic_stretch(self, I1, J, lam_fm, m):
        return m.sqrt(self.swelling_stretch_sq(J, m) * I1 / 3.0) / lam_fm

    def equilibrium_energy(self, I1, J, lam_fm, m=NUMPY):
        """W_eq0^fib(I1, J, lambda_fm), MPa per reference volume (damage-free, H_TCA = 1)."""
        chi, _ = chain_entropy_term(self._entropic_stretch(I1, J, lam_fm, m), self.n_monomer, m)
        chi00, z_unit = self._reference_chain(lam_fm, m)
        c = self.n_0S * self.mu
        return (
            c * (chi - chi00)
            - c * z_unit * self._zero_stress_log(J, J, m)
            + fibrin_volumetric(J, self.J_cp, self.lambda_l, m)
        )

    def nonequilibrium_energy(self, I1e, Je, J, lam_fm, J_cp_e, m=NUMPY):
        """W_neq0^fib(I1e, Je, lambda_fm; J_cp^e), MPa per reference volume.

        J enters only through the swelling stretch of the "current" reading.
        """
        chi, _ = chain_entropy_term(self._entropic_stretch(I1e, J, lam_fm, m), self.n_monomer, m)
        chi00, z_unit = self._reference_chain(lam_fm, m)
        c = self.n_0S * self.mu_e
        return (
            c * (chi - chi00)
            - c * z_unit * self._zero_stress_log(Je, J, m)
            + fibrin_volumetric(Je, J_cp_e, self.lambda_l_e, m)
        )

    def monomer_energy(self, lam_fm, m=NUMPY):
        """W_fm0 = n_0S Ebar_fm (ln lambda_fm)^2 / 2, MPa per reference volume."""
        ln_l = m.ln(lam_fm)
        return 0.5 * self.n_0S * self.E_fm_bar * ln_l * ln_l
