r"""Local return maps for one time step, vectorised over all quadrature points.

Every pointwise quantity is a compiled UFL expression of the constitutive module
(``fem.Expression``); numpy only does the local Newton algebra.  Order within one local
pass (the staggered scheme of ``simulation.py`` repeats SNES solve + pass until the
internal variables stop changing):

1. **damage** d = max(d_n, d_cri (1 - exp(-b <Ybar - 1>))) from the current Ybar
   (the same expression is used inside the forms, so d is consistent with the solve);
2. **viscous flow** (equ:evolution_equ_Be), exponential map: elastic predictor
   Be_tr = F_{n+1} Cv_n^{-1} F_{n+1}^T (= f Be_n f^T with the relative deformation gradient
   f = F_{n+1} F_n^{-1}), then the implicit corrector in principal elastic log-strains
   eps = ln(stretch) of Be_tr's eigenbasis,
       eps - eps_tr + (dt/phi) tau(eps) = 0,   tau_i = dW_neq/deps_i,
   solved by Newton with the Hessian d^2 W_neq/deps^2 (``ufl.diff`` with respect to the
   invariants I1e, Je and the chain rule to eps), started from the viscous correction of the
   last update;
   Be = Q diag(exp(2 eps)) Q^T, stored as Cv^{-1} = F^{-1} Be F^{-T};
3. **monomer stretch** (equ:evolution_equ_monomer_stretch_reduced_reduced), backward Euler
       lam - lam_n + (dt/H_fm) H(Lambda_0 - 1) dW/dlam(lam) = 0,  lam >= 1,
   by Newton with d^2W/dlam^2 from ``ufl.diff`` (stiff: time scale ~ ms), using the Be of
   step 2.  J_cp^e is lagged (taken from the start of the step) and held fixed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ufl

from .constitutive.protocol import MaterialState


class ReturnMapError(RuntimeError):
    pass


@dataclass
class ReturnMapStats:
    be_iterations: int = 0  # evaluations of the viscous-corrector expression
    lam_iterations: int = 0  # evaluations of the monomer-stretch expression
    change: float = 0.0

    @property
    def iterations(self) -> int:
        """Local Newton iterations of the pass (both updates)."""
        return self.be_iterations + self.lam_iterations


def _vec(*items):
    comps = []
    for it in items:
        shape = it.ufl_shape
        if shape == ():
            comps.append(it)
        elif len(shape) == 1:
            comps.extend(it[i] for i in range(shape[0]))
        else:
            comps.extend(it[i, j] for i in range(shape[0]) for j in range(shape[1]))
    return ufl.as_vector(comps)


# Tensors of all points in component-major layout: T[3 i + j] is the (n,) array of T_ij, so
# that entry-wise numpy operations run on contiguous arrays.
_OFF_BLOCK = (2, 5, 6, 7)  # (0, 2), (1, 2), (2, 0), (2, 1)


def _is_plane(*tensors) -> bool:
    """True when every 3x3 matrix (component-major) is block-diagonal: a 2x2 in-plane block
    and the out-of-plane entry, as F, Be and Cv^{-1} are exactly in plane strain."""
    return not any(np.any(T[k]) for T in tensors for k in _OFF_BLOCK)


def _point_major(T):
    """(n, 3, 3) from component-major (9, n)."""
    return np.ascontiguousarray(T.T).reshape(-1, 3, 3)


def _symmetric_eigen(B, plane: bool):
    """Eigenvalues (3, n) and eigenvectors of the symmetric parts of the 3x3 matrices B
    (component-major). ``plane``: the 2x2 blocks in closed form (several times faster than
    LAPACK one matrix at a time), the eigenvectors as ("plane", cos, sin) of the rotation;
    else numpy's eigh, the eigenvectors as (n, 3, 3) columns."""
    if not plane:
        A = _point_major(B)
        values, vectors = np.linalg.eigh(0.5 * (A + np.transpose(A, (0, 2, 1))))
        return np.ascontiguousarray(values.T), vectors
    a, b, c = B[0], 0.5 * (B[1] + B[3]), B[4]
    mean = 0.5 * (a + c)
    radius = np.hypot(0.5 * (a - c), b)
    theta = 0.5 * np.arctan2(2.0 * b, a - c)  # direction of the larger eigenvalue
    # columns (-sin, cos, 0), (cos, sin, 0), (0, 0, 1)
    return np.stack([mean - radius, mean + radius, B[8]]), ("plane", np.cos(theta),
                                                             np.sin(theta))


