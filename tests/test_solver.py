"""The SNES wrapper's convergence test (clot_fenicsx.solver): the absolute tolerance scaled by
a force of the problem (``NonlinearSolver.set_reference``, docs/coupled.md)."""

from __future__ import annotations

import re

import numpy as np
import pytest
import ufl
from dolfinx import fem, mesh
from mpi4py import MPI
from petsc4py import PETSc

from clot_fenicsx import compat
from clot_fenicsx.solver import NonlinearSolver, SolverError


def _problem(prefix, linear_solver="mumps", options=None):
    """-div((1 + u^2) grad u) = f on the unit square, u = 0 on the boundary (nonlinear, so
    Newton needs several iterations); f = 10 is a Constant that a test may change between
    solves. Without ``options`` there is no relative and no absolute test: only the reference
    scale can stop the solve. Returns (solver, u, f)."""
    msh = mesh.create_unit_square(MPI.COMM_WORLD, 8, 8)
    V = compat.function_space(msh, compat.scalar_element(msh.ufl_cell(), 1))
    u = fem.Function(V)
    v = ufl.TestFunction(V)
    f = fem.Constant(msh, 10.0)
    F = (1 + u**2) * ufl.inner(ufl.grad(u), ufl.grad(v)) * ufl.dx - f * v * ufl.dx
    J = ufl.derivative(F, u, ufl.TrialFunction(V))
    fdim = msh.topology.dim - 1
    msh.topology.create_connectivity(fdim, msh.topology.dim)
    facets = mesh.exterior_facet_indices(msh.topology)
    zero = fem.Constant(msh, 0.0)
    bc = fem.dirichletbc(zero, fem.locate_dofs_topological(V, fdim, facets), V)
    opts = {"snes_rtol": 0.0, "snes_atol": 0.0, "snes_max_it": 8} if options is None else options
    solver = NonlinearSolver(F, J, u, [bc], prefix=prefix, options=opts,
                             linear_solver=linear_solver, name="reference_test")
    return solver, u, f


def test_reference_scale_is_the_convergence_test():
    solver, u, _ = _problem("ref_a_")
    with pytest.raises(SolverError, match="did not converge"):
        solver.solve()  # atol = rtol = 0: never converged (it ends at the round-off floor)
    u.x.array[:] = 0.0
    solver.set_reference(2.0, 1e-6)
    assert solver.tolerances == (0.0, pytest.approx(2e-6))
    res = solver.solve()
    norms = np.array(res.residual_norms)
    assert norms[-1] <= 2e-6 < norms[-2]  # stops at the first iterate below 1e-6 x 2
    assert res.iterations < 8
    solver.destroy()


def test_reference_must_be_finite_and_non_negative():
    solver, _, _ = _problem("ref_b_")
    for ref, tol in ((-1.0, 1e-8), (np.nan, 1e-8), (1.0, -1e-8)):
        with pytest.raises(ValueError, match="finite and >= 0"):
            solver.set_reference(ref, tol)
    solver.destroy()


def test_coupled_problem_checks_reference_tol():
    from clot_fenicsx.simulation import CoupledProblem

    with pytest.raises(ValueError, match="reference_tol"):
        CoupledProblem(None, None, {}, None, [], reference_tol=0.1)


def test_solvers_release_their_options():
    """Each solver writes its options (about a dozen) into PETSc's global database, which
    holds at most 512 in PETSc 3.18: a destroyed or garbage-collected solver removes its own,
    so that a process may build any number of problems (a long test session, a study)."""
    import gc

    from petsc4py import PETSc

    db = PETSc.Options()
    before = set(db.getAll())
    for i in range(60):  # 60 x ~12 options would overflow the database
        solver, _, _ = _problem(f"release_{i}_")
        assert f"release_{i}_snes_max_it" in db.getAll()
        if i % 2:
            solver.destroy()
        del solver
        gc.collect()
    left = [k for k in set(db.getAll()) - before if k.startswith("release_")]
    assert not left, left
    # an option given by the user (command line, PETSC_OPTIONS) for a prefix is kept
    db["release_user_snes_max_it"] = 3
    solver, _, _ = _problem("release_user_")
    assert solver.snes.getTolerances()[3] == 3
    del solver
    gc.collect()
    assert db.getAll().get("release_user_snes_max_it") == "3"
    db.delValue("release_user_snes_max_it")


