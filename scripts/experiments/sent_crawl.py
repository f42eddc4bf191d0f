"""Research script, not part of the package: the paper-resolution single-edge crawl.

Runs the high-fibrin case (FIBRIN=low / middle for the others) of ``clot-fenicsx demo
sent-fibrin`` (paper resolution, to separation) alone, with checkpoints, and patches in the
candidates that docs/fracture.md ("The single-edge specimen at the paper's resolution") reports
on. Run on 2 ranks from the repository root (or serially: a checkpoint resumes only on the
number of ranks that wrote it), e.g. from rest to a checkpoint near the crawl, then a candidate
from a copy:

    mpirun -n 2 .venv/bin/python scripts/experiments/sent_crawl.py          # OUT=out/crawl
    cp -r out/crawl out/erode
    OUT=out/erode RESUME=1 ANY_PARAMETERS=1 ERODE_WEIGHT=0.5 mpirun -n 2 ...

Environment: OUT (folder), RESUME=1 (continue from OUT's checkpoint), ANY_PARAMETERS=1
(accept a checkpoint written with other parameters), PARAMS="name=value,..." (parameter
overrides), PETSC="option=value,..." (solver options), MESH="h_min=0.1,..." (mesh options of
meshes.build("single_edge_crack", resolution="paper")), QUICK=1 (the quick demo's settings and
mesh instead of the paper-resolution ones), SEPARATE=1 (run every fibrin content to
separation, as the paper-resolution demo does; the quick demo runs only low fibrin so far),
CHECKPOINT_MINUTES (default 5); STOP_DROP=f (stop once the force is the fraction f below its
maximum instead of at separation: how a parameter moves the peak and u_c); at the end it
writes the case's summary to OUT/summary.json;
DEMO_FINGERPRINT=1 (write checkpoints with the demo's fingerprint, so that
`clot-fenicsx demo sent-fibrin --crack-h-min H --resume` continues the case: give the demo's
levels and mesh; ANY_PARAMETERS=1 once to convert a checkpoint written without it);
LEVELS="10,15,..." (snapshot levels in mm; default: the demo's for low fibrin, none else);
FD_CHECK=n (at the first n stalled Newton solves, a flat residual plateau, compare the residual
along the Newton direction with its linearization per field: is the Jacobian consistent);
candidates: STEP_LIMIT=a (shorten each node's Newton update to a h of its smallest adjacent
cell), YBAR_LIMIT=b (clip the Ybar updates to +-b), P_LIMIT=c (clip the pressure updates to +-c
MPa), PERM_CAP=J_c (the permeability k(J) taken at the smoothed min(J, J_c), J / (1 +
(J/J_c)^4)^(1/4): an opened cell's k stops growing like J^2.2; now the package's parameter
permeability_cap, so PARAMS=permeability_cap=J_c gives the same), LAGGED_LENGTH=1 (the nonlocal
length l^2 = c_d0/beta_d t(d~) at the committed damage d_n, not d(Ybar)), LAGGED_HANDOVER=1
(the nonlocal source's breaking weight at the committed damage), ERODE_WEIGHT=w (hold the
displacement dofs whose cells all have breaking weight >= w at every point), HOLD_P=w (p = 0
at the pressure dofs of every cell whose points all have breaking weight >= w: a drained
crack), CELL_CONVEX=J_s (the cells' volumetric term continued beyond its inflection, or
J_s if > 0, by its tangent line: convex, so opened cells stay elliptic), STALL_ACCEPT="a,b,c"
(accept a stagnated Newton solve whose u residual is <= a times the reference force, p rows'
volume defect <= b of each node's volume, Ybar rows' defect <= c max |Ybar|),
HOLD_YBAR=w (Ybar held at the dofs whose cells all have weight >= w); REPORT_HELD=1 (after
each accepted step, print the y-force the held dofs carry against the pin's);
RESIDUAL_RAMP="f,c" (the residual solid's moduli scaled by a factor that starts at 1 and is
multiplied by f after each accepted step, down to c: does the force of an opened crack
scale with them); NAN_CAPTURE=n
(print the points whose driving force is NaN at the first n NaN residuals after t = 54.03 s).
Stop it by signalling the ranks, not mpirun: pkill -TERM -f "^.venv/bin/python scripts/exp".
"""