def _congruence(Finv, Q, e):
    """F^{-1} Q diag(e) Q^T F^{-T} at every point, (n, 3, 3) symmetric; F^{-1}
    component-major, Q from ``_symmetric_eigen``, e (3, n)."""
    if not isinstance(Q, tuple):
        G = _point_major(Finv) @ Q
        C = (G * e.T[:, None, :]) @ np.transpose(G, (0, 2, 1))
        return 0.5 * (C + np.transpose(C, (0, 2, 1)))
    _, cos, sin = Q
    f00, f01, f10, f11, f22 = Finv[0], Finv[1], Finv[3], Finv[4], Finv[8]
    g00, g01 = f01 * cos - f00 * sin, f00 * cos + f01 * sin  # G = F^{-1} Q
    g10, g11 = f11 * cos - f10 * sin, f10 * cos + f11 * sin
    e0, e1 = e[0], e[1]
    C = np.zeros((9, e.shape[1]))
    C[0] = g00 * g00 * e0 + g01 * g01 * e1
    C[1] = C[3] = g00 * g10 * e0 + g01 * g11 * e1
    C[4] = g10 * g10 * e0 + g11 * g11 * e1
    C[8] = f22 * f22 * e[2]
    return C.T.reshape(-1, 3, 3)


def _solve_symmetric3(A, r):
    """x (3, n) with A x = r at every point; A: {(i, j): (n,) arrays, i <= j} of a symmetric
    3x3 matrix per point, r (3, n) (Cramer's rule, vectorised)."""
    a00, a01, a02, a11, a12, a22 = (A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2])
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    c11 = a00 * a22 - a02 * a02
    c12 = a01 * a02 - a00 * a12
    c22 = a00 * a11 - a01 * a01
    det = a00 * c00 + a01 * c01 + a02 * c02
    r0, r1, r2 = r
    x = np.empty_like(r)
    x[0] = (c00 * r0 + c01 * r1 + c02 * r2) / det
    x[1] = (c01 * r0 + c11 * r1 + c12 * r2) / det
    x[2] = (c02 * r0 + c12 * r1 + c22 * r2) / det
    return x


def _number(value) -> float:
    """A model parameter as a float: a number, or the value of a ``fem.Constant`` (the
    parameters a material point takes as constants, ``MaterialPoint(tunable=...)``)."""
    from dolfinx import fem

    return float(value.value) if isinstance(value, fem.Constant) else float(value)


