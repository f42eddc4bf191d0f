"""The mixed (u, p, Ybar) problem on a mesh with named boundary groups (docs/coupled.md).

``CoupledProblem`` builds, from a dolfinx mesh with facet tags and named groups, a
constitutive model (any ``constitutive.MaterialModel``: ``ClotModel``, or ``NeoHookeanSolid``
for verification) and boundary conditions: the quadrature state, the weak forms, the SNES
solver, the return map (the model's ``make_return_map``) and the reaction forces.
``clot_fenicsx.simulation.Simulation`` runs its time loop.
"""

from __future__ import annotations

import numpy as np
import ufl
from mpi4py import MPI

from .boundary import DirichletSet, Traction, check_group
from .forms import CoupledForms
from .kinematics import in_plane_transpose
from .solver import NonlinearSolver
from .state import InternalState, QuadratureLayout

__all__ = ["CoupledProblem"]


class CoupledProblem:
    """The mixed (u, p, Ybar) problem on a mesh with named boundary groups."""

    def __init__(self, mesh, facet_tags, groups: dict, model, conditions,
                 quadrature_degree: int = 2, thickness: float = 1.0,
                 reaction: tuple | None = None, petsc_options=None, prefix="clot_",
                 linear_solver="mumps", stagger_tol=1e-7, max_stagger=25,
                 damage_coupling="implicit", extra_terms=(), stagger_forcing=0.1,
                 reference_tol=1e-8, stale_iterations=2):
        self.mesh = mesh
        self.facet_tags = facet_tags
        self._extra_reactions = {}
        self.model = model
        self.groups = dict(groups)
        self.thickness = thickness
        self.stagger_tol = stagger_tol
        self.max_stagger = max_stagger
        self.stagger_forcing = stagger_forcing  # None: every pass to the SNES tolerances
        # staggered passes after the first of an attempt begin with up to this many
        # iterations on the factors of the last Jacobian (NonlinearSolver.solve(stale=))
        if not (isinstance(stale_iterations, int) and 0 <= stale_iterations <= 10):
            raise ValueError(f"stale_iterations = {stale_iterations!r} must be an integer in "
                             "[0, 10] (0: a fresh Jacobian for every Newton iteration)")
        self.stale_iterations = stale_iterations
        # convergence test scaled by the force the specimen carries: a solve also converges
        # once ||R|| <= reference_tol * (largest reaction force so far, per unit thickness)
        if not 0 <= reference_tol <= 1e-3:
            raise ValueError(f"reference_tol = {reference_tol} must be in [0, 1e-3] (a relative "
                             "equilibrium error, e.g. 1e-8; 0: absolute tolerance only)")
        self.reference_tol = reference_tol
        self.layout = QuadratureLayout(mesh, quadrature_degree)
        self.dx = self.layout.dx()
        self.ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags,
                              metadata=self.layout.metadata)
        ivs = model.internal_variables
        self.state = InternalState(self.layout, ivs) if ivs else None
        tractions = [c for c in conditions if isinstance(c, Traction)]
        if damage_coupling not in ("implicit", "staggered"):
            raise ValueError(
                f"damage_coupling = {damage_coupling!r}; allowed: 'implicit' (d(Ybar) inside "
                "the Newton solve) or 'staggered' (d updated with the other internal variables)"
            )
        self.forms = CoupledForms(mesh, model, self.state, self.dx, self.ds, tractions,
                                  self.groups,
                                  implicit_damage=damage_coupling == "implicit",
                                  extra_terms=extra_terms)
        self.W = self.forms.W
        self.w, self.w_n = self.forms.w, self.forms.w_n
        self.dirichlet = DirichletSet(self.W, facet_tags, self.groups, conditions)
        self.solver = NonlinearSolver(self.forms.residual, self.forms.jacobian, self.w,
                                      self.dirichlet.bcs, prefix=prefix,
                                      options=petsc_options, linear_solver=linear_solver)
        # the local update of the internal variables (None: the model has none)
        self.return_map = model.make_return_map(self.state, self.forms.F, self.forms.Ybar,
                                                self.forms.dt, F_switch=self.forms.F_n)
        # reaction: (group, component); default: the first moving displacement condition
        if reaction is None:
            moving = self.dirichlet.loading
            reaction = (moving[0].group, moving[0].component) if moving else None
        self.reaction = reaction
        self._reaction_dofs = None
        if reaction is not None and not hasattr(reaction, "force"):
            check_group(reaction[0], self.groups)
            self._reaction_dofs = self._owned(self._locate(facet_tags, *reaction))

    def _locate(self, facet_tags, group, comp):
        from dolfinx import fem

        fdim = self.mesh.topology.dim - 1
        facets = facet_tags.indices[facet_tags.values == self.groups[group]]
        return fem.locate_dofs_topological(self.W.sub(0).sub(comp), fdim, facets)

    def _owned(self, dofs):
        imap = self.W.dofmap.index_map
        n_owned = imap.size_local * self.W.dofmap.index_map_bs
        return dofs[dofs < n_owned]

    def reaction_of(self, group: str, component: int) -> float:
        """Reaction force (times ``thickness``) on any Dirichlet-held group and component:
        the residual's action on those dofs, summed over ranks."""
        check_group(group, self.groups)
        key = (group, component)
        if key not in self._extra_reactions:
            self._extra_reactions[key] = self._owned(self._locate(self.facet_tags, *key))
        b = self.solver.residual_vector()
        local = float(np.sum(b.array[self._extra_reactions[key]]))
        b.destroy()
        return self.mesh.comm.allreduce(local, op=MPI.SUM) * self.thickness

    def reaction_force(self) -> float:
        """Force on the loaded boundary (N when ``thickness`` is in mm; per unit thickness
        N/mm if thickness = 1): the residual's action on the loaded dofs, summed over ranks."""
        if hasattr(self.reaction, "force"):  # e.g. a rigid pin: its contact force
            return float(self.reaction.force(self)) * self.thickness
        if self._reaction_dofs is None:
            return float("nan")
        b = self.solver.residual_vector()
        local = float(np.sum(b.array[self._reaction_dofs]))
        b.destroy()
        return self.mesh.comm.allreduce(local, op=MPI.SUM) * self.thickness

    def output_fields(self) -> dict:
        """UFL expressions projected to DG0 for output."""
        f = self.forms
        n0S = self.model.n_0S
        J = f.J
        out = {
            "fluid_fraction": 1.0 - self.model.solid_fraction(J),
            "void_ratio": J / n0S - 1.0,
            "darcy_velocity": f.darcy_velocity,
            "J": J,
        }
        T = f.P * in_plane_transpose(f.F, self.mesh.geometry.dim) / J
        out["cauchy_stress"] = T
        if self.state is not None:
            out["damage"] = f.material.d
            out["lambda_fm"] = self.state.current["lam_fm"]
        return out