import dataclasses
import logging
import os

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from clot_fenicsx import compat, driver, simulation
from clot_fenicsx import solver as solver_module
from clot_fenicsx.checkpoint import CheckpointPolicy, Interrupted
from clot_fenicsx.studies import sent

env = os.environ.get
COMM = MPI.COMM_WORLD
logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(message)s")


def pairs(text):
    return [kv.split("=", 1) for kv in filter(None, (text or "").split(","))]


def value(v):
    return {"True": True, "False": False}.get(v, float(v) if v[:1].isdigit() else v)


def make_case():
    cfg = sent.settings(env("QUICK") == "1")
    if env("MESH") is not None:
        cfg["mesh"] = {k: value(v) for k, v in pairs(env("MESH"))}
    cfg["softening_control"] = True
    if env("SEPARATE") == "1":  # every fibrin content to separation (else quick: low only)
        cfg["separated"] = tuple(name for name, _ in sent.FIBRIN)
    # the demo's case (to separation; snapshot levels for low fibrin only); LEVELS replaces
    # the levels: on a resume pass only those above the checkpoint's u_y, or the first step
    # after it takes the levels below
    case = sent.fibrin_case(env("FIBRIN", "high"), cfg)
    if env("LEVELS") is not None:
        case = dataclasses.replace(case, snapshots=tuple(
            float(v) for v in filter(None, env("LEVELS").split(","))))
    if env("STOP_DROP") is not None:  # a peak study: stop at this force drop, not separation
        case = dataclasses.replace(case, stop_drop=float(env("STOP_DROP")),
                                   stop_at_separation=False)
    over = {k: value(v) for k, v in pairs(env("PARAMS"))}
    petsc = dict(case.petsc_options or {}, **dict(pairs(env("PETSC"))))
    return dataclasses.replace(case, params=case.params.replace(**over), petsc_options=petsc)


def after_build(hook):
    """Call ``hook(problem)`` once the case's problem is built."""
    build = driver.CaseRun._build

    def patched(self):
        build(self)
        hook(self.problem)
    driver.CaseRun._build = patched


def step_limiter(pb, alpha, ybar_limit, p_limit=0.0):
    """A line-search pre-check: each displacement node's update at most alpha h."""
    W, msh = pb.W, pb.mesh
    tdim = msh.topology.dim
    im = msh.topology.index_map(tdim)
    ncell = im.size_local + im.num_ghosts
    g = compat.geometry_dofmap(msh)[:ncell, :3]
    X = msh.geometry.x[:, :2]
    h = np.maximum.reduce([np.linalg.norm(X[g[:, i]] - X[g[:, j]], axis=1)
                           for i, j in ((0, 1), (1, 2), (0, 2))])
    n_owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
    ix, iy = compat.cell_dofs(W.sub(0).sub(0)), compat.cell_dofs(W.sub(0).sub(1))
    h_dof = np.full(len(pb.w.x.array), np.inf)
    np.minimum.at(h_dof, ix.ravel(), np.repeat(h, ix.shape[1]))
    nodes = np.unique(np.stack([ix.ravel(), iy.ravel()], axis=1), axis=0)
    nodes = nodes[(nodes[:, 0] < n_owned) & (nodes[:, 1] < n_owned)]
    limit = alpha * h_dof[nodes[:, 0]]
    ydofs = np.unique(compat.cell_dofs(W.sub(2)).ravel())
    ydofs = ydofs[ydofs < n_owned]
    pdofs = np.unique(compat.cell_dofs(W.sub(1)).ravel())
    pdofs = pdofs[pdofs < n_owned]

    def precheck(x, y, *args):  # PETSc steps to x - lambda y
        a = y.array
        if alpha > 0:
            f = np.minimum(1.0, limit / np.maximum(np.hypot(a[nodes[:, 0]], a[nodes[:, 1]]),
                                                   1e-300))
            a[nodes[:, 0]] *= f
            a[nodes[:, 1]] *= f
        if ybar_limit > 0:
            a[ydofs] = np.clip(a[ydofs], -ybar_limit, ybar_limit)
        if p_limit > 0:
            a[pdofs] = np.clip(a[pdofs], -p_limit, p_limit)
        return True
    pb.solver.snes.setLineSearchPreCheck(precheck)