class ClotReturnMap:
    """Local update of (d, Cv^{-1}, lambda_fm) of a ``ClotModel`` at all points: the return
    map of ``ClotModel.make_return_map``. It asks the model's terms for their parameters
    (the fibrin network's viscosity phi, monomer viscosity H_fm and monomer number n), never
    the parameter set; ``dt`` is the time step of the forms, the same one the model's
    ``material_state`` was given."""

    def __init__(self, model, state, F, Ybar, dt, tol=1e-11, max_iterations=30, F_switch=None):
        self.model = model
        self.state = state
        self.dt = dt  # a dolfinx Constant (or anything with .value)
        self.tol = tol
        # a Newton correction below this ends the iteration without another evaluation: with
        # the exact (AD) Jacobian the next correction is ~ its square, < tol/100 or so
        self._quadratic_exit = 0.1 * tol**0.5
        self.max_iterations = max_iterations
        lay = state.layout
        cur, com = state.current, state.committed
        self._eps = lay.function((3,), "eps_trial")
        self._lam = lay.function((), "lam_trial")

        I1 = ufl.tr(F.T * F)
        J = ufl.det(F)
        # the compression switches at F_switch (the committed F_n of the forms), as in the forms
        Fs = F if F_switch is None else F_switch
        H_TCA, H_TC, H_unf = model.switches(ufl.tr(Fs.T * Fs), ufl.det(Fs), Fs)
        Lam0_sq = model.fibrin.rigid_stretch_sq(I1, J)
        J_cp_e = model.elastic_compaction_point(com["Cv_inv"])
        d_new = model.damage_from_driving_force(Ybar, com["d"], dt=dt)
        Be_tr = F * com["Cv_inv"] * F.T
        self._pre = lay.evaluator(_vec(ufl.inv(F), Be_tr, d_new, H_unf, Lam0_sq, J_cp_e))

        # viscous corrector: W_neq depends on the principal elastic log strains eps only
        # through I1e = sum exp(2 eps_i) and Je = exp(sum eps_i); its first and second
        # derivatives with respect to (I1e, Je) come from ufl.diff, and ``_neq_derivatives``
        # applies the chain rule to eps (exact, and ~3x cheaper to evaluate than
        # differentiating with respect to the vector eps: 5 outputs instead of 12)
        eps = self._eps
        I1e = ufl.variable(ufl.exp(2 * eps[0]) + ufl.exp(2 * eps[1]) + ufl.exp(2 * eps[2]))
        Je = ufl.variable(ufl.exp(eps[0] + eps[1] + eps[2]))
        W_neq = model.nonequilibrium_energy(I1e, Je, J, cur["lam_fm"], cur["d"], J_cp_e, H_TCA,
                                            H_TC)
        W_a, W_b = ufl.diff(W_neq, I1e), ufl.diff(W_neq, Je)
        self._neq = lay.evaluator(ufl.as_vector(
            [W_a, W_b, ufl.diff(W_a, I1e), ufl.diff(W_a, Je), ufl.diff(W_b, Je)]))
        self._eps_correction = None  # eps - eps_tr of the last update: the next initial guess

        # monomer stretch: W as a function of lambda_fm at the updated Be
        s = MaterialState(F=F, Cv_inv=cur["Cv_inv"], lam_fm=self._lam, d=cur["d"], J_cp_e=J_cp_e,
                          F_switch=F_switch)
        lv = ufl.variable(self._lam)
        W = model.energy(s, lam_fm=lv)
        gl = ufl.diff(W, lv)
        Kl = ufl.diff(gl, lv)
        I1e_cur = ufl.tr(F * cur["Cv_inv"] * F.T)
        Lam0e_sq = model.fibrin.swelling_stretch_sq(J) * I1e_cur / 3.0
        # breaking weight: where it is > 0 the fibrin energy is being handed over to the
        # residual solid, which has no monomers, so lambda_fm stays as it is (``update``)
        w_break = model.breaking_weight(cur["d"], H_TC) + 0.0 * J
        self._mono = lay.evaluator(_vec(gl, Kl, Lam0e_sq, w_break))
        self.stats = ReturnMapStats()

    def _global_max(self, a) -> float:
        """Max over all ranks (NaN counts as +inf), so every rank takes the same branch."""
        from mpi4py import MPI

        local = float(np.max(a, initial=0.0)) if a.size else 0.0
        if not np.isfinite(local):
            local = np.inf
        return self.state.layout.mesh.comm.allreduce(local, op=MPI.MAX)

    def _viscous_corrector(self, eps, eps_tr, c, log_Jcp):
        """Newton on r(eps) = eps - eps_tr + c g(eps) = 0 from ``eps``, where g = dW_neq/deps
        (principal elastic log strains), by the chain rule over (I1e, Je), b_i = exp(2 eps_i):
            g_i  = 2 b_i W_a + Je W_b
            dg_i/deps_j = 4 b_i b_j W_aa + 2 Je (b_i + b_j) W_ab + Je^2 W_bb + Je W_b
                          + 4 b_i W_a delta_ij
        eps, eps_tr: (3, n); log_Jcp: ln J_cp^e per point, the barrier the steps keep Je
        above. Returns (eps, evaluations), or (None, evaluations) if it does not converge
        (the same on every rank)."""
        lay = self.state.layout
        for it in range(1, self.max_iterations + 1):
            lay.set(self._eps, (3,), eps.T)
            W_a, W_b, W_aa, W_ab, W_bb = np.ascontiguousarray(self._neq().T)
            b2 = 2.0 * np.exp(2.0 * eps)  # 2 b_i
            Je = np.exp(eps[0] + eps[1] + eps[2])
            JWb = Je * W_b
            r = eps - eps_tr + c * (b2 * W_a + JWb)
            res = self._global_max(np.abs(r))
            if res < self.tol:
                return eps, it
            if not np.isfinite(res):
                return None, it
            # A = I + c dg/deps (symmetric), six distinct entries per point
            cW_aa, cJW_ab, cC = c * W_aa, c * Je * W_ab, c * (Je * Je * W_bb + JWb)
            A = {}
            for i in range(3):
                for j in range(i, 3):
                    a = cW_aa * b2[i] * b2[j] + cJW_ab * (b2[i] + b2[j]) + cC
                    if i == j:
                        a = a + 1.0 + 2.0 * c * b2[i] * W_a
                    A[i, j] = a
            step = _solve_symmetric3(A, r)
            # keep Je above the elastic compaction point J_cp^e: the barrier xi^e is infinite
            # there, and beyond it W_neq is undefined while its derivatives stay finite, so an
            # undamped step can converge to a spurious root with Je < J_cp^e (seen after a
            # cut-back, starting from the correction of the failed attempt). Halve the step
            # at the points it would carry past halfway to the barrier.
            gap = (eps[0] + eps[1] + eps[2]) - log_Jcp
            for _ in range(60):
                over = (step[0] + step[1] + step[2]) > 0.5 * gap
                if not np.any(over):
                    break
                step = np.where(over, 0.5 * step, step)
            eps = eps - step
            # quadratic convergence: the next residual would be ~ |step|^2 < tol
            if self._global_max(np.abs(step)) < self._quadratic_exit:
                return eps, it
        return None, self.max_iterations

    # ------------------------------------------------------------------
    def update(self) -> ReturnMapStats:
        """One local pass; returns stats with the max change of the internal variables."""
        st = self.state
        dt = float(self.dt.value)
        old = {k: st.get(k) for k in ("Cv_inv", "lam_fm", "d")}

        pre = np.ascontiguousarray(self._pre().T)  # component-major
        Finv, Be_tr = pre[0:9], pre[9:18]
        d_new, H_unf, Lam0_sq, J_cp_e = pre[18], pre[19], pre[20], pre[21]
        st.set("d", d_new)
        Cv_inv, it_be = self._viscous_update(Finv, Be_tr, dt, np.log(J_cp_e))
        st.set("Cv_inv", Cv_inv)
        lam, it_l = self._monomer_update(old["lam_fm"], H_unf > 0.5, Lam0_sq, dt)
        st.set("lam_fm", lam)

        new = {"Cv_inv": Cv_inv, "lam_fm": lam, "d": d_new}
        change = self._global_max(np.array([np.max(np.abs(new[k] - v), initial=0.0)
                                             for k, v in old.items()]))
        self.stats = ReturnMapStats(it_be, it_l, change)
        return self.stats

    def _viscous_update(self, Finv, Be_tr, dt, log_Jcp):
        """The viscous corrector (exponential map) from the elastic trial ``Be_tr``: the new
        Cv^{-1} (rejected if beyond the compaction point) and the iterations it took.
        ``log_Jcp``: ln J_cp^e per point (the lagged elastic compaction point), which the
        elastic volume ratio Je must stay above."""
        b_tr, Q = _symmetric_eigen(Be_tr, _is_plane(Finv, Be_tr))
        bad = np.any(b_tr <= 0.0) or not np.all(np.isfinite(b_tr))
        if self._global_max(np.array([1.0 if bad else 0.0])) > 0.0:
            raise ReturnMapError("elastic trial tensor Be_tr is not positive definite")
        eps_tr = 0.5 * np.log(b_tr)
        gap_tr = eps_tr.sum(axis=0) - log_Jcp  # ln(Je_tr / J_cp^e) = ln(J / n_0S)
        if self._global_max(np.array([1.0 if np.any(gap_tr <= 0.0) else 0.0])) > 0.0:
            ratio = float(np.exp(np.min(gap_tr, initial=np.inf)))
            raise ReturnMapError(
                f"elastic trial volume ratio Je at or below the elastic compaction point "
                f"J_cp^e (min Je/J_cp^e here = {ratio:.6g}): the deformation has "
                f"J <= J_cp = n_0S")
        c = dt / _number(self.model.fibrin.phi)
        # initial guess: the viscous correction of the last update (the previous staggered
        # pass or step), which is much closer than the elastic predictor; if Newton fails
        # from there, it starts again from the predictor
        guesses = [eps_tr]
        corr = self._eps_correction
        if corr is not None and corr.shape == eps_tr.shape and np.all(np.isfinite(corr)):
            guess = eps_tr + corr
            # beyond the compaction point the barrier's derivatives are finite but
            # meaningless (its logarithm is not): start such points from the trial
            infeasible = guess.sum(axis=0) <= log_Jcp
            guesses.insert(0, np.where(infeasible, eps_tr, guess))
        for guess in guesses:
            eps, it_be = self._viscous_corrector(guess, eps_tr, c, log_Jcp)
            if eps is not None:
                break
        else:
            raise ReturnMapError(
                f"viscous corrector did not converge in {self.max_iterations} iterations")
        self._eps_correction = eps - eps_tr
        # Cv^{-1} = F^{-1} Be F^{-T},  Be = Q diag(exp(2 eps)) Q^T
        Cv_inv = _congruence(Finv, Q, np.exp(2.0 * eps))
        # the intermediate configuration must lie above the compaction point, J_v > n_0S
        # (J_cp^e = n_0S/J_v < 1, else xi^e is undefined): reject, never store, such a state
        J_v = 1.0 / np.sqrt(np.linalg.det(Cv_inv))
        if self._global_max(np.array([np.max(self.model.n_0S / J_v, initial=0.0)])) >= 1.0:
            worst = float(np.min(J_v)) if J_v.size else float("nan")
            raise ReturnMapError(
                f"viscous volume change J_v = {worst:.6g} <= n_0S = {self.model.n_0S:g}: the "
                f"intermediate configuration is beyond the compaction point "
                f"(J_cp^e = n_0S/J_v >= 1)")
        return Cv_inv, it_be

    def _monomer_update(self, lam_old, unfolding, Lam0_sq, dt):
        """Backward Euler for the monomer stretch lambda_fm at the points where fibres unfold
        (``unfolding``), bounded below by 1 and by the locking stretch; returns the new
        lambda_fm and the Newton iterations."""
        st, lay, fibrin = self.state, self.state.layout, self.model.fibrin
        lam_n = st.get("lam_fm", committed=True)
        lam = np.maximum(lam_old, 1.0)
        cl = dt / _number(fibrin.H_fm)
        sqrt_n = fibrin.n_monomer**0.5
        for it_l in range(1, self.max_iterations + 1):
            lay.set(self._lam, (), lam)
            out = self._mono()
            gl, Kl, Lam0e_sq, w_break = out[:, 0], out[:, 1], out[:, 2], out[:, 3]
            # breaking points (breaking weight > 0: handing their energy over to the residual
            # solid) no longer unfold: lambda_fm is frozen (an unfolding point near locking
            # softens, stretches further and unfolds again, pass after pass; their chains
            # cannot lock, see ``chain_entropy_extended``)
            frozen = w_break > 0.0
            active = unfolding & ~frozen
            # lower bound: 1, and the entropic stretches below the locking stretch sqrt(n)
            lam_lock = np.sqrt(np.maximum(Lam0_sq, Lam0e_sq)) / (0.999 * sqrt_n)
            lower = np.where(frozen, 1.0, np.maximum(lam_lock, 1.0))
            r = np.where(active, lam - lam_n + cl * gl, lam - np.maximum(lam_n, 1.0))
            at_bound = (lam <= lower) & (r > 0.0)
            r = np.where(at_bound, 0.0, r)
            jac = np.where(active, 1.0 + cl * Kl, 1.0)
            jac = np.where(jac > 1e-12, jac, 1.0)
            # Converged when the Newton correction is below tol. Not |r| < tol: r carries the
            # round-off of (dt/H_fm) dW/dlam, which exceeds 1e-11 in the stiff limit
            # (dt/H_fm ~ 1e3, monomer stiffness ~ 1e2 MPa), so |r| may never get there.
            step = r / jac
            size = self._global_max(np.abs(step))
            if size < self.tol:
                return lam, it_l
            newton = lam - step
            lam = np.maximum(newton, lower)
            # quadratic convergence: the next correction would be ~ size^2 < tol, so stop
            # without evaluating again (unless a bound cut this step somewhere)
            if size < self._quadratic_exit and self._global_max(np.abs(lam - newton)) == 0.0:
                return lam, it_l
        raise ReturnMapError(
            f"monomer-stretch update did not converge in {self.max_iterations} iterations")
