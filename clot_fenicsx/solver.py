"""PETSc SNES wrapper for a residual/Jacobian pair of dolfinx forms.

* one options prefix per solver (the PETSc options database is global); the defaults are
  Newton with backtracking line search and MUMPS LU, and every option can be overridden
  through the prefix (``-clot_snes_linesearch_type basic`` ...) or the ``options`` dict;
* every solve checks the converged reason and raises ``SolverError`` on divergence, so a
  time loop can cut the step back;
* a NaN in the residual (e.g. ln J with J < 0) makes the line search back out instead of
  crashing the run.
"""

from __future__ import annotations

import logging
import time
import weakref
from dataclasses import dataclass, field

import numpy as np
from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc

from . import compat
from .linear_solvers import FIELDSPLITS, LINEAR_SOLVERS, fieldsplit_index_sets

log = logging.getLogger(__name__)

DEFAULT_OPTIONS = {
    "snes_type": "newtonls",
    "snes_linesearch_type": "bt",
    "snes_rtol": 1e-9,
    "snes_atol": 1e-11,
    "snes_stol": 0.0,
    "snes_max_it": 25,
    "ksp_type": "preonly",
    "pc_type": "lu",
    "pc_factor_mat_solver_type": "mumps",
}

#: configurations whose factorization is kept across Newton iterations (see "mumps_reuse")
REUSING = ("mumps_reuse",)
#: a linear solve on old factors of more GMRES iterations than this renews the factorization
#: for the next one. An iteration count, not a measured cost, so that every rank and every
#: rerun takes the same decisions (the same numbers on 1 and 2 ranks); at 50k-200k DOFs one
#: MUMPS factorization costs about as much as 10-15 GMRES iterations on its factors
#: (docs/performance.md)
REFRESH_ITERATIONS = 10
#: (window, factor): a Newton solve whose residual norm fell by less than 1 - factor (2 %)
#: over the last ``window`` iterations is stopped as stagnated (``SolverError``, reason
#: DIVERGED_DTOL) instead of running on to snes_max_it (docs/performance.md); None: off
STAGNATION = (4, 0.98)
#: PETSc's default divergence tolerance (||R|| > divtol ||R_0|| diverges)
DIVTOL = 1e4
#: an iteration on the factors of an earlier Jacobian (``NonlinearSolver.solve(stale=)``)
#: is kept only if it reduces the residual norm at least by this factor
STALE_CONTRACTION = 0.5

_REASONS = {v: k for k, v in vars(PETSc.SNES.ConvergedReason).items() if isinstance(v, int)}


class SolverError(RuntimeError):
    """A nonlinear solve did not converge (carries the PETSc converged reason)."""

    def __init__(self, message: str, reason: int = 0):
        super().__init__(message)
        self.reason = reason


@dataclass
class SolveTimings:
    residual: float = 0.0
    jacobian: float = 0.0
    linear_solve: float = 0.0
    residual_calls: int = 0
    jacobian_calls: int = 0
    factorizations: int = 0  # numeric LU factorizations (= jacobian_calls without reuse)

    def reset(self):
        self.residual = self.jacobian = self.linear_solve = 0.0
        self.residual_calls = self.jacobian_calls = self.factorizations = 0


@dataclass
class SolveResult:
    iterations: int
    reason: int
    residual_norms: list = field(default_factory=list)
    linear_iterations: int = 0  # Krylov iterations of all Newton iterations of the solve
    #: iterations on the factors of an earlier Jacobian (``solve(stale=)``), in ``iterations``
    stale_iterations: int = 0

    @property
    def reason_name(self) -> str:
        return _REASONS.get(self.reason, str(self.reason))


