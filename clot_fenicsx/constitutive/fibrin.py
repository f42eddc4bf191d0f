r"""Fibrin network: extended Arruda-Boyce 8-chain model with protein unfolding,
swelling stretch, compaction point and tension-compression asymmetry
(paper Section 3.1; docs/model.md readings 2-5, 12, 14).

All energies are per unit *reference mixture volume* (W = rho_0S^S psi, MPa) and are
damage-free; the fibrin fraction n^fib, the damage function f^fib and H_TCA are applied
by the composition in ``constitutive/clot.py`` (``ClotModel``).

Stretches (docs/model.md reading 4):
    lambda_md   = sqrt(I1/3)                 mechanical 8-chain stretch
    lambda_sw   = n_0S^(-1/3)  (default)     swelling stretch, or (n_0S/J)^(-1/3) ("current")
    Lambda_0    = lambda_sw lambda_md        rigid-monomer fibre stretch r/r_0 (dry length r_0)
    Lambda      = Lambda_0 / lambda_fm       entropic fibre stretch (equ:decomposition_stretch)
    Lambda_00   = lambda_sw0 / lambda_fm     undeformed-state fibre stretch (p_0, beta_0)
The switches H, H_TC, H_TCA compare the *switch stretch* of ``switch_stretch`` with 1 and
Lambda_cri (docs/model.md, "Compression"): 'as_formed' (faithful) (lambda_sw/lambda_sw0)
lambda_md, measured from the stress-free as-formed state; 'dry' Lambda_0; 'principal' the
affine fibres along the principal stretches.

Equilibrium part (equ:free_energy_component_physical_chain_eq):
    W_eq0 = n_0S mu [chi(Lambda) - chi(Lambda_00)] - z ln J
            + lambda_cp[(ln^2 J + (J-1)^2)/4 + xi(J)]
    z     = (n_0S mu / 3) sqrt(n) beta_0 Lambda_00        (zero-stress term, item 2)
Non-equilibrium part (equ:free_energy_component_physical_chain_neq), Be = elastic left
Cauchy-Green tensor, I1e = tr Be, Je = sqrt(det Be), J_cp^e = n_0S / J_v:
    W_neq0 = n_0S mu_e [chi(Lambda_e) - chi(Lambda_00)] - z_e ln Je
             + lambda_cp^e [(ln^2 Je + (Je-1)^2)/4 + xi^e(Je)]
(with swelling = "current", Lambda_00 and z_e at the current lambda_sw(J): Be = I is then
stress-free at every J, see ``nonequilibrium_energy``).
Monomer internal energy (equ:internal_energy_total, equ:internal_energy_a_monomer):
    W_fm0 = n_0S Ebar_fm (ln lambda_fm)^2 / 2,   Ebar_fm = N_t0 n E_fm.
"""

from __future__ import annotations

from dataclasses import dataclass

from .backend import NUMPY
from .compaction import fibrin_volumetric
from .langevin import chain_entropy_extended, chain_entropy_term

