r"""The nonlocal equation of the coupled forms, alone.

``CoupledForms`` assembles (divided by beta_d, reference configuration)

    int (Ybar - Y_eqv) z J dV + int l^2 J C^{-1} Grad Ybar . Grad z dV = 0

with zero microtraction on the boundary. With the displacement held at zero (J = 1, C = I) on
a thin strip [0, L] x [0, L/20] this is Ybar - l^2 Ybar'' = Y_eqv, Ybar'(0) = Ybar'(L) = 0:

* Y_eqv = Y0 cos(pi x / L)  ->  Ybar = Y0 cos(pi x / L) / (1 + pi^2 l^2 / L^2);
* Y_eqv = const             ->  Ybar = Y_eqv.

The local driving force and l^2 are prescribed by a model wrapper around ``NeoHookeanSolid``
(its ``local_driving_force`` returns the prescribed field, ``regularization`` a constant), so
the equation tested is the solver's own, through ``CoupledProblem`` and the SNES wrapper.
"""

from __future__ import annotations

import numpy as np
import pytest
import ufl
from dolfinx import fem
from helpers import SubField, global_max, tagged_rectangle
from mpi4py import MPI

from clot_fenicsx.boundary import Displacement, Drained
from clot_fenicsx.constitutive import NeoHookeanSolid
from clot_fenicsx.simulation import CoupledProblem

L = 1.0  # mm
L2 = 1.0 / np.pi**2  # l^2 = c_d/beta_d, mm^2: the amplitude factor is 1/(1 + 1) = 0.5
Y0 = 0.8  # (-)
NX = 40


class PrescribedDrivingForce:
    """A ``NeoHookeanSolid`` whose local damage driving force is the prescribed UFL field
    ``A Y0 cos(pi x / L) + B`` (A, B are ``fem.Constant``) and whose l^2 is constant."""

    internal_variables = ()

    def __init__(self, solid, msh, l2):
        self.solid = solid
        self.n_0S = solid.n_0S
        x = ufl.SpatialCoordinate(msh)
        self.A = fem.Constant(msh, 0.0)
        self.B = fem.Constant(msh, 0.0)
        self.Y = self.A * Y0 * ufl.cos(np.pi * x[0] / L) + self.B
        self.l2 = l2

    def __getattr__(self, name):
        return getattr(self.solid, name)

    def local_driving_force(self, s):
        return self.Y

    def nonlocal_source(self, s, guard):
        return self.Y

    def regularization(self, d):
        return ufl.as_ufl(self.l2)


@pytest.fixture(scope="module")
def problem():
    msh, tags, groups = tagged_rectangle(MPI.COMM_WORLD, L, L / 20, NX, 1)
    model = PrescribedDrivingForce(NeoHookeanSolid(mu=0.01, lmbda=0.02, k=1.0), msh, L2)
    conditions = [Displacement(g, c) for g in groups for c in (0, 1)]
    conditions += [Drained(g) for g in groups]
    pb = CoupledProblem(msh, tags, groups, model, conditions, prefix="nonlocal_")
    pb.forms.set_time(1.0, 1.0)
    pb.dirichlet.update(1.0)
    return pb, model, SubField(pb.W.sub(2), pb.w), SubField(pb.W.sub(1), pb.w)


def _solve(pb, model, A, B):
    model.A.value, model.B.value = A, B
    pb.w.x.array[:] = 0.0
    pb.solver.solve()


def test_cosine_driving_force(problem):
    pb, model, ybar, p = problem
    _solve(pb, model, 1.0, 0.0)
    factor = 1.0 / (1.0 + np.pi**2 * L2 / L**2)
    exact = Y0 * factor * np.cos(np.pi * ybar.x[:, 0] / L)
    err = global_max(pb.mesh.comm, np.abs(ybar.values() - exact)) / (Y0 * factor)
    print(f"nonlocal, cosine: max relative error {err:.3e}")
    assert err < 5e-3, f"max |Ybar - exact| / amplitude = {err:.3e}"
    # the amplitude is really reduced by the regularization (not Ybar = Y)
    assert global_max(pb.mesh.comm, ybar.values()) == pytest.approx(Y0 * factor, rel=5e-3)
    # u = 0 and p = 0: the mechanical fields are untouched by the nonlocal equation
    assert global_max(pb.mesh.comm, np.abs(p.values())) < 1e-14


def test_homogeneous_driving_force(problem):
    pb, model, ybar, _ = problem
    _solve(pb, model, 0.0, 0.7)
    err = global_max(pb.mesh.comm, np.abs(ybar.values() - 0.7))
    print(f"nonlocal, homogeneous: max |Ybar - 0.7| = {err:.2e}")
    assert err < 1e-10, f"homogeneous Y_eqv = 0.7: max |Ybar - 0.7| = {err:.3e}"