def lagged_length():
    """ClotModel.regularization evaluated at the committed damage inside the forms."""
    from clot_fenicsx import forms

    residual = forms.CoupledForms._nonlocal_residual

    def patched(self, s, J, Cinv):
        regularization = self.model.regularization
        self.model.regularization = lambda d: regularization(s.d_switch)
        try:
            return residual(self, s, J, Cinv)
        finally:
            del self.model.regularization
    forms.CoupledForms._nonlocal_residual = patched


def lagged_handover():
    """ClotModel.nonlocal_source with its breaking weight at the committed damage d_n."""
    from clot_fenicsx.constitutive import clot

    source = clot.ClotModel.nonlocal_source

    def patched(self, s, guard):
        # shadow the method on the instance while the source is built, then restore it
        self.breaking_weight_of = lambda st: self.breaking_weight(st.d_switch,
                                                                  self.switches_of(st)[1])
        try:
            return source(self, s, guard)
        finally:
            del self.breaking_weight_of
    clot.ClotModel.nonlocal_source = patched


def _weakest_weight(pb):
    """Per local cell (ghosts included, 0 there) the smallest breaking weight of its points."""
    lay, W = pb.state.layout, pb.W
    nq, nco = lay.points_per_cell, lay.num_owned_cells
    d = pb.state.get("d", committed=True)[: nco * nq].reshape(nco, nq)
    im = W.mesh.topology.index_map(W.mesh.topology.dim)
    wmin = np.zeros(im.size_local + im.num_ghosts)
    wmin[np.asarray(lay.cells)[:nco]] = pb.model.damage.breaking_weight(d, 1.0).min(axis=1)
    return wmin


def _dofs_among(subs, wmin, weight, n):
    """The dofs of the sub-spaces ``subs`` whose cells all have wmin >= weight."""
    intact, inside = np.zeros(n, np.int64), np.zeros(n, bool)
    for sub in subs:
        dofs = compat.cell_dofs(sub)[: wmin.size]
        np.add.at(intact, dofs[wmin < weight].ravel(), 1)
        inside[dofs[wmin >= weight].ravel()] = True
    return np.flatnonzero(inside & (intact == 0))


def _holder(label, pick):
    """After each accepted step hold the dofs ``pick(pb, wmin, n)`` returns, as (dofs,
    values or None for their current values) pairs, by one Dirichlet condition. A resumed run
    holds them before its first step too (from the checkpoint's state), so that the dofs held
    when the checkpoint was written are not released for one step."""
    held = {"g": None, "dofs": np.zeros(0, np.int32), "bc": None}
    accept = simulation.Simulation.accept
    try_step = simulation.Simulation.try_step

    def hold(pb, step):
        W, n = pb.W, len(pb.w.x.array)
        n_owned = W.dofmap.index_map.size_local * W.dofmap.index_map_bs
        if held["g"] is None:
            held["g"] = fem.Function(W)
        total_new = 0
        for dofs, value in pick(pb, _weakest_weight(pb), n):
            new = np.setdiff1d(dofs[dofs < n_owned], held["dofs"]).astype(np.int32)
            held["g"].x.array[new] = pb.w.x.array[new] if value is None else value
            held["dofs"] = np.union1d(held["dofs"], new).astype(np.int32)
            total_new += len(new)
        if COMM.allreduce(total_new):
            if held["bc"] is not None:
                pb.solver.bcs.remove(held["bc"])
            held["bc"] = fem.dirichletbc(held["g"], held["dofs"])
            pb.solver.bcs.append(held["bc"])
            total = COMM.allreduce(len(held["dofs"]))
            if COMM.rank == 0:
                print(f"{label}: step {step}, {total} dofs held", flush=True)
        if env("REPORT_HELD") == "1":
            _report_held(pb, held["dofs"], step, label)

    def patched_accept(self, *args, **kwargs):
        rec = accept(self, *args, **kwargs)
        hold(self.problem, args[0])
        return rec

    def patched_try_step(self, *args, **kwargs):
        if held["g"] is None:  # the first step of this process: hold from the start state
            hold(self.problem, "start")
        return try_step(self, *args, **kwargs)
    simulation.Simulation.accept = patched_accept
    simulation.Simulation.try_step = patched_try_step