class NonlinearSolver:
    """Solve F(w) = 0 for the dolfinx Function ``w`` with Dirichlet conditions ``bcs``."""

    #: option name -> number of live solvers that wrote it into the global database; the
    #: names are deleted again when the last of them is destroyed or garbage-collected, so
    #: that the database (at most 512 entries in PETSc 3.18) does not fill up over many
    #: problems in one process
    _live: dict = {}

    def __init__(self, F, J, w, bcs, prefix="clot_", options=None, linear_solver="mumps",
                 name="coupled"):
        self.w = w
        self.bcs = bcs
        self.prefix = prefix
        self.L = compat.form(F, name=f"{name}_residual")
        self.a = compat.form(J, name=f"{name}_jacobian")
        self.b = fem_petsc.create_vector(self.L)
        self.A = fem_petsc.create_matrix(self.a)
        # with a reusing configuration the factorization is of P, a copy of an earlier A
        self.reuse = linear_solver in REUSING
        self.P = fem_petsc.create_matrix(self.a) if self.reuse else None
        self._refresh = True  # renew P (and so the factorization) at the next Jacobian
        self._fresh = False  # the last Jacobian's linear solve ran on fresh factors
        self._p_assembled = False  # P holds A's nonzero pattern (after its first renewal)
        self.x = self.b.duplicate()
        self._dx = self.b.duplicate()
        self._gap = self.b.duplicate()
        self._factored = False  # the KSP holds factors of an assembled Jacobian
        self.timings = SolveTimings()
        self._norms = []
        #: force scale of the convergence test (``set_reference``); 0: only atol/rtol
        self.reference = 0.0
        self.reference_tol = 0.0

        opts = dict(DEFAULT_OPTIONS)
        if linear_solver not in LINEAR_SOLVERS:
            raise ValueError(
                f"linear_solver = {linear_solver!r} is unknown; allowed: {sorted(LINEAR_SOLVERS)}"
            )
        opts.update(LINEAR_SOLVERS[linear_solver])
        opts.update(options or {})
        self.options = opts

        comm = w.function_space.mesh.comm
        self.snes = PETSc.SNES().create(comm)
        self.snes.setOptionsPrefix(prefix)
        db = PETSc.Options()
        mine = []
        for k, v in opts.items():
            # do not override what the user set on the command line for this prefix, but
            # do override what an earlier solver with the same prefix wrote
            name = prefix + k
            if not db.hasName(name) or name in NonlinearSolver._live:
                db[name] = v
                NonlinearSolver._live[name] = NonlinearSolver._live.get(name, 0) + 1
                mine.append(name)
        # PETSc reads some of them only at the first solve (PC set-up, MUMPS): keep them
        # while this solver lives
        self._release_options = weakref.finalize(self, _release_options, mine)
        self._release_options.atexit = False  # PETSc may be finalized by then
        self.snes.setFunction(self._residual, self.b)
        self.snes.setJacobian(self._jacobian, self.A, self.P if self.reuse else self.A)
        self.snes.setMonitor(self._monitor)
        self.stagnation = STAGNATION
        self.snes.setConvergenceTest(self._converged)
        self.snes.setFromOptions()
        self.snes.getKSP().setFromOptions()
        self._splits = []
        if linear_solver in FIELDSPLITS:
            self.set_fieldsplit(FIELDSPLITS[linear_solver])

    def set_fieldsplit(self, splits) -> None:
        """Hook for a PETSc fieldsplit preconditioner (``pc_type fieldsplit``): its index
        sets from sub-spaces of the mixed space, ``splits = ((name, (i, ...)), ...)``; options
        of each split go under ``<prefix>fieldsplit_<name>_``. Collective."""
        W = self.w.function_space
        self._splits = fieldsplit_index_sets(W, splits)
        self.snes.getKSP().getPC().setFieldSplitIS(*self._splits)

    @property
    def tolerances(self) -> tuple[float, float]:
        """(rtol, atol) of the SNES convergence test; atol includes the reference scale
        (``set_reference``): atol = max(snes_atol, reference_tol * reference)."""
        rtol, atol, _, _ = self.snes.getTolerances()
        return rtol, max(atol, self.reference_tol * self.reference)

    def set_reference(self, reference: float, tol: float) -> None:
        """Scale the absolute tolerance by a force of the problem: a solve also counts as
        converged once ||R|| <= tol * reference (e.g. reference = the largest reaction force
        carried so far, tol = 1e-8). Without it the absolute tolerance is a fixed number,
        too strict for a problem whose forces are large and too loose for one whose forces
        are tiny (docs/fracture.md, "Convergence test")."""
        if not (np.isfinite(reference) and reference >= 0 and tol >= 0):
            raise ValueError(f"reference = {reference}, tol = {tol}: both must be finite and >= 0")
        self.reference = float(reference)
        self.reference_tol = float(tol)

    # ------------------------------------------------------------------ callbacks
    def _sync(self, x):
        x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        x.copy(compat.petsc_vector(self.w))
        self.w.x.scatter_forward()

    def _residual(self, snes, x, b):
        t0 = time.perf_counter()
        self._sync(x)
        with b.localForm() as bl:
            bl.set(0.0)
        fem_petsc.assemble_vector(b, self.L)
        if self._bc_gap(x):
            compat.apply_lifting(b, [self.a], [self.bcs], x0=[x], alpha=-1.0)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        compat.set_bc(b, self.bcs, x, -1.0)
        self.timings.residual += time.perf_counter() - t0
        self.timings.residual_calls += 1

    def _bc_gap(self, x) -> bool:
        """Does ``x`` differ from the Dirichlet values anywhere (any rank)? If not, the
        lifting term A (g - x) of the residual is zero and is not assembled (it costs an
        assembly of the Jacobian's cells at the Dirichlet boundary)."""
        gap = self._gap
        with gap.localForm() as gl:
            gl.set(0.0)
        compat.set_bc(gap, self.bcs, x, 1.0)  # g - x on the Dirichlet dofs, 0 elsewhere
        return gap.norm(PETSc.NormType.NORM_INFINITY) > 0.0

    def _jacobian(self, snes, x, A, P):
        t0 = time.perf_counter()
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, self.a, bcs=self.bcs)
        A.assemble()
        self._factored = True  # the KSP set-up of this iteration factorizes it
        if not self.reuse:
            self.timings.factorizations += 1
        else:
            # factors of the current Jacobian for this iteration's linear solve? Yes when
            # the last solve on old factors needed more than REFRESH_ITERATIONS
            self._fresh = self._refresh or (
                not self._fresh and snes.getKSP().getIterationNumber() > REFRESH_ITERATIONS)
            if self._fresh:
                # P changes state, so the PC set-up of this iteration refactors it
                if not self._p_assembled:  # the first time: assemble P for A's pattern
                    P.zeroEntries()
                    fem_petsc.assemble_matrix(P, self.a, bcs=self.bcs)
                    P.assemble()
                    self._p_assembled = True
                else:
                    A.copy(P, structure=PETSc.Mat.Structure.SAME_NONZERO_PATTERN)
                self._refresh = False
                self.timings.factorizations += 1
        self.timings.jacobian += time.perf_counter() - t0
        self.timings.jacobian_calls += 1

    def _converged(self, snes, it, norms):
        """PETSc's default test (SNESConvergedDefault: NaN, atol, rtol x ||R_0||, stol,
        divtol) plus the stagnation stop (``self.stagnation``)."""
        xnorm, ynorm, fnorm = norms
        rtol, atol, stol, _ = snes.getTolerances()
        reason = PETSc.SNES.ConvergedReason
        if it == 0:
            self._ttol, self._rnorm0, self._history = fnorm * rtol, fnorm, []
        self._history.append(fnorm)
        if not np.isfinite(fnorm):
            return reason.DIVERGED_FNORM_NAN
        if fnorm < atol:
            return reason.CONVERGED_FNORM_ABS
        if it:
            if fnorm <= self._ttol:
                return reason.CONVERGED_FNORM_RELATIVE
            if ynorm < stol * xnorm:
                return reason.CONVERGED_SNORM_RELATIVE
            if fnorm > DIVTOL * self._rnorm0:
                return reason.DIVERGED_DTOL
            if self.stagnation is not None:
                window, factor = self.stagnation
                if it >= window and fnorm > factor * self._history[it - window]:
                    self._stagnated = True
                    return reason.DIVERGED_DTOL
        return reason.CONVERGED_ITERATING

    def _monitor(self, snes, it, norm):
        self._norms.append(float(norm))

    # ------------------------------------------------------------------ solve
    def solve(self, rtol: float | None = None, atol: float | None = None,
              stale: int = 0) -> SolveResult:
        """Newton solve from the current ``w``; raises SolverError unless converged.

        ``rtol``/``atol`` replace the SNES tolerances for this solve only (e.g. inexact
        intermediate passes of a staggered scheme). With a reusing configuration a linear
        solve that fails on old factors renews them, and Newton goes on from its last
        iterate towards the same (now absolute) tolerance. ``stale`` > 0: first up to that
        many iterations with the factors of the last Jacobian (no assembly, no
        factorization; each must reduce the residual by STALE_CONTRACTION), then Newton with
        fresh Jacobians if the tolerance is not met yet (``SolveResult.stale_iterations``)."""
        self._norms = []
        self._stagnated = False
        compat.petsc_vector(self.w).copy(self.x)
        saved = self.snes.getTolerances()
        floor = self.reference_tol * self.reference
        rtol_eff = saved[0] if rtol is None else rtol
        atol_eff = max(saved[1] if atol is None else atol, floor)
        t0 = time.perf_counter()
        res_before, jac_before = self.timings.residual, self.timings.jacobian
        its = linear_its = 0
        stale_its, done = 0, False
        if stale > 0 and self._factored and not self.reuse:
            stale_its, done, linear_its = self._stale_iterations(rtol_eff, atol_eff, stale)
            if not done:  # go on with fresh Jacobians towards the same absolute tolerance
                atol_eff, rtol_eff = max(atol_eff, rtol_eff * self._norms[0]), 0.0
                self._norms.pop()  # the SNES monitor reports the current norm again
        self.snes.setTolerances(rtol=rtol_eff, atol=atol_eff)
        reason = PETSc.SNES.ConvergedReason.CONVERGED_FNORM_ABS if done else 0
        try:
            while not done:
                self.snes.solve(None, self.x)
                its += self.snes.getIterationNumber()
                linear_its += self.snes.getLinearSolveIterations()
                reason = self.snes.getConvergedReason()
                if not (self.reuse and not self._fresh and its < saved[3] and reason
                        == PETSc.SNES.ConvergedReason.DIVERGED_LINEAR_SOLVE):
                    break
                # GMRES did not converge on old factors: renew them, go on from here
                self._refresh = True
                target = max(atol_eff, rtol_eff * self._norms[0])
                self._norms.pop()  # the monitor reports the current norm again
                self.snes.setTolerances(rtol=0.0, atol=target, max_it=saved[3] - its)
        finally:
            self.snes.setTolerances(rtol=saved[0], atol=saved[1], max_it=saved[3])
        elapsed = time.perf_counter() - t0
        # the linear solve is what remains after assembly
        self.timings.linear_solve += max(
            0.0,
            elapsed - (self.timings.residual - res_before) - (self.timings.jacobian - jac_before),
        )
        self._sync(self.x)
        result = SolveResult(its + stale_its, reason, list(self._norms), linear_its,
                             stale_its)
        if reason <= 0 or not np.all(np.isfinite(self._norms[-1:])):
            why = ""
            if self._stagnated:
                window, factor = self.stagnation
                why = (f" (stagnated: the residual fell by less than {1 - factor:.0%} over "
                       f"{window} iterations)")
            raise SolverError(
                f"SNES did not converge: reason {result.reason_name} ({reason}){why} after "
                f"{its} iterations, residual norms {['%.3e' % n for n in self._norms]}",
                reason,
            )
        return result

    def _stale_iterations(self, rtol, atol, max_its) -> tuple[int, bool, int]:
        """Newton-like iterations x <- x - J_old^-1 R(x) on the KSP's current factors (no
        line search). Each must reduce ||R|| by STALE_CONTRACTION, else it is undone and
        the iterations stop. Returns (iterations kept, converged to max(atol, rtol
        ||R_0||), Krylov iterations); ``self.x`` holds the last kept iterate, ``self._norms``
        its norms."""
        ksp, x, b, dx = self.snes.getKSP(), self.x, self.b, self._dx
        self._residual(None, x, b)
        norm = b.norm()
        self._norms.append(float(norm))
        target = max(atol, rtol * norm)
        kept = linear = 0
        while norm > target and kept < max_its:
            try:
                ksp.solve(b, dx)
            except PETSc.Error:  # e.g. a factorization that failed: fresh Newton decides
                break
            linear += ksp.getIterationNumber()
            if ksp.getConvergedReason() < 0:
                break
            x.axpy(-1.0, dx)
            self._residual(None, x, b)
            new = b.norm()
            if not (np.isfinite(new) and new <= STALE_CONTRACTION * norm):
                # undo: the fresh Newton iterations start from here (the SNES assembles
                # the residual there itself)
                x.axpy(1.0, dx)
                break
            norm = new
            self._norms.append(float(norm))
            kept += 1
        return kept, norm <= target, linear

    def current_residual(self) -> np.ndarray:
        """The residual the SNES sees (boundary conditions applied) at the current ``w``, as
        a copy of the local (owned) array."""
        compat.petsc_vector(self.w).copy(self.x)
        b = self.b.duplicate()
        self._residual(None, self.x, b)
        out = b.array.copy()
        b.destroy()
        return out

    def residual_vector(self):
        """Assemble the residual at the current ``w`` without boundary conditions (for
        reaction forces): returns a ghost-accumulated PETSc vector."""
        b = fem_petsc.create_vector(self.L)
        with b.localForm() as bl:
            bl.set(0.0)
        fem_petsc.assemble_vector(b, self.L)
        b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        return b

    def destroy(self):
        self._release_options()
        for _, index_set in self._splits:
            index_set.destroy()
        self.snes.destroy()
        self.A.destroy()
        if self.P is not None:
            self.P.destroy()
        self.b.destroy()
        self.x.destroy()
        self._dx.destroy()
        self._gap.destroy()


def _release_options(names) -> None:
    """Delete the option ``names`` a solver wrote, unless another live solver wrote them too.
    Local (no collective call): safe from a garbage-collection finalizer."""
    db = PETSc.Options()
    for name in names:
        left = NonlinearSolver._live.get(name, 0) - 1
        if left > 0:
            NonlinearSolver._live[name] = left
        else:
            NonlinearSolver._live.pop(name, None)
            db.delValue(name)


__all__ = ["NonlinearSolver", "SolverError", "SolveResult", "LINEAR_SOLVERS", "FIELDSPLITS",
           "fieldsplit_index_sets"]
