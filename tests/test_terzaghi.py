r"""Terzaghi's 1D consolidation through the coupled solver (small-strain limit).

``NeoHookeanSolid`` (mu, lambda, constant k) in the same ``CoupledProblem`` as the clot: a
plane-strain column [0, w] x [0, h], lateral rollers u_x = 0 on both sides, u_y = 0 at the
bottom, impermeable bottom and sides, drained top (p = 0), under a step load: nominal traction
(0, -p0) on the top from t = 0 (ramp_time 0), p0 = 1e-4 H_A so that strains are ~1e-4.

With incompressible constituents the mixture volume balance and the momentum balance give
    dp/dt = c d^2p/dz^2,  c = k H_A,  H_A = lambda + 2 mu  (oedometric modulus),
with z = h - y the depth below the drained top, p(0, t) = 0, dp/dz(h, t) = 0 and the
undrained initial response p(z, 0+) = p0 (J = 1 at the load step: the fluid carries the load).
Series solution, T = c t / h^2, M_m = (2m + 1) pi / 2:
    p(z, T) = sum_m (2 p0 / M_m) sin(M_m z / h) exp(-M_m^2 T)
    U(T)   = 1 - sum_m (2 / M_m^2) exp(-M_m^2 T)    (settlement / final settlement),
final settlement p0 h / H_A.

Time stepping (backward Euler): 40 geometric steps from T = 1e-5 (the first step gives the
undrained response) to T = 0.02, then steps of dT = 0.0025 to T = 0.5; 20 elements over h.
Measured (serial and 2 ranks alike): max |p - p_series| / p0 = 0.61 %, 0.15 %, 0.16 % and
|U_h - U| = 1.2e-3, 7.2e-4, 7.5e-4 at T = 0.05, 0.2, 0.5 (the backward-Euler error dominates:
it halves when the steps are halved; 20 or 80 elements give the same errors).
"""

from __future__ import annotations

import functools

import numpy as np
import pytest
from helpers import SubField, global_max, integral, tagged_rectangle
from mpi4py import MPI

from clot_fenicsx.boundary import Displacement, Drained, Impermeable, Traction
from clot_fenicsx.constitutive import NeoHookeanSolid
from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

H = 1.0  # column height h, mm
WIDTH = 0.1  # mm
NY = 20
MU, LMBDA, K = 1.0, 1.0, 1.0  # MPa, MPa, mm^2/(MPa s)
T_CHECK = (0.05, 0.2, 0.5)
M = np.arange(400)
MM = (2 * M + 1) * np.pi / 2


def p_series(z, T, p0):
    return np.sum(2 * p0 / MM[:, None] * np.sin(MM[:, None] * z[None, :] / H)
                  * np.exp(-MM[:, None] ** 2 * T), axis=0)


def U_series(T):
    return 1.0 - np.sum(2.0 / MM**2 * np.exp(-MM**2 * T))


def time_factors():
    early = np.geomspace(1e-5, 0.02, 40)
    late = 0.02 + 0.0025 * np.arange(1, 193)  # to 0.5
    return np.concatenate([early, late])


@pytest.fixture(scope="module")
def consolidation():
    return run_consolidation()


@functools.cache
def run_consolidation():
    """Run the column once per process (the cross-version record reuses it); returns
    ({T: (max pressure error / p0, U_h, U)}, the first step's error, the reaction force of
    every step): plain numbers, no PETSc object outlives the run."""
    model = NeoHookeanSolid(MU, LMBDA, K, n_0S=0.5)
    HA = model.constrained_modulus
    c = K * HA
    p0 = 1e-4 * HA
    msh, tags, groups = tagged_rectangle(MPI.COMM_WORLD, WIDTH, H, 1, NY)
    conditions = [
        Displacement("left", 0), Displacement("right", 0), Displacement("bottom", 1),
        Drained("top"), Impermeable("bottom"), Impermeable("left"), Impermeable("right"),
        Traction("top", (0.0, -p0), ramp_time=0.0),
    ]
    pb = CoupledProblem(msh, tags, groups, model, conditions, reaction=("bottom", 1),
                        prefix="terzaghi_")
    sim = Simulation(pb, TimeStepping(t_end=1.0, dt=1.0))
    p = SubField(pb.W.sub(1), pb.w)
    z = H - p.x[:, 1]
    top = pb.ds(groups["top"])
    s_final = p0 * H / HA
    results, first = {}, None
    t_prev = 0.0
    for step, T in enumerate(time_factors(), start=1):
        t = T * H * H / c
        its, passes = sim.try_step(t, t - t_prev)
        sim.accept(step, t, t - t_prev, its, passes, 0.0)
        t_prev = t
        if step == 1:
            bottom = np.isclose(z, H)
            first = global_max(msh.comm, np.abs(p.values()[bottom] - p0)) / p0
        for Tc in T_CHECK:
            if np.isclose(T, Tc, rtol=1e-9):
                err = global_max(msh.comm, np.abs(p.values() - p_series(z, T, p0))) / p0
                settlement = -integral(msh, pb.forms.u[1], top) / WIDTH
                results[Tc] = (err, settlement / s_final, U_series(T))
    sim.close()
    return results, first, np.array([r.force for r in sim.records])


def test_undrained_first_step(consolidation):
    """At T = 1e-5 the bottom still carries the whole load in the fluid: p = p0."""
    _, first, _ = consolidation
    assert first < 1e-3, f"|p(bottom) - p0| / p0 = {first:.2e} after the first step"


@pytest.mark.parametrize("T", T_CHECK)
def test_pore_pressure(consolidation, T):
    results, _, _ = consolidation
    err = results[T][0]
    print(f"Terzaghi T = {T}: max |p - p_series| / p0 = {err:.3%}")
    assert err < 0.02


@pytest.mark.parametrize("T", T_CHECK)
def test_degree_of_consolidation(consolidation, T):
    results, _, _ = consolidation
    _, U_h, U = results[T]
    print(f"Terzaghi T = {T}: U_h = {U_h:.5f}, U = {U:.5f}")
    assert abs(U_h - U) < 0.02 * U


def test_reaction_equals_load(consolidation):
    """The bottom reaction balances the applied load (per unit thickness) at every step."""
    _, _, forces = consolidation
    p0 = 1e-4 * (LMBDA + 2 * MU)
    assert np.max(np.abs(forces - p0 * WIDTH)) < 1e-8 * p0 * WIDTH