def _report_held(pb, held, step, label):
    """The y-force the held dofs carry (the residual there, summed: what the anchors add to
    the specimen) and the number of held y-dofs, against the load pin's reaction."""
    b = pb.solver.residual_vector()
    n_owned = pb.W.dofmap.index_map.size_local * pb.W.dofmap.index_map_bs
    _, ymap = pb.W.sub(0).sub(1).collapse()
    ydofs = np.intersect1d(np.asarray(ymap), held[held < n_owned])
    f_held = COMM.allreduce(float(b.array[ydofs].sum()) if ydofs.size else 0.0) * pb.thickness
    n_y = COMM.allreduce(int(ydofs.size))
    b.destroy()
    if COMM.rank == 0:
        print(f"{label}: step {step}, held y-dofs {n_y}, their y-force {f_held:.6e} N, "
              f"pin reaction {pb.reaction_force():.6e} N", flush=True)


def erosion(weight):
    """After each accepted step hold the displacement dofs among broken cells."""
    def pick(pb, wmin, n):
        return [(_dofs_among((pb.W.sub(0).sub(0), pb.W.sub(0).sub(1)), wmin, weight, n), None)]
    _holder("erosion", pick)


def crack_hold(p_weight, ybar_weight):
    """After each accepted step: p = 0 at every pressure dof of a cell whose points all have
    breaking weight >= p_weight (the opened crack is drained to the notch's ambient
    pressure); Ybar held at its value at the dofs whose cells all have breaking weight >=
    ybar_weight (a broken point's damage is at d_cri: its Ybar drives nothing)."""
    def pick(pb, wmin, n):
        out = []
        if p_weight > 0:
            dofs = compat.cell_dofs(pb.W.sub(1))[: wmin.size]
            out.append((np.unique(dofs[wmin >= p_weight].ravel()), 0.0))
        if ybar_weight > 0:
            out.append((_dofs_among((pb.W.sub(2),), wmin, ybar_weight, n), None))
        return out
    _holder("crack hold", pick)