def _loaded_problem(prefix, linear_solver, **options):
    """``_problem`` with ordinary tolerances."""
    opts = {"snes_rtol": 1e-10, "snes_atol": 1e-12, "snes_max_it": 20, **options}
    return _problem(prefix, linear_solver, opts)


def _solve_sequence(solver, u, f, sources=(10.0, 11.0, 12.0, 30.0)):
    out = []
    for value in sources:
        f.value = value
        res = solver.solve()
        out.append((res.iterations, u.x.array.copy()))
    return out


def test_reused_factorization_gives_the_same_newton_iterates():
    """``mumps_reuse``: GMRES on the current Jacobian, preconditioned by the LU factors of an
    earlier one, kept over Newton iterations and solves. The Newton iterates are those of a
    fresh LU per iteration (same iteration counts, the same solution to the tolerances), with
    fewer factorizations than Newton iterations."""
    ref_solver, ref_u, ref_f = _loaded_problem("reuse_ref_", "mumps")
    new_solver, new_u, new_f = _loaded_problem("reuse_new_", "mumps_reuse")
    ref = _solve_sequence(ref_solver, ref_u, ref_f)
    new = _solve_sequence(new_solver, new_u, new_f)
    for (its_a, u_a), (its_b, u_b) in zip(ref, new):
        assert its_a == its_b
        assert np.max(np.abs(u_a - u_b)) <= 1e-9 * np.max(np.abs(u_a))
    t_ref, t_new = ref_solver.timings, new_solver.timings
    assert t_ref.factorizations == t_ref.jacobian_calls
    assert t_new.jacobian_calls == t_ref.jacobian_calls
    assert 1 <= t_new.factorizations < t_new.jacobian_calls / 2
    ref_solver.destroy()
    new_solver.destroy()


def test_stale_factors_are_renewed_when_gmres_fails():
    """With at most 2 GMRES iterations old factors cannot reach ksp_rtol: the failed linear
    solve renews the factors and Newton goes on from its last iterate to the same solution."""
    ref_solver, ref_u, ref_f = _loaded_problem("stale_ref_", "mumps")
    new_solver, new_u, new_f = _loaded_problem("stale_new_", "mumps_reuse", ksp_max_it=2)
    ref = _solve_sequence(ref_solver, ref_u, ref_f)
    new = _solve_sequence(new_solver, new_u, new_f)
    for (_, u_a), (_, u_b) in zip(ref, new):
        assert np.max(np.abs(u_a - u_b)) <= 1e-9 * np.max(np.abs(u_a))
    # a renewal repeats the failed Newton iteration's Jacobian: the factorizations are the
    # first one and one per repeat
    t_ref, t_new = ref_solver.timings, new_solver.timings
    repeats = t_new.jacobian_calls - t_ref.jacobian_calls
    assert repeats >= 1
    assert t_new.factorizations == repeats + 1
    ref_solver.destroy()
    new_solver.destroy()


def test_iterations_on_the_last_factors_reach_the_same_solution():
    """``solve(stale=k)``: the first iterations of a solve run on the LU factors of the last
    Jacobian (no assembly, no factorization). Small load changes: they converge (linearly,
    each by at least STALE_CONTRACTION) to the solution of fresh Newton solves, to the
    tolerance, with fewer Jacobians than fresh Newton needs."""
    ref_solver, ref_u, ref_f = _loaded_problem("lag_ref_", "mumps")
    new_solver, new_u, new_f = _loaded_problem("lag_new_", "mumps")
    sources = (10.0, 10.2, 10.4, 10.6)
    ref = _solve_sequence(ref_solver, ref_u, ref_f, sources)
    new = []
    for value in sources:
        new_f.value = value
        res = new_solver.solve(stale=5)
        new.append((res, new_u.x.array.copy()))
    for (_, u_a), (res, u_b) in zip(ref, new):
        assert np.max(np.abs(u_a - u_b)) <= 1e-9 * np.max(np.abs(u_a))
        norms = np.array(res.residual_norms)
        assert np.all(norms[1:] <= 0.5 * norms[:-1])  # every kept iteration contracts
    first, later = new[0][0], [r for r, _ in new[1:]]
    assert first.stale_iterations == 0  # nothing factorized yet: fresh Newton
    assert all(r.stale_iterations >= 1 for r in later)
    assert new_solver.timings.jacobian_calls < ref_solver.timings.jacobian_calls
    ref_solver.destroy()
    new_solver.destroy()