#: Chain stretch ratio above which the softening control (f_res > 0) extends the chain
#: entropy by its Taylor polynomial instead of letting it lock (docs/fracture.md). Intact
#: material stays far below it (x ~ 0.1-0.3 at the force maxima of the demos).
CHAIN_EXTENSION = 0.9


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
    phi: float  # MPa s, viscosity of the viscous flow of Be (phi^fib)
    H_fm: float  # MPa s, viscosity of the monomer-stretch evolution
    swelling: str = "reference"
    switch_stretch: str = "dry"
    #: chain stretch ratio x = Lambda/sqrt(n) above which the chain entropy of the deformed
    #: state is extended by its Taylor polynomial (no locking); None: the paper's chain. Set
    #: with the softening control (f_res > 0, docs/fracture.md)
    x_ext: float | None = None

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
            phi=p.phi_fib,
            H_fm=p.H_fm,
            swelling=p.swelling,
            switch_stretch=p.switch_stretch,
            x_ext=CHAIN_EXTENSION if p.f_res > 0 else None,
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
    def _swelling_ratio_sq(self, J, m=NUMPY):
        """(lambda_sw/lambda_sw0)^2: the swelling since the as-formed state (1 by default)."""
        if self.current_swelling:
            return J ** (2.0 / 3.0)
        return 1.0

    def switch_stretch_sq(self, I1, J, m=NUMPY):
        """(Lambda_0)^2 compared by the switches in the 8-chain readings of ``switch_stretch``:
        'as_formed': (lambda_sw/lambda_sw0)^2 I1/3, the rigid-monomer fibre stretch measured
        from the stress-free as-formed state (F = I gives 1); 'dry': lambda_sw^2 I1/3 = (r/r_0)^2
        measured from the dry length r_0 (F = I gives lambda_sw0^2 = n_0S^(-2/3) > 1)."""
        if self.switch_stretch == "dry":
            return self.rigid_stretch_sq(I1, J, m)
        if self.switch_stretch == "as_formed":
            return self._swelling_ratio_sq(J, m) * I1 / 3.0
        raise ValueError(
            f"switch_stretch = {self.switch_stretch!r} has no single 8-chain stretch; allowed "
            f"here: 'as_formed', 'dry' (use switches() for 'principal')")

    def H_TCA(self, Lam0_sq, m=NUMPY):
        """Tension-compression asymmetry: R_TC below the buckling switch Lambda_cri."""
        return m.where_lt(Lam0_sq, self.Lambda_cri**2, self.R_TC, 1.0)

    def H_TC(self, Lam0_sq, m=NUMPY):
        """Damage asymmetry: hbar_TC for compressed fibres (Lambda_0 < 1)."""
        return m.where_lt(Lam0_sq, 1.0, self.hbar_TC, 1.0)

    def H_unfold(self, Lam0_sq, m=NUMPY):
        """Heaviside H(Lambda_0 - 1): monomers unfold only in tension."""
        return m.where_lt(Lam0_sq, 1.0, 0.0, 1.0)

    @staticmethod
    def _all_eigenvalues_nonnegative_margin(a, B1, B2, B3, m, sign=1.0):
        """min(e1, e2, e3) of sign (a I - B), B symmetric with invariants B1, B2, B3: all
        eigenvalues of sign (a I - B) are >= 0 iff e1, e2, e3 >= 0 (Descartes' rule for the
        characteristic polynomial x^3 - e1 x^2 + e2 x - e3 with real roots)."""
        e1 = sign * (3.0 * a - B1)
        e2 = 3.0 * a * a - 2.0 * a * B1 + B2
        e3 = sign * (a * a * a - a * a * B1 + a * B2 - B3)
        return m.min(m.min(e1, e2), e3)

    #: tolerance of the principal-stretch tests (round-off of the invariants, e.g. the exactly
    #: unstretched out-of-plane direction of plane strain)
    PRINCIPAL_TOLERANCE = 1e-12

    def principal_switches(self, I1, I2, J, m=NUMPY):
        """(H_TCA, H_TC, H) of the 'principal' reading from the invariants of C (I1 = tr C,
        I2 = (I1^2 - tr C^2)/2, J^2 = det C) and the swelling ratio: the affine fibre along a
        principal direction has the rigid-monomer stretch lambda_i lambda_sw/lambda_sw0. The
        network is compressed when no principal stretch exceeds 1 (no fibre is extended):
        H = 0, H_TC = hbar_TC; compressed fibres buckle (H_TCA = R_TC) when the smallest
        principal stretch is below Lambda_cri; otherwise all switches are 1."""
        s2 = self._swelling_ratio_sq(J, m)
        B1, B2, B3 = s2 * I1, s2 * s2 * I2, s2 * s2 * s2 * J * J
        tol = -self.PRINCIPAL_TOLERANCE
        # compressed: all eigenvalues of B <= 1, i.e. I - B positive semi-definite
        comp = self._all_eigenvalues_nonnegative_margin(1.0, B1, B2, B3, m, 1.0)
        # not buckled: all eigenvalues of B >= Lambda_cri^2, i.e. B - Lambda_cri^2 I PSD
        c2 = self.Lambda_cri**2
        unbuckled = self._all_eigenvalues_nonnegative_margin(c2, B1, B2, B3, m, -1.0)
        H_TCA = m.where_lt(comp, tol, 1.0, m.where_lt(unbuckled, tol, self.R_TC, 1.0))
        H_TC = m.where_lt(comp, tol, 1.0, self.hbar_TC)
        H = m.where_lt(comp, tol, 1.0, 0.0)
        return H_TCA, H_TC, H

    def switches(self, I1, J, I2=None, m=NUMPY):
        """(H_TCA, H_TC, H) at the invariants I1 = tr C, J = det F (and I2 of C, needed by
        the 'principal' reading), by the ``switch_stretch`` reading (docs/model.md,
        "Compression")."""
        if self.switch_stretch == "principal":
            if I2 is None:
                raise ValueError("switch_stretch = 'principal' needs the invariant I2 of C")
            return self.principal_switches(I1, I2, J, m)
        Lam0_sq = self.switch_stretch_sq(I1, J, m)
        return self.H_TCA(Lam0_sq, m), self.H_TC(Lam0_sq, m), self.H_unfold(Lam0_sq, m)

    # ---- energies --------------------------------------------------------------------
    def _reference_chain(self, lam_fm, m):
        """chi(Lambda_00) and the zero-stress coefficient z/(n_0S mu)."""
        Lam00 = self.lambda_sw0 / lam_fm
        chi00, beta0 = chain_entropy_term(Lam00, self.n_monomer, m)
        z_unit = (self.n_monomer**0.5) * beta0 * Lam00 / 3.0
        return chi00, z_unit

    def _zero_stress_log(self, J_branch, J, m):
        """ln J_branch, plus ln J with the current-swelling reading (equilibrium branch):
        lambda_sw ~ J^(1/3) then adds an isotropic stress z at F = I, which this term
        removes, so that F = I is stress-free. (The non-equilibrium branch of that reading
        uses its own reference chain instead, see ``nonequilibrium_energy``.)"""
        if self.current_swelling:
            return m.ln(J_branch) + m.ln(J)
        return m.ln(J_branch)

    def _entropic_stretch(self, I1, J, lam_fm, m):
        return m.sqrt(self.swelling_stretch_sq(J, m) * I1 / 3.0) / lam_fm

    def equilibrium_energy(self, I1, J, lam_fm, m=NUMPY):
        """W_eq0^fib(I1, J, lambda_fm), MPa per reference volume (damage-free, H_TCA = 1)."""
        chi = chain_entropy_extended(self._entropic_stretch(I1, J, lam_fm, m), self.n_monomer,
                                     self.x_ext, m)
        chi00, z_unit = self._reference_chain(lam_fm, m)
        c = self.n_0S * self.mu
        return (
            c * (chi - chi00)
            - c * z_unit * self._zero_stress_log(J, J, m)
            + fibrin_volumetric(J, self.J_cp, self.lambda_l, m)
        )

    def _swollen_reference_chain(self, J, lam_fm, m):
        """chi and z/(n_0S mu) of the undeformed-state stretch Lambda_0 = lambda_sw/lambda_fm at
        the *current* swelling stretch lambda_sw(J) (the non-equilibrium branch of the
        'current' reading, see ``nonequilibrium_energy``)."""
        Lam_sw = self.lambda_sw0 * J ** (1.0 / 3.0) / lam_fm
        chi_sw, beta_sw = chain_entropy_term(Lam_sw, self.n_monomer, m)
        return chi_sw, (self.n_monomer**0.5) * beta_sw * Lam_sw / 3.0

    def nonequilibrium_energy(self, I1e, Je, J, lam_fm, J_cp_e, m=NUMPY):
        """W_neq0^fib(I1e, Je, lambda_fm; J_cp^e), MPa per reference volume.

        J enters only through the swelling stretch of the "current" reading. There the
        reference chain chi(Lambda_0) and the zero-stress coefficient z_e are those of the
        undeformed-state stretch Lambda_0 = lambda_sw(J)/lambda_fm at the *current* swelling
        (the paper's definition of Lambda_0 after equ:PDF_equilibrium, with lambda_sw of
        equ:swelling_stretch), so that Be = I is stress-free at every J: the intermediate
        configuration is the natural state of the Maxwell branch, and viscous flow relaxes
        the overstress only. With the reference chain fixed at lambda_sw0 instead, Be = I
        carries the isotropic stress (n_0S mu_e sqrt(n)/3)(beta Lambda - beta_0 Lambda_00) for
        J != 1, which the flow relaxes by a volumetric viscous strain: in sustained
        compression J_v falls below J and then below n_0S, J_cp^e = n_0S/J_v > 1 and xi^e
        is undefined (docs/model.md, "Compression").
        """
        chi = chain_entropy_extended(self._entropic_stretch(I1e, J, lam_fm, m), self.n_monomer,
                                     self.x_ext, m)
        if self.current_swelling:
            chi0, z_unit = self._swollen_reference_chain(J, lam_fm, m)
            log_term = m.ln(Je)
        else:
            chi0, z_unit = self._reference_chain(lam_fm, m)
            log_term = self._zero_stress_log(Je, J, m)
        c = self.n_0S * self.mu_e
        return (
            c * (chi - chi0)
            - c * z_unit * log_term
            + fibrin_volumetric(Je, J_cp_e, self.lambda_l_e, m)
        )

    def monomer_energy(self, lam_fm, m=NUMPY):
        """W_fm0 = n_0S Ebar_fm (ln lambda_fm)^2 / 2, MPa per reference volume."""
        ln_l = m.ln(lam_fm)
        return 0.5 * self.n_0S * self.E_fm_bar * ln_l * ln_l