def stall_accept(spec):
    """Accept a Newton solve that stagnates once every field's residual is within its own
    scale: u rows (forces) ||R_u|| <= a * reference force; p rows (volume balance per step)
    max_i |R_i| / m_i <= b (a volume defect relative to the node's volume m_i = int q_i);
    Ybar rows max_i |R_i| / m_i <= c * max |Ybar|. ``spec`` = "a,b,c"."""
    from petsc4py import PETSc

    a, b, c = (float(v) for v in spec.split(","))
    solve = solver_module.NonlinearSolver.solve
    cache = {}

    def patched(self, *args, **kwargs):
        try:
            return solve(self, *args, **kwargs)
        except solver_module.SolverError:
            norms = self._norms
            if not (norms and np.all(np.isfinite(norms))):
                raise
            W = self.w.function_space
            if "maps" not in cache:
                v, q, z = ufl.TestFunctions(W)
                mass = compat.form((v[0] + v[1] + q + z) * ufl.dx(W.mesh))
                import dolfinx.fem.petsc as fem_petsc
                m = fem_petsc.assemble_vector(mass)
                m.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
                n = m.getLocalSize()
                maps = []
                for i in range(3):
                    mi = np.asarray(W.sub(i).collapse()[1])
                    maps.append(mi[mi < n])
                cache.update(maps=maps, m=m.array.copy(), count=0)
            r = self.current_residual()
            maps, m = cache["maps"], cache["m"]
            ru = np.sqrt(COMM.allreduce(float(np.sum(r[maps[0]] ** 2))))
            rp = COMM.allreduce(float(np.max(np.abs(r[maps[1]]) / m[maps[1]], initial=0)),
                                op=MPI.MAX)
            ry = COMM.allreduce(float(np.max(np.abs(r[maps[2]]) / m[maps[2]], initial=0)),
                                op=MPI.MAX)
            ybar = COMM.allreduce(float(np.max(np.abs(self.w.x.array[maps[2]]), initial=0)),
                                  op=MPI.MAX)
            ok = ru <= a * self.reference and rp <= b and ry <= c * ybar
            if COMM.rank == 0:
                print(f"stalled solve: |R_u| = {ru:.2e} (<= {a * self.reference:.2e}), "
                      f"p defect {rp:.2e} (<= {b:.0e}), Ybar defect {ry:.2e} "
                      f"(<= {c * ybar:.2e}): {'accepted' if ok else 'rejected'}", flush=True)
            if not ok:
                raise
            cache["count"] += 1
            return solver_module.SolveResult(len(norms) - 1, 2, list(norms), 0)
    solver_module.NonlinearSolver.solve = patched


def cell_convex(J_s):
    """The blood cells' volumetric term continued beyond its inflection J_i (J ~ 2.4, where
    ln^2 J / 2 + xi stops being convex) as its tangent line: convex (a constant pressure
    beyond J_i instead of one that falls to 0), so opened cells stay elliptic. ``J_s`` > 0
    replaces J_i."""
    from clot_fenicsx.constitutive import cells, compaction

    original, N = compaction.cell_volumetric, compaction.NUMPY

    def second(J, J_cp):
        return (1 - np.log(J)) / J ** 2 + compaction.compaction_xi_derivatives(J, J_cp, N)[1]

    def continued(J, J_cp, lambda_l, m=N):
        lo, hi = 1.0, np.e
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if second(mid, J_cp) > 0 else (lo, mid)
        Js = J_s if J_s > 0 else lo
        lam = compaction.compaction_lame(lambda_l, J_cp)
        u0 = 0.5 * np.log(Js) ** 2 + compaction.compaction_xi(Js, J_cp, N)
        u1 = np.log(Js) / Js + compaction.compaction_xi_derivatives(Js, J_cp, N)[0]
        return m.where_lt(J, Js, original(J, J_cp, lambda_l, m), lam * (u0 + u1 * (J - Js)))
    cells.cell_volumetric = continued


def nan_capture(count, problem_box):
    residual = solver_module.NonlinearSolver._residual
    seen = {"n": 0, "values": None}

    def patched(self, snes, x, b):
        residual(self, snes, x, b)
        pb = problem_box.get("pb")
        bad = COMM.allreduce(int(not np.all(np.isfinite(b.array))), op=MPI.MAX)
        if not bad or pb is None or seen["n"] >= count or float(pb.forms.t.value) < 54.03:
            return
        seen["n"] += 1
        f, m = pb.forms, pb.model
        if seen["values"] is None:
            zero = 0.0 * f.J
            seen["values"] = pb.layout.evaluator(ufl.as_vector(
                [f.J, f.Y_local + zero, f.material.d + zero,
                 m.breaking_weight_of(f.material) + zero, ufl.tr(f.F.T * f.F)]))
            seen["x"] = pb.layout.evaluator(ufl.SpatialCoordinate(pb.mesh))
        n = pb.layout.num_owned_cells * pb.layout.points_per_cell
        v, X = seen["values"]()[:n], seen["x"]()[:n]
        nan = np.flatnonzero(~np.isfinite(v[:, 1]))
        rows = COMM.gather([(*X[i, :2], *v[i]) for i in nan[:50]], root=0)
        if COMM.rank == 0:
            print(f"NaN residual at t = {float(f.t.value):.6f} s, dt = {float(f.dt.value):.3g} s",
                  flush=True)
            for r in sorted((r for rr in rows for r in rr), key=lambda r: r[2])[:12]:
                print(f"  x = ({r[0]:.4f}, {r[1]:.4f}) J = {r[2]:.4g} Y = {r[3]} "
                      f"d/d_cri = {r[4] / m.critical_damage:.5f} w = {r[5]:.3f} I1 = {r[6]:.4g}",
                      flush=True)
    solver_module.NonlinearSolver._residual = patched


