r"""Weak forms of the coupled (u, p, Ybar) problem in the reference configuration.

Unknowns: solid displacement u (vector P2), pore pressure p (P1), nonlocal driving force
Ybar (P1), in one mixed space.  With F = I + Grad u (plane strain embedded in 3D),
J = det F, C^{-1} = F^{-1} F^{-T}:

* mixture momentum balance (equ:balance_momentum summed over the constituents,
  T = T_E - p I, equ:cauchy_Stress_derive), first Piola stress P = P_E - p J F^{-T}:
      int P : Grad v dV - int t0 . v dA - int rho_0 b . v dV = 0
* volume balance of the mixture (equ:volume_balance summed, incompressible constituents)
  with Darcy's law w_F = -k(n_F) (grad_x p - rho^FR b) (equ:momentum_Fluid_rewritten_1),
  backward Euler, multiplied by dt:
      int (J - J_n) q dV + dt int J k C^{-1} Grad p . Grad q dV = 0
  (impermeable faces are the natural condition; drained faces have p = 0);
* nonlocal equation (equ:evolution_nonlocal_Y) divided by beta_d, in the current
  configuration, with zero microtraction on the boundary (natural condition):
      int (Ybar - Y_eqv) z J dV + int l^2 J C^{-1} Grad Ybar . Grad z dV = 0,
  l^2 = c_d/beta_d = (c_d0/beta_d) t(d~).  We use the divergence form div(c_d grad Ybar):
  it is what the nonlocal energy (equ:free_energy_nonlocal) gives by variation when c_d
  varies in space, it keeps the operator symmetric, and it makes y . n = 0 the natural
  boundary condition (see docs/model.md).

Damage d = max(d_n, d(Ybar)) is a UFL function of the unknown Ybar, so its effect on the
stress is part of the Newton solve (with the viscous regularisation tau_d > 0 it is
d_n + dt/(tau_d + dt) <d(Ybar) - d_n>, see ``constitutive/damage.py``); Cv^{-1} and lambda_fm
are quadrature coefficients held fixed during a solve (updated by the return map between
solves). With a ``ClotModel`` with f_res > 0 the local driving force of the Ybar equation is
capped at the value Y_sat that saturates the damage, and broken points (residual solid)
count as saturated (Y = Y_sat). Y + 0 sqrt(J - J_cp) makes any iterate beyond the compaction
point NaN, so that the line search rejects it.
"""

from __future__ import annotations

import ufl
from dolfinx import fem

from . import compat
from .boundary import check_group
from .kinematics import deformation_gradient, in_plane


