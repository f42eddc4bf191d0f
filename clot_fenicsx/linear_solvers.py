"""The linear solvers of the Newton solves (``NonlinearSolver(linear_solver=NAME)``):
named PETSc configurations (:data:`LINEAR_SOLVERS`) and, for the fieldsplit ones, the index
sets of the mixed space's fields with the rigid-body near-null space of the displacement
(docs/performance.md, "Iterative solver")."""

from __future__ import annotations

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

from . import compat

# Named linear-solver configurations (selectable with ``linear_solver=NAME``).
LINEAR_SOLVERS = {
    "mumps": {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"},
    "superlu_dist": {
        "ksp_type": "preonly",
        "pc_type": "lu",
        "pc_factor_mat_solver_type": "superlu_dist",
    },
    # MUMPS out of core: the factors go to files (MUMPS_OOC_TMPDIR, default /tmp), so the
    # resident memory of a factorization drops ~5x for some 10-20 % more time
    "mumps_ooc": {
        "ksp_type": "preonly",
        "pc_type": "lu",
        "pc_factor_mat_solver_type": "mumps",
        "mat_mumps_icntl_22": 1,
    },
    # MUMPS LU of an earlier Jacobian as the preconditioner of GMRES on the current one
    # (NonlinearSolver, REUSING): the factorization is kept across Newton iterations,
    # staggered passes and steps while GMRES converges within REFRESH_ITERATIONS, and
    # renewed after a slower linear solve or a failed one (then the Newton iteration is
    # repeated with the fresh factors). The Newton iteration itself is unchanged: the
    # operator is the current Jacobian, solved to ksp_rtol.
    "mumps_reuse": {
        "ksp_type": "gmres",
        "ksp_pc_side": "right",
        "ksp_norm_type": "unpreconditioned",
        "ksp_rtol": 1e-10,
        "ksp_atol": 1e-30,
        "ksp_max_it": 30,
        "ksp_gmres_restart": 30,
        "pc_type": "lu",
        "pc_factor_mat_solver_type": "mumps",
    },
    # Iterative: GMRES with a block-triangular Schur-complement preconditioner of the
    # (u | p, Ybar) saddle-point structure. Displacement block: smoothed-aggregation AMG
    # (GAMG, Chebyshev/Jacobi smoothing) with the rigid-body modes as near-null space;
    # Schur complement S ~ A_11 - A_10 diag(A_00)^-1 A_01 ("selfp") by BoomerAMG. The splits
    # come from the mixed space's sub-dofmaps (FIELDSPLITS, NonlinearSolver.set_fieldsplit).
    # Measured against MUMPS by ``clot-fenicsx bench`` (docs/performance.md).
    "fieldsplit_gamg": {
        "ksp_type": "gmres",
        "ksp_pc_side": "right",
        "ksp_rtol": 1e-8,
        "ksp_atol": 1e-30,
        "ksp_max_it": 1000,
        "ksp_gmres_restart": 100,
        "pc_type": "fieldsplit",
        "pc_fieldsplit_type": "schur",
        "pc_fieldsplit_schur_fact_type": "lower",
        "pc_fieldsplit_schur_precondition": "selfp",
        "fieldsplit_u_ksp_type": "preonly",
        "fieldsplit_u_pc_type": "gamg",
        "fieldsplit_u_pc_gamg_threshold": 0.02,
        "fieldsplit_u_mg_levels_ksp_type": "chebyshev",
        "fieldsplit_u_mg_levels_pc_type": "jacobi",
        "fieldsplit_u_mg_levels_ksp_max_it": 3,
        "fieldsplit_pY_ksp_type": "preonly",
        "fieldsplit_pY_pc_type": "hypre",
        "fieldsplit_pY_pc_hypre_type": "boomeramg",
    },
}

#: Splits of the fieldsplit configurations: (split name, sub-spaces of the mixed space
#: (u, p, Ybar)). A split made of the vector sub-space 0 alone gets the rigid-body modes as
#: its near-null space.
FIELDSPLITS = {
    "fieldsplit_gamg": (("u", (0,)), ("pY", (1, 2))),
}


def fieldsplit_index_sets(W, splits) -> list:
    """[(name, PETSc.IS)] of the owned dofs (global numbers, sorted) of each split of the
    mixed space ``W``; ``splits = ((name, (sub-space indices)), ...)``. A split that is the
    vector sub-space 0 alone gets block size gdim (its components are consecutive) and the
    rigid-body modes as its near-null space (composed as "nearnullspace", which PETSc's
    fieldsplit hands to the split's matrix, e.g. for GAMG). Collective."""
    comm = W.mesh.comm
    imap = W.dofmap.index_map
    bs = W.dofmap.index_map_bs
    n_owned = imap.size_local * bs
    offset = imap.local_range[0] * bs
    out = []
    for name, subs in splits:
        subs = tuple(subs)
        maps = [np.asarray(W.sub(i).collapse()[1]) for i in subs]
        local = np.sort(np.concatenate([m[m < n_owned] for m in maps]))
        index_set = PETSc.IS().createGeneral((local + offset).astype(PETSc.IntType), comm=comm)
        if subs == (0,) and len(compat.value_shape(W.sub(0))) == 1:
            gdim = compat.value_shape(W.sub(0))[0]
            nodes = local.reshape(-1, gdim) if local.size % gdim == 0 else None
            blocked = nodes is not None and bool(np.all(np.diff(nodes, axis=1) == 1))
            if comm.allreduce(blocked, op=MPI.LAND):
                index_set.setBlockSize(gdim)
                index_set.compose("nearnullspace", _rigid_body_modes(W, maps[0], local, comm))
        out.append((name, index_set))
    return out


def _rigid_body_modes(W, collapsed_to_parent, owned_parent, comm):
    """Orthonormal rigid-body modes of the displacement sub-space on the dofs
    ``owned_parent`` (local numbers in W, sorted) as a PETSc NullSpace."""
    Vu = W.sub(0).collapse()[0]
    gdim = W.mesh.geometry.dim
    x = Vu.tabulate_dof_coordinates()
    where = np.empty(W.dofmap.index_map.size_local * W.dofmap.index_map_bs
                     + W.dofmap.index_map.num_ghosts * W.dofmap.index_map_bs, dtype=np.int64)
    where[collapsed_to_parent] = np.arange(collapsed_to_parent.size)
    j = where[owned_parent]
    node, comp = j // gdim, j % gdim
    X = x[node]
    modes = [(comp == k).astype(float) for k in range(gdim)]
    if gdim == 2:
        modes.append(np.where(comp == 0, -X[:, 1], X[:, 0]))
    else:
        for a, b in ((0, 1), (1, 2), (2, 0)):
            modes.append(np.where(comp == a, -X[:, b], np.where(comp == b, X[:, a], 0.0)))
    vecs = []
    for m in modes:
        v = PETSc.Vec().createMPI((owned_parent.size, PETSc.DECIDE), comm=comm)
        v.setArray(m)
        for q in vecs:  # Gram-Schmidt
            v.axpy(-v.dot(q), q)
        v.scale(1.0 / v.norm())
        vecs.append(v)
    return PETSc.NullSpace().create(vectors=vecs, comm=comm)


__all__ = ["FIELDSPLITS", "LINEAR_SOLVERS", "fieldsplit_index_sets"]