def fd_check(count):
    """At the last iterate of the first ``count`` failed Newton solves, compare the residual
    along the Newton direction dx with its linearization: m(eps) = R(x + eps dx) -
    (1 - eps) R(x). A consistent Jacobian gives |m| / eps -> 0 as eps -> 0; print |m| / eps
    per field (u, p, Ybar) and where it is largest. Serial only."""
    from petsc4py import PETSc

    solve = solver_module.NonlinearSolver.solve
    seen = {"n": 0}

    def patched(self, *args, **kwargs):
        try:
            return solve(self, *args, **kwargs)
        except solver_module.SolverError:
            norms = self._norms
            flat = (len(norms) >= 5 and np.all(np.isfinite(norms))
                    and abs(norms[-1] - norms[-3]) <= 1e-3 * norms[-1])
            if flat and seen["n"] < count:  # the stall: a plateau no Newton step reduces
                seen["n"] += 1
                _fd_report(self, PETSc)
            raise
    solver_module.NonlinearSolver.solve = patched


def _fd_report(s, PETSc):
    W = s.w.function_space
    x0 = s.x.copy()
    r0 = s.b.duplicate()
    s._residual(None, x0, r0)
    A = s.A.duplicate()
    s._jacobian(None, x0, A, A)
    ksp = PETSc.KSP().create(COMM)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    dx = r0.duplicate()
    ksp.solve(-r0, dx)
    maps, coords = [], np.zeros((r0.getLocalSize() + 100000, 3))
    for i in range(3):
        Vi, mi = W.sub(i).collapse()
        mi = np.asarray(mi)
        bs = Vi.dofmap.index_map_bs
        coords[mi] = Vi.tabulate_dof_coordinates()[np.arange(len(mi)) // bs]
        maps.append(mi[mi < r0.getLocalSize()])
    n0 = r0.norm()
    print(f"FD check at |R| = {n0:.3e}, |dx| = {dx.norm():.3e}; per field |R|: " + ", ".join(
        f"{nm} {np.linalg.norm(r0.array[m]):.2e}" for nm, m in zip("u p Y".split(), maps)),
        flush=True)
    for eps in (1e-1, 1e-2, 1e-3, 1e-4, 1e-5):
        x = x0.copy()
        x.axpy(eps, dx)
        r = r0.duplicate()
        s._residual(None, x, r)
        mis = r.array - (1 - eps) * r0.array
        parts = ", ".join(f"{nm} {np.linalg.norm(mis[m]) / eps:.2e}"
                          for nm, m in zip("u p Y".split(), maps))
        i = int(np.argmax(np.abs(mis)))
        field = next(nm for nm, m in zip("u p Y".split(), maps) if np.any(m == i))
        print(f"  eps {eps:.0e}: |R(x+eps dx)| = {r.norm():.3e}, |m|/eps: {parts}; largest "
              f"at a {field} dof ({coords[i][0]:.3f}, {coords[i][1]:.3f}) "
              f"|m|/eps = {abs(mis[i]) / eps:.2e}", flush=True)
    s._residual(None, x0, r0)  # leave w at the failed iterate
    for v in (r0, dx):
        v.destroy()
    ksp.destroy()
    A.destroy()


def residual_ramp(spec):
    """The residual solid's moduli (mu_r, lambda_r; not its compaction barrier) times a
    factor c, 1 at the start, multiplied by ``factor`` after each accepted step down to
    ``floor`` (spec = "factor,floor"): does the force the opened crack still carries scale
    with the residual solid? (c is a Constant of the forms: nothing is recompiled.)"""
    import ufl

    from clot_fenicsx.constitutive import clot

    factor, floor = (float(v) for v in spec.split(","))
    ramp = {"c": None}
    energy = clot.ClotModel.residual_energy

    def patched(self, I1, J, H_TCA):
        if ramp["c"] is None:
            ramp["c"] = fem.Constant(ufl.domain.extract_unique_domain(J), 1.0)
        barrier = self._barrier_eq(J, H_TCA)
        return ramp["c"] * (energy(self, I1, J, H_TCA) - barrier) + barrier
    clot.ClotModel.residual_energy = patched
    accept = simulation.Simulation.accept

    def patched_accept(self, *args, **kwargs):
        rec = accept(self, *args, **kwargs)
        c = ramp["c"]
        if c is not None and float(c.value) > floor:
            c.value = max(floor, float(c.value) * factor)
            if COMM.rank == 0:
                print(f"residual ramp: step {args[0]}, residual solid x {float(c.value):.4g}",
                      flush=True)
        return rec
    simulation.Simulation.accept = patched_accept


def main():
    case = make_case()
    if int(env("FD_CHECK", "0")):
        fd_check(int(env("FD_CHECK")))
    if env("ANY_PARAMETERS"):
        import clot_fenicsx.checkpoint as ck
        ck.fingerprint_differences = lambda *a, **k: []
    alpha, ybar_limit = float(env("STEP_LIMIT", "0")), float(env("YBAR_LIMIT", "0"))
    p_limit = float(env("P_LIMIT", "0"))
    if alpha > 0 or ybar_limit > 0 or p_limit > 0:
        after_build(lambda pb: step_limiter(pb, alpha, ybar_limit, p_limit))
    if env("LAGGED_LENGTH"):
        lagged_length()
    if env("LAGGED_HANDOVER"):
        lagged_handover()
    if float(env("ERODE_WEIGHT", "0")) > 0:
        erosion(float(env("ERODE_WEIGHT")))
    if env("RESIDUAL_RAMP"):
        residual_ramp(env("RESIDUAL_RAMP"))
    if env("CELL_CONVEX"):
        cell_convex(float(env("CELL_CONVEX")))
    if env("STALL_ACCEPT"):
        stall_accept(env("STALL_ACCEPT"))
    if float(env("HOLD_P", "0")) > 0 or float(env("HOLD_YBAR", "0")) > 0:
        crack_hold(float(env("HOLD_P", "0")), float(env("HOLD_YBAR", "0")))
    if int(env("NAN_CAPTURE", "0")):
        box = {}
        after_build(lambda pb: box.update(pb=pb))
        nan_capture(int(env("NAN_CAPTURE")), box)
    policy = CheckpointPolicy(every_steps=None,
                              every_minutes=float(env("CHECKPOINT_MINUTES", "5")))
    extra = {}
    if env("DEMO_FINGERPRINT"):  # checkpoints that `clot-fenicsx demo sent-fibrin` resumes
        from clot_fenicsx.studies.resume import run_fingerprint
        extra = {"fingerprint": run_fingerprint("sent-fibrin", False, case)}
    try:
        r = driver.run_case(case, env("OUT", "out/crawl"), COMM, checkpoint=policy,
                            resume=bool(env("RESUME")),
                            progress={"interval": 30.0, "every_step": True}, **extra)
    except Interrupted as stop:  # SIGTERM: the checkpoint holds the curve (driver.pkl)
        if COMM.rank == 0:
            print("status: interrupted,", stop)
        return
    if COMM.rank == 0:
        print("status:", r.status, r.failure or "")
        import json
        from pathlib import Path
        summary = Path(env("OUT", "out/crawl")) / "summary.json"
        summary.write_text(json.dumps(r.summary(), indent=1, default=str))
        print("summary:", summary)


if __name__ == "__main__":
    main()
