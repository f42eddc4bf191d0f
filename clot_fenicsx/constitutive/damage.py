r"""Damage of the solid skeleton (paper Section 2.5.2 and 2.5.3).

* damage functions (alpha = 1):  f^fib = 1 - H_TC^fib d/d_cri,   f^m = 1 - d/d_cri
* equivalent driving force (equ:equivalent_driving_force), dimensionless:
      Y_eqv = Y^fib / ((n^fib)^hbar Y_0^fib) + varpi Y^m / ((n^m)^hbar Y_0^m)
  with Y^i = -rho^S d psi^i/d d (MPa) obtained by automatic differentiation of the
  energy with respect to d (docs/model.md readings 6, 7: rho^S = rho_0S/J, Y carries 1/d_cri).
* integrated damage law (equ:dam_model) driven by the nonlocal Ybar, made irreversible
  by d_{n+1} = max(d_n, d(Ybar_{n+1})) (docs/model.md reading 8):
      d(Ybar) = d_cri [1 - exp(-b^S <Ybar - 1>)]
* interaction function t(d~) (equ:modified_Sigmoid_1_sim_sym), t(0) = 1, t(1) = t_min,
  and the evolving regularization c_d = c_d0 t (equ:evolving_regularization_para).

Two softening controls, not in the paper (docs/parameters.md, "Loading
past the peak force"); both are off with ``tau_d = 0`` and ``f_res = 0`` (the defaults):

* ``tau_d`` > 0: viscous (Duvaut-Lions) damage, d' = <d_inf(Ybar) - d>/tau_d, with d_inf the
  paper's integrated law; backward Euler over a step of length dt gives
      d_{n+1} = d_n + dt/(tau_d + dt) <d_inf(Ybar_{n+1}) - d_n>,
  which tends to the rate-independent max(d_n, d_inf) as tau_d/dt -> 0. It bounds the
  damage rate, so that a snap-back of the rate-independent equilibrium path (no solution
  beyond a limit point under displacement control) becomes a fast but resolvable transient,
  and it scales the softening part of the Newton tangent by dt/(tau_d + dt).
* ``f_res`` > 0: a material point whose damage function has dropped to about f_res (loaded
  fibrin: f^fib = f^m = 1 - d/d_cri) is *breaking*: the paper's law only approaches
  d_cri asymptotically, so such points keep a fraction f of chains stretched towards the
  8-chain locking stretch by the crack opening, i.e. a vanishing but singular stiffness.
  Their energy is handed over to a soft residual solid with f_res times the constituents'
  linear moduli (``ClotModel.residual_moduli``, ``ClotModel.residual_energy``) with the
  breaking weight s(d) of ``breaking_weight``
  (0 for f >= 2 f_res, 1 for f <= f_res/2, C1 in between), and their driving force to
  the saturated value Y_sat. The hand-over is a smooth function of d, hence of the Newton
  unknowns: a switch by a threshold (a jump of the stress when d crosses it) makes the
  residual jump by a step-size independent amount each time a point breaks, which no time
  step cut-back can reduce (docs/fracture.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .backend import NUMPY


@dataclass(frozen=True)
class Damage:
    d_cri: float
    b_S: float
    Y0_fib: float  # MPa
    Y0_m: float  # MPa
    varpi: float
    hbar: float
    n_fib: float
    t_min: float
    a_t: float
    cd0_over_beta: float  # mm^2
    evolving_regularization: bool = True
    tau_d: float = 0.0  # s, viscous damage, softening control (0: rate-independent, the paper)
    f_res: float = 0.0  # residual stiffness / broken-point threshold (0: off)

    @classmethod
    def from_parameters(cls, p) -> Damage:
        return cls(
            d_cri=p.d_cri,
            b_S=p.b_S,
            Y0_fib=p.Y0_fib,
            Y0_m=p.Y0_m,
            varpi=p.varpi,
            hbar=p.hbar,
            n_fib=p.n_fib,
            t_min=p.t_min,
            a_t=p.a_t,
            cd0_over_beta=p.cd0_over_beta,
            evolving_regularization=p.evolving_regularization,
            tau_d=p.tau_d,
            f_res=p.f_res,
        )

    def f_fib(self, d, H_TC):
        return 1.0 - H_TC * d / self.d_cri

    def f_m(self, d):
        return 1.0 - d / self.d_cri

    def equivalent_driving_force(self, Y_fib, Y_m):
        """Y_eqv (dimensionless) from Y^fib, Y^m (MPa)."""
        n_m = 1.0 - self.n_fib
        return Y_fib / (self.n_fib**self.hbar * self.Y0_fib) + self.varpi * Y_m / (
            n_m**self.hbar * self.Y0_m
        )

    def equilibrium_damage(self, Ybar, m=NUMPY):
        """The paper's integrated law d_inf = d_cri (1 - exp(-b <Ybar - 1>))."""
        excess = m.max(Ybar - 1.0, 0.0 * Ybar)
        return self.d_cri * (1.0 - m.exp(-self.b_S * excess))

    @property
    def viscous(self) -> bool:
        return self.tau_d > 0.0

    def damage_from_driving_force(self, Ybar, d_n, m=NUMPY, dt=None):
        """d_{n+1} = max(d_n, d_inf(Ybar)) (rate-independent, tau_d = 0), or with the viscous
        damage d_n + dt/(tau_d + dt) <d_inf(Ybar) - d_n> (tau_d > 0: needs the time
        step ``dt``, a number or a UFL expression / ``fem.Constant``)."""
        d_inf = self.equilibrium_damage(Ybar, m)
        if not self.viscous:
            return m.max(d_n, d_inf)
        if dt is None:
            raise ValueError(
                f"viscous damage (tau_d = {self.tau_d} s) needs the time step: pass dt to "
                "damage_from_driving_force / ClotModel.material_state")
        theta = dt / (self.tau_d + dt)
        return d_n + theta * m.max(d_inf - d_n, 0.0 * d_n)

    @property
    def has_residual(self) -> bool:
        return self.f_res > 0.0

    #: The breaking transition spans f in [f_res / BREAKING_SPAN, BREAKING_SPAN f_res].
    BREAKING_SPAN = 2.0

    def breaking_weight(self, d, H_TC, m=NUMPY):
        """Weight s in [0, 1] of the residual solid at a point with damage d (docs/fracture.md):
        s = 0 while f^fib = 1 - H_TC d/d_cri >= 2 f_res (the paper's degraded model), s = 1
        once f^fib <= f_res/2 (broken), and in between the C1 smoothstep 3u^2 - 2u^3 of
        u = ln(2 f_res/f)/ln 4, so that a point hands its stress over to the residual solid
        gradually as its damage grows instead of in one jump."""
        return self.breaking_ramp(d, H_TC, 1.0, m)

    def breaking_ramp(self, d, H_TC, onset: float, m=NUMPY):
        """The C1 ramp of ``breaking_weight`` started earlier: 0 while f^fib >= 2 onset f_res,
        1 once f^fib <= f_res/2, the smoothstep of u = ln(2 onset f_res/f)/ln(4 onset) in
        between (``onset`` >= 1; 1 gives the breaking weight). The drainage of nearly broken
        points uses it with the parameter ``drain_onset`` (docs/fracture.md)."""
        k = self.BREAKING_SPAN
        f = m.max(self.f_fib(d, H_TC), 1e-6 * self.f_res + 0.0 * d)
        u = m.ln(k * onset * self.f_res / f) / math.log(k * k * onset)
        u = m.min(m.max(u, 0.0 * u), 1.0 + 0.0 * u)
        return u * u * (3.0 - 2.0 * u)

    def where_broken(self, d, H_TC, broken_value, intact_value, m=NUMPY):
        """``broken_value`` where the point is fully broken (breaking weight 1: f^fib = 1 -
        H_TC d/d_cri <= f_res/2; compressed fibrin with H_TC = 0 never is), else
        ``intact_value``."""
        return m.where_lt(self.f_fib(d, H_TC), self.f_res / self.BREAKING_SPAN,
                          broken_value, intact_value)

    def interaction(self, d, m=NUMPY):
        """t(d~), d~ = d/d_cri (equ:modified_Sigmoid_1_sim_sym)."""
        a = self.a_t
        e = m.exp(-a * (0.5 - d / self.d_cri))
        scale = (1.0 + math.exp(-0.5 * a)) / (1.0 - math.exp(-0.5 * a))
        return (1.0 - self.t_min) * (1.0 - e) / (2.0 * (1.0 + e)) * scale + 0.5 * (
            1.0 + self.t_min
        )

    def regularization(self, d, m=NUMPY):
        """c_d/beta_d in mm^2: c_d0/beta_d t(d~) (evolving) or c_d0/beta_d (constant)."""
        if self.evolving_regularization:
            return self.cd0_over_beta * self.interaction(d, m)
        return self.cd0_over_beta + 0.0 * d
