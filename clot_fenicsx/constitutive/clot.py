r"""The clot's solid free energy, composed from one module per energy term, and every
derived quantity by automatic differentiation (``ufl.variable``/``ufl.diff``).

Total effective energy per unit reference mixture volume (W = rho_0S^S psi^S):

    W = n^fib f^fib H_TCA (W_eq0^fib + W_neq0^fib + W_fm0) + n^m f^m W_eq0^m

``degrade_compaction`` (default true, the paper) degrades the whole energy with f. If false,
the compression branches (J < 1) of the compaction terms lambda_cp xi(J) (fibrin, cells) and
lambda_cp^e xi^e(Je) (fibrin, non-equilibrium) are kept intact,
W^i = n^i [f^i W_0^i + (1 - f^i) X^i] with X^i = lambda_cp xi(J) for J < 1 and 0 otherwise
(C1 at J = 1; swelling meets the paper's degraded model): broken fibres and
cells do not make the solid constituents compressible, so the compaction point J_cp stays
a barrier in damaged material (with f -> 0 the paper's barrier vanishes, and a Newton iterate
crosses it: the stress of xi is finite again below J_cp, only the energy is NaN). X does
not drive damage (Y^i lacks its contribution), and intact points (f = 1) are unchanged.

With ``f_res`` > 0, damaged points hand their energy over to a residual solid
(``residual_energy``): a neo-Hookean solid with the moduli ``residual_moduli`` (its
tangent never vanishes, so an opened crack keeps the Jacobian regular), plus the intact
equilibrium compaction barriers,

    W = (1 - s) W_paper + s W_res,   s = ``breaking_weight``(d) in [0, 1],

s = 0 while f^fib >= 2 f_res, 1 once f^fib <= f_res/2 (*broken*), C1 in between, so that the
stress is a smooth function of d (hence of the Newton unknowns, d being implicit in Ybar);
(mu_r, lambda_r) = f_res (n^fib n_0S mu^fib + n^m mu^m, n^fib lambda_l^fib + n^m lambda_l^m):
f_res times the linear combination of the constituents' equilibrium constants, a definition
of this softening control (of the order of, but not equal to, the small-strain moduli
``initial_moduli`` of the intact solid, 0.38 and 0.56 of them for the "middle" preset).
At points broken in the *committed* state
(``MaterialState.d_switch``, fixed during a Newton solve) the fibrin and cell energies are
evaluated at the undeformed invariants (I1 = I1e = 3, J = Je = 1) and multiplied by 0, so
that the 8-chain locking singularity of a fully opened crack is never evaluated
(docs/fracture.md).

The nonlocal energy (equ:free_energy_nonlocal) is proportional to h = 1e-10 and its stress
contribution (equ:nonlocal_stress_specific) is dropped (docs/model.md reading 15); the Ybar
equation it generates is assembled in ``forms.py`` from ``regularization`` below.

The stress is assembled by the chain rule from the derivatives of W with respect to its
scalar invariants, each obtained by ``ufl.diff``:

    P_E = 2 W_I1 F + (J W_J + Je W_Je) F^{-T} + 2 W_I1e F Cv^{-1}

(I1 = tr C, J = det F, I1e = tr Be, Je = sqrt(det Be), Be = F Cv^{-1} F^T); a test checks
it against ``ufl.diff(W, F)`` and against the paper's printed stress formulas.

State at a material point (``MaterialState``): F (3x3), the viscous internal variable
Cv^{-1} (so that Be = F Cv^{-1} F^T: holding Cv^{-1} fixed while F changes is exactly the
elastic predictor with the relative deformation gradient), lambda_fm, d, and J_cp^e.
"""

from __future__ import annotations

import math

import ufl

from .backend import ufl_backend
from .cells import BloodCells
from .compaction import compaction_barrier, compaction_lame, compaction_xi
from .crack_fluid import CrackFluid
from .damage import Damage
from .fibrin import FibrinNetwork
from .permeability import Permeability
from .protocol import InternalVariable, MaterialState

#: the cap of the nonlocal source in multiples of the breaking excess Y_b - 1
#: (``ClotModel.saturated_driving_force``)
SATURATION_FACTOR = 2.0

__all__ = ["ClotModel"]