def test_a_stale_iteration_that_does_not_contract_is_undone():
    """A large load jump: the old factors' step does not halve the residual (or makes it
    worse); it is undone and fresh Newton iterations solve from the same start, to the same
    solution as without ``stale``."""
    ref_solver, ref_u, ref_f = _loaded_problem("undo_ref_", "mumps")
    new_solver, new_u, new_f = _loaded_problem("undo_new_", "mumps")
    for solver, u, f in ((ref_solver, ref_u, ref_f), (new_solver, new_u, new_f)):
        f.value = 1.0
        solver.solve()
        f.value = 60.0
    ref = ref_solver.solve()
    jac_before = new_solver.timings.jacobian_calls
    new = new_solver.solve(stale=3)
    assert new.stale_iterations < 3
    assert new_solver.timings.jacobian_calls > jac_before  # fresh Newton finished it
    assert np.max(np.abs(ref_u.x.array - new_u.x.array)) <= 1e-9 * np.max(np.abs(ref_u.x.array))
    assert new.residual_norms[-1] <= max(1e-12, 1e-10 * ref.residual_norms[0])
    ref_solver.destroy()
    new_solver.destroy()


def test_a_stagnating_solve_stops_early():
    """Without a tolerance (atol = rtol = 0) Newton converges quadratically down to the
    round-off floor and then stagnates there. The stagnation stop (solver.STAGNATION: the
    residual down by less than 2 % over 4 iterations) ends it with DIVERGED_DTOL soon after
    it reaches the floor; without the stop it runs to snes_max_it."""
    opts = {"snes_rtol": 0.0, "snes_atol": 0.0, "snes_max_it": 20,
            "snes_linesearch_type": "basic"}  # bt would stop at the floor: no decrease
    solver, u, _ = _problem("stag_a_", options=opts)
    with pytest.raises(SolverError, match="stagnated") as info:
        solver.solve()
    assert info.value.reason == PETSc.SNES.ConvergedReason.DIVERGED_DTOL
    norms = [float(v) for v in re.findall(r"'([0-9.e+-]+)'", str(info.value))]
    assert len(norms) - 1 < 12  # iterations: quadratic descent (~5), then the window of 4
    assert norms[-1] > 0.98 * norms[-5] and norms[-1] < 1e-10 * norms[0]
    solver.destroy()
    solver, u, _ = _problem("stag_b_", options=opts)
    solver.stagnation = None
    with pytest.raises(SolverError, match="DIVERGED_MAX_IT") as info:
        solver.solve()
    assert "stagnated" not in str(info.value)
    solver.destroy()


def test_residual_skips_the_lifting_only_where_it_is_zero():
    """The residual assembles the lifting term A (g - x) only when x differs from the
    Dirichlet values; either way it equals the residual assembled with the lifting."""
    from dolfinx.fem import petsc as fem_petsc

    solver, u, _ = _problem("lift_a_")
    msh = u.function_space.mesh
    fdim = msh.topology.dim - 1
    boundary = fem.locate_dofs_topological(u.function_space, fdim,
                                           mesh.exterior_facet_indices(msh.topology))
    rng = np.random.default_rng(3)
    for on_dirichlet_values in (True, False):
        u.x.array[:] = rng.uniform(0.1, 0.5, u.x.array.size)
        if on_dirichlet_values:
            u.x.array[boundary] = 0.0  # = g
        u.x.scatter_forward()  # ghosts = their owners' values
        x = compat.petsc_vector(u)
        assert solver._bc_gap(x) is (not on_dirichlet_values)
        ref = fem_petsc.assemble_vector(solver.L)
        compat.apply_lifting(ref, [solver.a], [solver.bcs], x0=[x], alpha=-1.0)
        ref.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        compat.set_bc(ref, solver.bcs, x, -1.0)
        got = solver.current_residual()
        assert np.allclose(got, ref.array, rtol=1e-13, atol=1e-13 * np.max(np.abs(ref.array)))
        ref.destroy()
    solver.destroy()