class CoupledForms:
    def __init__(self, mesh, model, state, dx, ds, tractions=(), groups=None,
                 implicit_damage=True, extra_terms=()):
        self.mesh = mesh
        self.model = model
        self.state = state
        gdim = mesh.geometry.dim
        self.gdim = gdim
        cell = mesh.ufl_cell()
        el_u = compat.vector_element(cell, 2)  # Taylor-Hood with p
        el_p = compat.scalar_element(cell, 1)
        el_y = compat.scalar_element(cell, 1)
        self.W = compat.function_space(mesh, compat.mixed_element([el_u, el_p, el_y]))
        self.w = fem.Function(self.W, name="w")
        self.w_n = fem.Function(self.W, name="w_n")
        self.dt = fem.Constant(mesh, 1.0)
        self.t = fem.Constant(mesh, 0.0)

        u, p, Yb = ufl.split(self.w)
        u_n, _, _ = ufl.split(self.w_n)
        v, q, z = ufl.TestFunctions(self.W)
        self.u, self.p, self.Ybar = u, p, Yb
        self.v, self.q, self.z = v, q, z
        self.ds, self.dx, self.groups = ds, dx, groups

        F = deformation_gradient(u)
        F_n = deformation_gradient(u_n)
        J = ufl.det(F)
        J_n = ufl.det(F_n)
        F2 = in_plane(F, gdim)
        F2inv = ufl.inv(F2)
        Cinv = F2inv * F2inv.T
        self.F, self.J = F, J

        cur = state.current if state is not None else {}
        com = state.committed if state is not None else {}
        # the time step for rate-dependent local laws (viscous damage, tau_d > 0)
        kw = {"dt": self.dt} if _accepts(model.material_state, "dt") else {}
        s = model.material_state(F, Yb, cur, com, implicit_damage=implicit_damage, **kw)
        self.material = s
        P_E = in_plane(model.effective_first_piola(s), gdim)
        P = P_E - p * J * F2inv.T
        self.P = P

        # momentum
        R_u = ufl.inner(P, ufl.grad(v)) * dx
        self.traction_constants = []
        for tr in tractions:
            scale = fem.Constant(mesh, 1.0)
            t0 = ufl.as_vector([float(c) for c in tr.vector[:gdim]])
            # an unknown group is a BoundaryConditionError listing the groups that exist
            R_u -= scale * ufl.dot(t0, v) * ds(check_group(tr.group, groups or {}))
            self.traction_constants.append((tr, scale))

        # mixture volume balance with Darcy flow
        k = model.permeability_of(J)
        flux_ref = J * k * Cinv * ufl.grad(p)  # = -J F^{-1} w_F (no body force)
        R_p = (J - J_n) * q * dx + self.dt * ufl.inner(flux_ref, ufl.grad(q)) * dx
        self.darcy_velocity = -k * (F2inv.T * ufl.grad(p))  # w_F (current config), mm/s

        # nonlocal driving force
        Y = model.local_driving_force(s)
        breaking = getattr(model, "breaking_weight_of", None)
        Y_sat = getattr(model, "saturated_driving_force", None)
        if breaking is not None and Y_sat is not None:
            # fully damaged material (ClotModel f_res > 0): the local driving force is capped
            # at Y_sat, beyond which d is saturated (f < f_res/10), and breaking points hand
            # it over to Y_sat with the breaking weight w of their energy (w = 1: broken,
            # residual solid, no Y of their own); without the cap Y of a stretched crack band
            # grows towards the 8-chain locking (Y ~ 1e3-1e4) and dominates the residual
            # without changing any d
            # (conditionals that keep a NaN Y where w < 1: Y is NaN beyond the compaction
            # point or the locking stretch, and that NaN is what makes the line search back
            # out; min_value would return Y_sat)
            # C1 cap: Y below Y_sat - delta, Y_sat above Y_sat + delta, a parabola between
            # (a hard cap is a kink of the residual wherever Y crosses Y_sat)
            delta = 0.05
            smooth = Y - (Y - Y_sat + delta) ** 2 / (4.0 * delta)
            capped = ufl.conditional(ufl.ge(Y, Y_sat + delta), Y_sat,
                                     ufl.conditional(ufl.gt(Y, Y_sat - delta), smooth, Y))
            w = breaking(s)
            Y = ufl.conditional(ufl.ge(w, 1.0), Y_sat, (1.0 - w) * capped + w * Y_sat)
        J_cp = getattr(getattr(model, "params", None), "J_cp", None)
        if J_cp is not None:
            # feasibility guard: 0 * sqrt(J - J_cp) is 0 for J > J_cp and NaN below, so an
            # iterate beyond the compaction point gives a NaN residual and the line search
            # backs out (the stress of the compaction term xi is finite again below J_cp;
            # only the energy, hence Y, is NaN there, and broken points have no Y)
            self._zero = fem.Constant(mesh, 0.0)
            Y = Y + self._zero * ufl.sqrt(J - J_cp)
        l2 = model.regularization(s.d)
        R_y = (Yb - Y) * z * J * dx + l2 * J * ufl.inner(Cinv * ufl.grad(Yb), ufl.grad(z)) * dx
        self.Y_local = Y

        self.residual = R_u + R_p + R_y
        # additional residual terms, e.g. rigid-pin contact (``contact.py``): each is an
        # object with ``residual(forms) -> ufl.Form`` built from these forms' u, v, ds, t
        self.extra_terms = list(extra_terms)
        for term in self.extra_terms:
            self.residual += term.residual(self)
        self.jacobian = ufl.derivative(self.residual, self.w, ufl.TrialFunction(self.W))

    def set_time(self, t: float, dt: float) -> None:
        self.t.value = t
        self.dt.value = dt
        for tr, scale in self.traction_constants:
            scale.value = tr.factor(t)


def _accepts(func, name: str) -> bool:
    import inspect

    try:
        return name in inspect.signature(func).parameters
    except (TypeError, ValueError):
        return False