class ClotModel:
    """Poro-visco-hyperelastic gradient-enhanced damage model of a whole blood clot."""

    internal_variables = (
        InternalVariable("Cv_inv", (3, 3), "identity", "inverse viscous right Cauchy-Green tensor"),
        InternalVariable("lam_fm", (), "one", "fibrin monomer stretch lambda_fm (-)"),
        InternalVariable("d", (), "zero", "damage d (-)"),
    )

    def __init__(self, params):
        self.params = params
        self.fibrin = FibrinNetwork.from_parameters(params)
        self.cells = BloodCells.from_parameters(params)
        self.damage = Damage.from_parameters(params)
        self.permeability = Permeability.from_parameters(params)
        self.n_0S = params.n_0S
        self.n_fib = params.n_fib
        self.n_m = 1.0 - params.n_fib
        self.rho_SR, self.rho_FR = params.rho_SR, params.rho_FR
        # residual solid of broken points (f_res > 0): see ``residual_moduli``
        self.f_res = self.damage.f_res
        self.mu_res, self.lambda_res = self.residual_moduli()
        self.crack_fluid = CrackFluid.from_parameters(params, self.damage, self.mu_res)
        # compaction barriers degraded by damage (the paper) or kept intact
        self.degrade_compaction = bool(params.degrade_compaction)
        self._initial_moduli = None  # see initial_moduli

    def material_state(self, F, Ybar, current: dict, committed: dict, *, dt,
                       implicit_damage: bool = True, F_switch=None) -> MaterialState:
        """The state used in the finite-element forms of a time step: Cv^{-1} and lambda_fm
        at their current iterate (held fixed during a nonlinear solve), J_cp^e lagged, and
        d either as a function of the unknown Ybar (``implicit_damage``: damage is part of
        the Newton solve) or at its current iterate (updated by the return map between
        solves, like Cv^{-1} and lambda_fm). ``dt`` (time step, e.g. a ``fem.Constant``)
        is used by the viscous damage (``tau_d`` > 0); the return map gets
        the same ``dt`` from ``make_return_map``. The broken-point switch uses the committed
        damage and the compression switches ``F_switch`` (the forms: the committed F_n; None:
        F), so that they do not change during a solve."""
        if implicit_damage:
            d = self.damage_from_driving_force(Ybar, committed["d"], dt=dt)
        else:
            d = current["d"]
        return MaterialState(F, current["Cv_inv"], current["lam_fm"], d,
                             self.elastic_compaction_point(committed["Cv_inv"]),
                             d_switch=committed["d"], F_switch=F_switch)

    def elastic_compaction_point(self, Cv_inv):
        """J_cp^e = n_0S / J_v = n_0S sqrt(det Cv^{-1}) of the viscous state ``Cv_inv`` (the
        committed one: lagged over the step)."""
        return self.n_0S * ufl.sqrt(ufl.det(Cv_inv))

    # ------------------------------------------------------------------ invariants
    @staticmethod
    def invariants(s: MaterialState):
        F = s.F
        J = ufl.det(F)
        I1 = ufl.tr(F.T * F)
        Be = F * s.Cv_inv * F.T
        I1e = ufl.tr(Be)
        Je = J * ufl.sqrt(ufl.det(s.Cv_inv))
        return I1, J, I1e, Je, Be

    # ------------------------------------------------------------------ energy
    def switches(self, I1, J, F=None):
        """(H_TCA, H_TC, H) in UFL by the ``switch_stretch`` reading (``FibrinNetwork.switches``);
        the 'principal' reading needs the deformation gradient ``F`` (for I2 of C)."""
        I2 = None
        if self.fibrin.switch_stretch == "principal":
            if F is None:
                raise ValueError("switch_stretch = 'principal': ClotModel.switches needs F")
            C = F.T * F
            I2 = 0.5 * (I1 * I1 - ufl.inner(C, C))
        return self.fibrin.switches(I1, J, I2, ufl_backend())

    def switches_of(self, s: MaterialState):
        """(H_TCA, H_TC, H) of the material point ``s``: at ``s.F_switch`` if it is set (the
        committed deformation in the finite-element forms), else at ``s.F``."""
        F = s.F if s.F_switch is None else s.F_switch
        return self.switches(ufl.tr(F.T * F), ufl.det(F), F)

    # ---- compaction barriers (degrade_compaction = False keeps them intact) -------------
    @staticmethod
    def _xi_c(J, J_cp, driving=False):
        """The compaction barrier kept intact in damaged material: ``compaction_barrier``, xi
        minus its Taylor polynomial at J_on = (1 + J_cp)/2 for J < J_on, else 0 (C2 at J_on,
        infinite at J_cp). Swelling and mild compression meet the damaged model.

        ``driving``: the barrier as the damage driving force sees it, the whole compression
        branch of xi (xi for J < 1, C1 at J = 1), so that compaction never drives damage: the
        driving force needs only C1, the stress (whose tangent is the second derivative) the
        C2 barrier (docs/fracture.md)."""
        if driving:
            return ufl.conditional(ufl.lt(J, 1.0), compaction_xi(J, J_cp, ufl_backend()), 0.0)
        return compaction_barrier(J, J_cp, ufl_backend())

    def _barrier_eq(self, J, H_TCA):
        """n^fib H_TCA lambda_cp xi(J) + n^m lambda_cp^m xi(J): the compaction terms of the
        equilibrium energies (equ:XI_lambda_cp, equ:XI_lambda_cp_cell)."""
        fb, c = self.fibrin, self.cells
        return (self.n_fib * H_TCA * compaction_lame(fb.lambda_l, fb.J_cp) * self._xi_c(J, fb.J_cp)
                + self.n_m * compaction_lame(c.lambda_l, c.J_cp) * self._xi_c(J, c.J_cp))

    def _barrier_neq(self, Je, J_cp_e, H_TCA, driving=False):
        """n^fib H_TCA lambda_cp^e xi^e(Je): the compaction term of W_neq (equ:XI_lambda_cp_neq)."""
        fb = self.fibrin
        return (self.n_fib * H_TCA * compaction_lame(fb.lambda_l_e, J_cp_e)
                * self._xi_c(Je, J_cp_e, driving))

    # ---- broken points (f_res > 0): the constituents' energies at safe (undeformed)
    # invariants, times 0; see the module docstring
    def _intact(self, d_switch, H_TC, value, undeformed):
        """``value`` at intact points, ``undeformed`` at points broken in the committed state
        (``d_switch``: breaking weight 1; no-op if f_res = 0)."""
        if not self.damage.has_residual:
            return value
        return self.damage.where_broken(d_switch, H_TC, undeformed, value, ufl_backend())

    def fibrin_energy(self, I1, J, I1e, Je, lam_fm, d, J_cp_e, H_TCA, H_TC, d_switch=None,
                      driving=False):
        """n^fib H_TCA [f^fib (W_eq0 + W_neq0 + W_fm0) + (1 - f^fib) X] with X the compaction
        barriers if ``degrade_compaction`` is false (X = 0: the paper); 0 at broken points.
        ``driving``: X as the damage driving force sees it (``_xi_c``)."""
        m = ufl_backend()
        fb = self.fibrin
        ds = d if d_switch is None else d_switch
        I1, J, I1e, Je = (self._intact(ds, H_TC, v, v0)
                          for v, v0 in ((I1, 3.0), (J, 1.0), (I1e, 3.0), (Je, 1.0)))
        W0 = (
            fb.equilibrium_energy(I1, J, lam_fm, m)
            + fb.nonequilibrium_energy(I1e, Je, J, lam_fm, J_cp_e, m)
            + fb.monomer_energy(lam_fm, m)
        )
        f = self.damage.f_fib(d, H_TC)
        W = self.n_fib * f * H_TCA * W0
        if not self.degrade_compaction:
            X = (self.n_fib * H_TCA * compaction_lame(fb.lambda_l, fb.J_cp)
                 * self._xi_c(J, fb.J_cp, driving)
                 + self._barrier_neq(Je, J_cp_e, H_TCA, driving))
            W = W + (1.0 - f) * X
        return self._intact(ds, H_TC, W, 0.0)

    def nonequilibrium_energy(self, I1e, Je, J, lam_fm, d, J_cp_e, H_TCA, H_TC, d_switch=None):
        """The part of W that depends on Be: n^fib H_TCA [f^fib W_neq0 + (1 - f^fib) X^e]
        (X^e = 0 if ``degrade_compaction``); 0 at broken points."""
        m = ufl_backend()
        ds = d if d_switch is None else d_switch
        I1e, Je, J = (self._intact(ds, H_TC, v, v0)
                      for v, v0 in ((I1e, 3.0), (Je, 1.0), (J, 1.0)))
        f = self.damage.f_fib(d, H_TC)
        W = self.n_fib * f * H_TCA * self.fibrin.nonequilibrium_energy(I1e, Je, J, lam_fm,
                                                                       J_cp_e, m)
        if not self.degrade_compaction:
            W = W + (1.0 - f) * self._barrier_neq(Je, J_cp_e, H_TCA)
        return (1.0 - self.breaking_weight(d, H_TC)) * self._intact(ds, H_TC, W, 0.0)

    def cell_energy(self, I1, J, d, H_TC=1.0, d_switch=None, driving=False):
        """n^m [f^m W_eq0^m + (1 - f^m) X^m] (X^m = 0 if ``degrade_compaction``); 0 at broken
        points (``H_TC`` only decides whether a point is broken)."""
        m = ufl_backend()
        c = self.cells
        ds = d if d_switch is None else d_switch
        I1, J = (self._intact(ds, H_TC, v, v0) for v, v0 in ((I1, 3.0), (J, 1.0)))
        f = self.damage.f_m(d)
        W = self.n_m * f * c.equilibrium_energy(I1, J, m)
        if not self.degrade_compaction:
            lam_cp = compaction_lame(c.lambda_l, c.J_cp)
            W = W + (1.0 - f) * self.n_m * lam_cp * self._xi_c(J, c.J_cp, driving)
        return self._intact(ds, H_TC, W, 0.0)

    def residual_energy(self, I1, J, H_TCA):
        """W of broken points: a soft compressible solid with the moduli (mu_r, lambda_r) of
        ``residual_moduli`` (f_res times the constituents' linear equilibrium moduli),

            W_res = mu_r (I1 - 3 - 2 ln J) / 2 + U_r(J) + X(J),

        U_r = lambda_r ln^2 J / 2, or lambda_r (J - 1 - ln J) with ``residual_convex`` (convex
        in J: the solid stays elliptic at every stretch; the ln^2 form loses ellipticity once
        a broken cell opens beyond J ~ 5.5, docs/fracture.md). A neo-Hookean solid: an opened
        crack bridges the stress mu_r (lambda - 1/lambda) (a saturating stress, tried first,
        made the coupled Jacobian near-singular). X(J): the intact equilibrium compaction
        barriers (the solid constituents stay incompressible where the network broke).
        Stress-free at F = I with shear modulus mu_r."""
        lnJ = ufl.ln(J)
        U = (self.lambda_res * (J - 1.0 - lnJ) if self.params.residual_convex
             else 0.5 * self.lambda_res * lnJ * lnJ)
        return 0.5 * self.mu_res * (I1 - 3.0 - 2.0 * lnJ) + U + self._barrier_eq(J, H_TCA)

    @property
    def saturated_driving_force(self):
        """Y_sat = 1 + SATURATION_FACTOR (Y_b - 1), the cap of the nonlocal source, with
        Y_b = 1 + ln(k/f_res)/b_S the driving force at which a point is broken (f = f_res/k,
        k = ``Damage.BREAKING_SPAN``); None if f_res = 0. Twice the breaking excess: in a
        crack band one element wide Ybar (P1, its length shrunk by t_min) is about 0.6 of
        the local Y, so a cap just above Y_b (the earlier 1 + ln(10/f_res)/b_S, 1.25 times
        the excess) left Ybar below Y_b there and the band stretched without breaking
        (docs/fracture.md, "The cap of the nonlocal source")."""
        if not self.damage.has_residual:
            return None
        excess = math.log(self.damage.BREAKING_SPAN / self.f_res) / self.damage.b_S
        return 1.0 + SATURATION_FACTOR * excess

    def breaking_weight(self, d, H_TC):
        """Weight s(d) in [0, 1] of the residual solid (UFL; 0 if f_res = 0): 0 while
        f^fib >= 2 f_res, 1 once f^fib <= f_res/2, C1 in between (``Damage.breaking_weight``,
        docs/fracture.md)."""
        if not self.damage.has_residual:
            return 0.0
        return self.damage.breaking_weight(d, H_TC, ufl_backend())

    def breaking_weight_of(self, s: MaterialState):
        """``breaking_weight`` at the material point ``s`` (UFL; 0.0 without f_res)."""
        if not self.damage.has_residual:
            return 0.0
        _, H_TC, _ = self.switches_of(s)
        return self.breaking_weight(s.d, H_TC)

    def energy(self, s: MaterialState, I1=None, J=None, I1e=None, Je=None, d=None, lam_fm=None):
        """Total effective energy W (MPa per reference volume); invariants may be given
        as ``ufl.variable`` objects to differentiate with respect to them."""
        I1_, J_, I1e_, Je_, _ = self.invariants(s)
        I1 = I1_ if I1 is None else I1
        J = J_ if J is None else J
        I1e = I1e_ if I1e is None else I1e
        Je = Je_ if Je is None else Je
        d = s.d if d is None else d
        lam_fm = s.lam_fm if lam_fm is None else lam_fm
        H_TCA, H_TC, _ = self.switches_of(s)
        ds = s.d if s.d_switch is None else s.d_switch
        W = self.fibrin_energy(I1, J, I1e, Je, lam_fm, d, s.J_cp_e, H_TCA, H_TC, ds) + (
            self.cell_energy(I1, J, d, H_TC, ds)
        )
        if self.damage.has_residual:
            w = self.breaking_weight(d, H_TC)
            W = (1.0 - w) * W + w * self.residual_energy(I1, J, H_TCA)
        return W

    # ------------------------------------------------------------------ stresses
    def effective_first_piola(self, s: MaterialState):
        """P_E = dW/dF (3x3) by the chain rule over ufl.diff of the scalar invariants."""
        I1, J, I1e, Je, _ = self.invariants(s)
        I1v, Jv, I1ev, Jev = (ufl.variable(x) for x in (I1, J, I1e, Je))
        W = self.energy(s, I1=I1v, J=Jv, I1e=I1ev, Je=Jev)
        F = s.F
        FinvT = ufl.inv(F).T
        return (
            2.0 * ufl.diff(W, I1v) * F
            + (J * ufl.diff(W, Jv) + Je * ufl.diff(W, Jev)) * FinvT
            + 2.0 * ufl.diff(W, I1ev) * F * s.Cv_inv
        )

    def effective_cauchy(self, s: MaterialState):
        """T_E = J^{-1} P_E F^T (MPa)."""
        J = ufl.det(s.F)
        return self.effective_first_piola(s) * s.F.T / J

    def kirchhoff_neq(self, s: MaterialState):
        """Non-equilibrium Kirchhoff stress tau = 2 Be dW/dBe = 2 W_I1e Be + Je W_Je I."""
        I1, J, I1e, Je, Be = self.invariants(s)
        I1ev, Jev = ufl.variable(I1e), ufl.variable(Je)
        H_TCA, H_TC, _ = self.switches_of(s)
        W = self.nonequilibrium_energy(I1ev, Jev, J, s.lam_fm, s.d, s.J_cp_e, H_TCA, H_TC,
                                       s.d_switch)
        return 2.0 * ufl.diff(W, I1ev) * Be + Je * ufl.diff(W, Jev) * ufl.Identity(3)

    # ------------------------------------------------------------------ driving forces
    def driving_forces(self, s: MaterialState):
        """(Y^fib, Y^m, Y_eqv): Y^i = -rho^S dpsi^i/dd = -(1/J) dW^i/dd (MPa); Y_eqv (-).
        All 0 at broken points (the residual solid does not depend on d)."""
        I1, J, I1e, Je, _ = self.invariants(s)
        dv = ufl.variable(s.d)
        H_TCA, H_TC, _ = self.switches_of(s)
        ds = s.d if s.d_switch is None else s.d_switch
        W_fib = self.fibrin_energy(I1, J, I1e, Je, s.lam_fm, dv, s.J_cp_e, H_TCA, H_TC, ds,
                                   driving=True)
        W_m = self.cell_energy(I1, J, dv, H_TC, ds, driving=True)
        Y_fib = -ufl.diff(W_fib, dv) / J
        Y_m = -ufl.diff(W_m, dv) / J
        return Y_fib, Y_m, self.damage.equivalent_driving_force(Y_fib, Y_m)

    def damage_energy_release(self, s: MaterialState):
        """Y^fib + Y^m (MPa)."""
        Y_fib, Y_m, _ = self.driving_forces(s)
        return Y_fib + Y_m

    def local_driving_force(self, s: MaterialState):
        return self.driving_forces(s)[2]

    def monomer_driving_force(self, s: MaterialState, lam_variable=None):
        """dW/dlambda_fm (MPa); the monomer stretch evolves with -dW/dlambda_fm."""
        lv = ufl.variable(s.lam_fm) if lam_variable is None else lam_variable
        return ufl.diff(self.energy(s, lam_fm=lv), lv), lv

    # ------------------------------------------------------------------ damage, nonlocal
    def damage_from_driving_force(self, Ybar, d_n, *, dt):
        """d(Ybar, d_n) in UFL; ``dt`` is the time step of the viscous damage
        (tau_d > 0; unused by the rate-independent law)."""
        return self.damage.damage_from_driving_force(Ybar, d_n, ufl_backend(), dt=dt)

    def regularization(self, d):
        """c_d/beta_d (mm^2) of the Ybar equation."""
        return self.damage.regularization(d, ufl_backend())

    # ------------------------------------------------------------------ fluid
    def permeability_of(self, J):
        return self.permeability(J)

    def solid_fraction(self, J):
        """n^S = n_0S / J."""
        return self.n_0S / J

    def mixture_density(self, J):
        """n^S rho^SR + (1 - n^S) rho^FR (t/mm^3, per unit current volume)."""
        n_S = self.solid_fraction(J)
        return n_S * self.rho_SR + (1.0 - n_S) * self.rho_FR

    # ------------------------------------------------------------------ the contract
    def nonlocal_source(self, s: MaterialState, guard):
        """Y of the Ybar equation: Y_eqv, capped with the softening control (f_res > 0)
        and guarded against iterates beyond the compaction point.

        Cap (f_res > 0): the local driving force is capped at Y_sat, beyond which d is
        saturated (f = (f_res/2)^2), and breaking points hand it over to Y_sat with the
        breaking weight w of their energy (w = 1: broken, residual solid, no Y of their own);
        without the cap Y of a stretched crack band grows towards the 8-chain locking
        (Y ~ 1e3-1e4) and dominates the residual without changing any d. The cap is C1: Y
        below Y_sat - delta, Y_sat above Y_sat + delta, a parabola between (a hard cap is a
        kink of the residual wherever Y crosses Y_sat); it is written with conditionals that
        keep a NaN Y where w < 1 (Y is NaN beyond the compaction point or the locking
        stretch, and that NaN is what makes the line search back out; min_value would
        return Y_sat).

        Guard: ``guard`` * sqrt(J - J_cp) (``guard`` a UFL zero UFL does not fold) is 0 for
        J > J_cp and NaN below, so an iterate beyond the compaction point gives a NaN
        residual and the line search backs out (the stress of the compaction term xi is
        finite again below J_cp; only the energy, hence Y, is NaN there, and broken points
        have no Y)."""
        Y = self.local_driving_force(s)
        Y_sat = self.saturated_driving_force
        if Y_sat is not None:
            delta = 0.05
            smooth = Y - (Y - Y_sat + delta) ** 2 / (4.0 * delta)
            capped = ufl.conditional(ufl.ge(Y, Y_sat + delta), Y_sat,
                                     ufl.conditional(ufl.gt(Y, Y_sat - delta), smooth, Y))
            w = self.breaking_weight_of(s)
            Y = ufl.conditional(ufl.ge(w, 1.0), Y_sat, (1.0 - w) * capped + w * Y_sat)
        J = ufl.det(s.F)
        return Y + guard * ufl.sqrt(J - self.fibrin.J_cp)

    def crack_drainage(self, s: MaterialState):
        """c (1/(MPa s)) of the drainage c p of broken points into the open crack, or None
        (``crack_fluid.CrackFluid``)."""
        return self.crack_fluid.drainage(s.d, self.switches_of(s)[1])

    def crack_storage(self, s: MaterialState):
        """S (1/MPa) of the storage S (p - p_n) of broken points, or None
        (``crack_fluid.CrackFluid``)."""
        return self.crack_fluid.storage(s.d, self.switches_of(s)[1])

    def initial_moduli(self) -> tuple[float, float]:
        """(mu_0, lambda_0), MPa: the small-strain moduli of the **intact, instantaneous**
        solid skeleton at the initial state, i.e. the tangent at F = I of the energy W with
        Cv^{-1} = I held fixed (the viscous branch not relaxed: I1e = I1, Je = J), lambda_fm =
        1, d = 0 and the switches of the reference state; drained (the pore pressure, which
        makes the undrained mixture incompressible, is not part of W).

        For an isotropic W(I1, J) that is stress-free at F = I (W_J = -2 W_I1):
            mu_0 = 2 W_I1,   lambda_0 = 4 W_I1I1 + 4 W_I1J + W_JJ + W_J,
        with the derivatives of ``fibrin_energy`` + ``cell_energy`` by ``ufl.diff``, evaluated
        at I1 = 3, J = 1. The chains' prestretch (Lambda_00 = lambda_sw0 > 1) makes mu_0 larger
        than the linear combination n^fib n_0S (mu^fib + mu^e,fib) + n^m mu^m (x 1.5 for the
        "middle" preset); tests/test_protocol.py checks both against finite differences of the
        stress at a material point. Computed once."""
        if self._initial_moduli is None:
            from .evaluate import evaluate_scalar

            I1, J = ufl.variable(ufl.as_ufl(3.0)), ufl.variable(ufl.as_ufl(1.0))
            one, zero = ufl.as_ufl(1.0), ufl.as_ufl(0.0)
            H_TCA, H_TC, _ = self.fibrin.switches(3.0, 1.0, 3.0)  # reference state (numpy)
            H_TCA, H_TC = float(H_TCA), float(H_TC)
            W = (self.fibrin_energy(I1, J, I1, J, one, zero, self.n_0S, H_TCA, H_TC)
                 + self.cell_energy(I1, J, zero, H_TC))
            W_1, W_J = ufl.diff(W, I1), ufl.diff(W, J)
            W_11, W_1J, W_JJ = (evaluate_scalar(e) for e in (ufl.diff(W_1, I1),
                                                              ufl.diff(W_1, J),
                                                              ufl.diff(W_J, J)))
            W_1, W_J = evaluate_scalar(W_1), evaluate_scalar(W_J)
            self._initial_moduli = (2.0 * W_1, 4.0 * W_11 + 4.0 * W_1J + W_JJ + W_J)
        return self._initial_moduli

    def residual_moduli(self) -> tuple[float, float]:
        """(mu_r, lambda_r), MPa: the moduli of the residual solid of the fracture
        softening control (``residual_energy``), a definition of that softening control:

            mu_r = r f_res (n^fib n_0S mu^fib + n^m mu^m),  lambda_r = r f_res (n^fib
            lambda_l^fib + n^m lambda_l^m),

        r = ``residual_ratio`` times f_res times the linear combination of the equilibrium
        constants of the constituents
        (of the order of, but not equal to, ``initial_moduli``: the fracture paths were
        calibrated with these, so they stay as they are)."""
        p = self.params
        k = p.residual_ratio * self.f_res
        return (k * (self.n_fib * self.n_0S * p.mu_fib + self.n_m * p.mu_m),
                k * (self.n_fib * p.lambda_fib + self.n_m * p.lambda_m))

    @property
    def critical_damage(self) -> float:
        """d_cri: the damage bound of the damage law."""
        return self.damage.d_cri

    @property
    def nonlocal_length(self) -> float:
        """l_0 = sqrt(c_d0/beta_d) (mm)."""
        return math.sqrt(self.damage.cd0_over_beta)

    def parameter_dict(self) -> dict:
        """The parameter set as a flat dict (``ClotParameters.to_dict``)."""
        return self.params.to_dict()

    def make_return_map(self, state, F, Ybar, dt, F_switch=None):
        """The local update of (d, Cv^{-1}, lambda_fm) (``clot_fenicsx.return_map``)."""
        from ..return_map import ClotReturnMap

        return ClotReturnMap(self, state, F, Ybar, dt, F_switch=F_switch)
