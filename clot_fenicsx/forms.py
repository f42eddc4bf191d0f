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
  (impermeable faces are the natural condition; drained faces have p = 0); the model's
  ``crack_drainage`` c adds dt int c p q dV (broken points exchanging fluid with the open
  crack at the ambient pressure 0), and its ``crack_storage`` S adds int S (p - p_n) q dV
  (their fluid held with a compliance, a term that does not fade with dt);
* nonlocal equation (equ:evolution_nonlocal_Y) divided by beta_d, in the current
  configuration, with zero microtraction on the boundary (natural condition):
      int (Ybar - Y_eqv) z J dV + int l^2 J C^{-1} Grad Ybar . Grad z dV = 0,
  l^2 = c_d/beta_d = (c_d0/beta_d) t(d~).  We use the divergence form div(c_d grad Ybar):
  it is what the nonlocal energy (equ:free_energy_nonlocal) gives by variation when c_d
  varies in space, it keeps the operator symmetric, and it makes y . n = 0 the natural
  boundary condition (see docs/model.md). At broken points (the model's
  ``breaking_weight_of`` w > 0, softening control) J and J C^{-1} are blended into the
  reference configuration's 1 and I: (1 - w) J + w and (1 - w) J C^{-1} + w I. In a fully
  opened crack the current metric of elements stretched to I1 ~ 1e3 violates the discrete
  maximum principle (Ybar above its source) and couples a near-mechanism of the broken
  elements into Ybar: the Jacobian becomes singular (docs/fracture.md, "The nonlocal
  equation in broken elements").

Damage d = max(d_n, d(Ybar)) is a UFL function of the unknown Ybar, so its effect on the
stress is part of the Newton solve (with the viscous damage tau_d > 0 it is
d_n + dt/(tau_d + dt) <d(Ybar) - d_n>, see ``constitutive/damage.py``); Cv^{-1} and lambda_fm
are quadrature coefficients held fixed during a solve (updated by the return map between
solves). The local driving force Y of the Ybar equation is the model's ``nonlocal_source``
(``constitutive.protocol.MaterialModel``): for a ``ClotModel`` with f_res > 0 it is capped
at the value Y_sat that saturates the damage (broken points count as saturated), and
Y + 0 sqrt(J - J_cp) makes any iterate beyond the compaction point NaN, so that the line
search rejects it. The forms talk to the model through that protocol only.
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
        u_n, p_n, _ = ufl.split(self.w_n)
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
        self.F, self.J, self.F_n = F, J, F_n

        cur = state.current if state is not None else {}
        com = state.committed if state is not None else {}
        # the time step is explicit: rate-dependent local laws (viscous damage, tau_d > 0)
        # the compression switches at the committed F_n: piecewise constants that would
        # otherwise jump inside the Newton solve where a point crosses Lambda_0 = 1
        s = model.material_state(F, Yb, cur, com, dt=self.dt, implicit_damage=implicit_damage,
                                 F_switch=F_n)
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
        drainage = model.crack_drainage(s)
        if drainage is not None:  # broken points drain into the open crack (p -> 0)
            R_p += self.dt * drainage * p * q * dx
        storage = model.crack_storage(s)
        if storage is not None:  # ... and hold their fluid with a compliance (any dt)
            R_p += storage * (p - p_n) * q * dx
        self.darcy_velocity = -k * (F2inv.T * ufl.grad(p))  # w_F (current config), mm/s

        R_y = self._nonlocal_residual(s, J, Cinv)

        self.residual = R_u + R_p + R_y
        # additional residual terms, e.g. rigid-pin contact (``contact.py``): each is an
        # object with ``residual(forms) -> ufl.Form`` built from these forms' u, v, ds, t
        self.extra_terms = list(extra_terms)
        for term in self.extra_terms:
            self.residual += term.residual(self)
        self.jacobian = ufl.derivative(self.residual, self.w, ufl.TrialFunction(self.W))

    def _nonlocal_residual(self, s, J, Cinv):
        """The Ybar equation. Its source is the model's ``nonlocal_source`` with its caps and
        feasibility guards (``guard``: a zero that UFL does not fold, see
        MaterialModel.nonlocal_source); its volume J and metric J C^{-1} of the current
        configuration are blended into the reference one's (1, I) with the breaking weight
        of broken points (module docstring)."""
        model, Yb, z, dx = self.model, self.Ybar, self.z, self.dx
        self._zero = fem.Constant(self.mesh, 0.0)
        Y = model.nonlocal_source(s, self._zero)
        self.Y_local = Y
        l2 = model.regularization(s.d)
        w_b = model.breaking_weight_of(s)
        if isinstance(w_b, (int, float)) and w_b == 0.0:
            J_y, G_y = J, J * Cinv
        else:
            J_y = (1.0 - w_b) * J + w_b
            G_y = (1.0 - w_b) * J * Cinv + w_b * ufl.Identity(self.gdim)
        return (Yb - Y) * z * J_y * dx + l2 * ufl.inner(G_y * ufl.grad(Yb), ufl.grad(z)) * dx

    def set_time(self, t: float, dt: float) -> None:
        self.t.value = t
        self.dt.value = dt
        for tr, scale in self.traction_constants:
            scale.value = tr.factor(t)

