r"""Homogeneous material-point driver: plane-strain uniaxial tension and compression, and
drained confined and biaxial compression, of the clot model.

The driver evaluates **the same compiled UFL expressions as the finite-element solver**
(:class:`~clot_fenicsx.constitutive.ClotModel` for stress and driving forces,
:class:`~clot_fenicsx.return_map.ClotReturnMap` for the local update of d, Cv^{-1} and
lambda_fm), on a one-cell quadrilateral mesh on ``MPI.COMM_SELF`` with one quadrature point.
The deformation gradient F and the nonlocal driving force Ybar are ``fem.Constant`` objects, so
there is no second copy of the model.

Load case (docs/model.md, "Material-point driver"): F = diag(lambda, lambda2, 1),
lambda(t) = 1 + R t from rest, with

* ``undrained``: J = 1, lambda2 = 1/lambda; the pore pressure makes the lateral total stress
  vanish, p = T_E,22, and T11 = T_E,11 - p;
* ``drained``: p = 0 and lambda2 solves T_E,22(lambda2) = 0 (safeguarded secant, every trial
  from the committed state); J = lambda lambda2, T11 = T_E,11;
* ``confined`` (oedometric) F = diag(lambda, 1, 1) and ``biaxial`` F = diag(lambda, lambda, 1),
  drained (p = 0): volumetric compression for lambda < 1 (docs/model.md, "Compression").

The first Piola stress is P11 = J T11 / lambda = lambda2 T11. Stresses in MPa.

Within a step (time t_{n+1}, stretch lambda_{n+1}) the local problem is solved by the staggered
scheme of the coupled solver with the nonlocal equation replaced by its homogeneous solution
Ybar = Y_eqv:

    repeat:  Ybar := Y_eqv(F, current internal variables)
             ClotReturnMap.update()          (d from Ybar, then Be, then lambda_fm)
    until    the change of Ybar and of every internal variable is < ``tol`` (1e-10);

then the state is committed. Typical use::

    from clot_fenicsx.parameters import preset
    from clot_fenicsx.material_point import run_uniaxial, write_csv

    res = run_uniaxial(preset("middle"), "undrained", stretch_rate=0.0025, stretch_max=3.0)
    write_csv(res, "u.csv")          # t,lam,lam2,J,T11,P11,lambda_fm,d,Y_eqv
"""

from __future__ import annotations

import csv
import logging
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = [
    "CASES",
    "CSV_COLUMNS",
    "DEFAULT_STRETCH_INCREMENT",
    "MaterialPoint",
    "MaterialPointError",
    "TUNABLE_PARAMETERS",
    "default_steps",
    "run_history",
    "run_uniaxial",
    "write_csv",
]

log = logging.getLogger(__name__)

#: Load cases of the driver: plane-strain uniaxial (undrained, drained) and the volumetric
#: drained cases confined (oedometric, F = diag(lambda, 1, 1)) and biaxial
#: (F = diag(lambda, lambda, 1)), both with p = 0.
CASES = ("undrained", "drained", "confined", "biaxial")

#: Columns of the CSV file (stresses in MPa, time in s).
CSV_COLUMNS = ("t", "lam", "lam2", "J", "T11", "P11", "lambda_fm", "d", "Y_eqv")

#: Stretch increment per step used when no step count is given (see docs/model.md for the
#: time-step study behind it).
DEFAULT_STRETCH_INCREMENT = 0.005

#: Quadrature degree on the quadrilateral: one point per cell.
QUADRATURE_DEGREE = 1

#: Parameters that a :class:`MaterialPoint` can take as ``fem.Constant`` objects (``tunable``):
#: they enter the compiled expressions only through UFL arithmetic, so a new value needs no
#: new compilation (tests/test_material_point_tunable.py checks every one against a point
#: built for that value). The others (n_fib, n_0S, n_monomer, J_cp, the switch constants, the
#: options) are also used in Python-side arithmetic or decide the expressions' structure.
TUNABLE_PARAMETERS = ("mu_fib", "lambda_fib", "mu_e_fib", "lambda_e_fib", "phi_fib",
                      "E_fm_ratio", "H_fm", "mu_m", "lambda_m", "Y0_fib", "Y0_m", "b_S",
                      "varpi", "hbar", "d_cri")


class _TunableParameters:
    """The attributes of a parameter set with some fields replaced by ``fem.Constant`` objects;
    derived properties (E_fm_bar, ...) are recomputed from them."""

    def __init__(self, base, constants: dict):
        self._base, self._constants = base, constants

    def __getattr__(self, name):
        if name in self._constants:
            return self._constants[name]
        prop = getattr(type(self._base), name, None)
        if isinstance(prop, property):
            return prop.fget(self)
        return getattr(self._base, name)


class MaterialPointError(RuntimeError):
    """The local problem of a step did not converge (message names step, time, stretch)."""


def default_steps(stretch_max: float, increment: float = DEFAULT_STRETCH_INCREMENT) -> int:
    """Number of steps for a ramp 1 -> ``stretch_max`` at about ``increment`` per step."""
    return max(1, int(math.ceil(abs(stretch_max - 1.0) / increment - 1e-9)))


def _vec(*items):
    import ufl

    comps = []
    for it in items:
        shape = it.ufl_shape
        if shape == ():
            comps.append(it)
        else:
            comps.extend(it[idx] for idx in np.ndindex(*shape))
    return ufl.as_vector(comps)


@dataclass
class PointValues:
    """Quantities at the material point for the current iterate (before commit)."""

    T_E: np.ndarray  # effective Cauchy stress, 3x3, MPa
    Y_eqv: float  # local equivalent damage driving force (-)
    Y_fib: float  # Y^fib = -(1/J) dW^fib/dd, MPa
    Y_m: float  # Y^m = -(1/J) dW^m/dd, MPa
    dW_dlam: float  # dW/dlambda_fm at the current iterate, MPa
    W_neq_trial: float  # W_neq with the committed Cv^{-1} (elastic predictor), MPa
    W_neq: float  # W_neq with the current Cv^{-1}, MPa
    lam_fm: float
    d: float
    H_TCA: float = 1.0  # switches at the converged iterate (docs/model.md, "Compression")
    H_TC: float = 1.0
    H_unfold: float = 1.0
    stagger_iterations: int = 0


class MaterialPoint:
    r"""One homogeneous material point of a :class:`~clot_fenicsx.constitutive.ClotModel`.

    ``F`` (3x3), ``Ybar`` and ``dt`` are ``fem.Constant`` objects; :meth:`solve` runs the staggered
    local iteration for the F and dt set, starting from the committed state; :meth:`commit`
    accepts it. Every Expression is compiled once, in the constructor.

    The state, the stress and the return map come from the model's ``MaterialModel`` members
    (``internal_variables``, ``material_state`` with the point's ``dt``,
    ``make_return_map``); the CSV's driving forces, monomer force, switches and W_neq from
    the ``ClotModel``'s own diagnostics.
    """

    def __init__(self, params, *, model=None, tol: float = 1e-10, max_stagger: int = 100,
                 tunable: Sequence[str] = ()):
        import ufl
        from dolfinx import fem
        from mpi4py import MPI

        from clot_fenicsx import compat
        from clot_fenicsx.constitutive import ClotModel, MaterialState
        from clot_fenicsx.state import InternalState, QuadratureLayout

        self.params = params
        self.tol = tol
        self.max_stagger = max_stagger
        self.mesh = compat.unit_square(MPI.COMM_SELF, 1, 1, cell="quadrilateral")
        self._tunable = {}
        if tunable:
            if model is not None:
                raise ValueError("MaterialPoint: give either a model or tunable parameters")
            wrong = [n for n in tunable if n not in TUNABLE_PARAMETERS]
            if wrong:
                raise ValueError(f"MaterialPoint: {wrong} cannot be tunable; allowed: "
                                 f"{', '.join(TUNABLE_PARAMETERS)}")
            self._tunable = {n: fem.Constant(self.mesh, float(getattr(params, n)))
                             for n in tunable}
            model = ClotModel(_TunableParameters(params, self._tunable))
        self.model = ClotModel(params) if model is None else model
        self.layout = QuadratureLayout(self.mesh, QUADRATURE_DEGREE)
        assert self.layout.num_points == 1
        self.state = InternalState(self.layout, self.model.internal_variables)
        self.F = fem.Constant(self.mesh, np.eye(3))
        self.Ybar = fem.Constant(self.mesh, 0.0)
        self.dt = fem.Constant(self.mesh, 0.0)
        self.return_map = self.model.make_return_map(self.state, self.F, self.Ybar, self.dt)
        self._slope = None  # last secant slope of the drained lateral-stress equation

        m, cur, com = self.model, self.state.current, self.state.committed
        s = m.material_state(self.F, self.Ybar, cur, com, dt=self.dt)
        Y_fib, Y_m, Y_eqv = m.driving_forces(s)
        dW_dlam, _ = m.monomer_driving_force(s)
        I1, J, _, _, _ = m.invariants(s)
        H_TCA, H_TC, H_unf = m.switches(I1, J, self.F)

        def w_neq(Cv_inv):
            st = MaterialState(self.F, Cv_inv, s.lam_fm, s.d, s.J_cp_e)
            _, _, I1e, Je, _ = m.invariants(st)
            return m.nonequilibrium_energy(I1e, Je, J, s.lam_fm, s.d, s.J_cp_e, H_TCA, H_TC)

        # Y_eqv alone is evaluated inside the staggered loop; the rest once per step.
        self._Y = self.layout.evaluator(ufl.as_vector([Y_eqv]))
        self._out = self.layout.evaluator(_vec(
            m.effective_cauchy(s), Y_eqv, Y_fib, Y_m, dW_dlam,
            w_neq(com["Cv_inv"]), w_neq(cur["Cv_inv"]), s.lam_fm, s.d, H_TCA, H_TC, H_unf))

    # ------------------------------------------------------------------ state
    def set_parameters(self, params) -> None:
        """Use the values of the parameter set ``params`` (a validated ClotParameters) for the
        tunable parameters; every other field must equal the point's own."""
        if self._tunable:
            mine = self.params
            fixed = {k: v for k, v in params.to_dict().items() if k not in self._tunable}
            own = {k: v for k, v in mine.to_dict().items() if k not in self._tunable}
            if fixed != own:
                diff = sorted(k for k in fixed if fixed[k] != own.get(k))
                raise ValueError(f"MaterialPoint.set_parameters: {diff} are not tunable here "
                                 f"(tunable: {', '.join(self._tunable)})")
            for name, c in self._tunable.items():
                c.value = float(getattr(params, name))
        elif params != self.params:
            raise ValueError("MaterialPoint.set_parameters: the point has no tunable parameters")
        self.params = params

    def set_F(self, F) -> None:
        self.F.value[:] = np.asarray(F, dtype=np.float64).reshape(3, 3)

    def committed(self, name: str):
        return self.state.get(name, committed=True)[0]

    def current(self, name: str):
        return self.state.get(name)[0]

    def commit(self) -> None:
        self.state.commit()

    def reset(self) -> None:
        """Back to the undeformed rest state (F = I, Be = I, lambda_fm = 1, d = 0, Ybar = 0)."""
        lay = self.layout
        for name, spec in self.state.specs.items():
            value = spec.initial_value(lay.num_points)
            lay.set(self.state.current[name], spec.shape, value)
            lay.set(self.state.committed[name], spec.shape, value)
        self.set_F(np.eye(3))
        self.Ybar.value = 0.0
        self.dt.value = 0.0
        self._slope = None

    # ------------------------------------------------------------------ local problem
    def solve(self, F, dt: float) -> PointValues:
        """Staggered local solve at deformation gradient ``F`` after a step ``dt`` (s) from the
        committed state; returns the values of the converged iterate (not committed)."""
        self.state.rollback()
        self.set_F(F)
        self.dt.value = float(dt)
        change = np.inf
        for k in range(1, self.max_stagger + 1):
            Y = float(self._Y()[0, 0])
            if not np.isfinite(Y):
                raise MaterialPointError(f"Y_eqv is not finite ({Y}) at F = {np.diag(F)}")
            dY = abs(Y - float(self.Ybar.value))
            self.Ybar.value = Y
            # the first pass compares with the committed state: if neither Ybar nor any
            # internal variable moves, the committed state is already the solution
            change = max(dY, self.return_map.update().change)
            if change < self.tol:
                break
        else:
            raise MaterialPointError(
                f"staggered local iteration did not converge in {self.max_stagger} iterations "
                f"(last change {change:.3e})")
        out = self._out()[0]
        vals = PointValues(
            T_E=out[0:9].reshape(3, 3).copy(), Y_eqv=float(out[9]), Y_fib=float(out[10]),
            Y_m=float(out[11]), dW_dlam=float(out[12]), W_neq_trial=float(out[13]),
            W_neq=float(out[14]), lam_fm=float(out[15]), d=float(out[16]),
            H_TCA=float(out[17]), H_TC=float(out[18]), H_unfold=float(out[19]),
            stagger_iterations=k)
        if not np.all(np.isfinite(vals.T_E)):
            raise MaterialPointError(f"stress is not finite at F = {np.diag(F)}")
        return vals

    def uniaxial(self, lam: float, case: str, dt: float, lam2_guess: float | None = None):
        """Solve the step of load case ``case`` to stretch ``lam``; returns (lam2, p, values)."""
        if case == "confined":
            return 1.0, 0.0, self.solve(np.diag([lam, 1.0, 1.0]), dt)
        if case == "biaxial":
            return lam, 0.0, self.solve(np.diag([lam, lam, 1.0]), dt)
        if case == "undrained":
            lam2 = 1.0 / lam
            vals = self.solve(np.diag([lam, lam2, 1.0]), dt)
            return lam2, float(vals.T_E[1, 1]), vals
        if case == "drained":
            lam2, vals = self._drained_lateral_stretch(lam, dt, lam2_guess)
            return lam2, 0.0, vals
        raise ValueError(f"case = {case!r}; allowed: {', '.join(CASES)}")

    def _drained_lateral_stretch(self, lam, dt, guess):
        """lambda2 with T_E,22 = 0: secant steps safeguarded by a bracket f(lo) < 0 < f(hi)
        (T_E,22 increases with lambda2); every trial starts from the committed state."""
        from clot_fenicsx.return_map import ReturnMapError

        p = self.params
        ftol = 1e-12 * max(p.mu_fib, p.mu_m)
        lo_limit = p.J_cp / lam  # J > J_cp: compaction point

        def g(x):
            """(T_E,22, values) or None if the trial state is inadmissible (NaN, no return)."""
            try:
                vals = self.solve(np.diag([lam, x, 1.0]), dt)
            except (MaterialPointError, ReturnMapError):
                return None
            f = float(vals.T_E[1, 1])
            return (f, vals) if np.isfinite(f) else None

        lo = hi = None
        x1 = max(1.0 if guess is None else guess, 1.001 * lo_limit)
        r1 = g(x1)
        if r1 is None:
            raise MaterialPointError(f"drained: no admissible state at lambda2 = {x1}")
        f1, v1 = r1
        x0, f0 = None, None
        for _ in range(100):
            if f1 < 0.0:
                lo = x1 if lo is None else max(lo, x1)
            else:
                hi = x1 if hi is None else min(hi, x1)
            if abs(f1) <= ftol:
                return x1, v1
            if x0 is not None and f1 != f0:
                self._slope = (f1 - f0) / (x1 - x0)  # secant slope dT_E,22/dlambda2
            if self._slope is not None and self._slope > 0.0:
                x2 = x1 - f1 / self._slope  # first trial: slope of the previous step
            else:
                x2 = x1 * (1.0 - 1e-3 * np.sign(f1))
            if lo is not None and hi is not None:
                if not (lo < x2 < hi):
                    x2 = 0.5 * (lo + hi)
                if hi - lo <= 1e-15 * hi:
                    return x1, v1
            else:  # no bracket yet: at most 10 % per trial, never below the compaction point
                x2 = min(max(x2, 0.9 * x1), 1.1 * x1)
                x2 = max(x2, 0.5 * (x1 + lo_limit))
            r2 = g(x2)
            while r2 is None:  # inadmissible: move back towards the last admissible trial
                lo = x2 if lo is None else max(lo, x2)
                x2 = 0.5 * (x1 + x2)
                if abs(x2 - x1) <= 1e-15 * x1:
                    raise MaterialPointError(f"drained: no admissible lambda2 near {x1}")
                r2 = g(x2)
            x0, f0 = x1, f1
            x1, (f1, v1) = x2, r2
        raise MaterialPointError(f"drained lateral stretch did not converge at lambda = {lam}")


# ---------------------------------------------------------------------- histories
def run_history(params, case: str, times: Sequence[float], stretches: Sequence[float], *,
                point: MaterialPoint | None = None, tol: float = 1e-10,
                keep_on_failure: bool = False) -> dict:
    """Plane-strain uniaxial history lambda(t_k) (t_0 = 0, lambda_0 = 1: the rest state).

    A step whose local problem does not converge raises :class:`MaterialPointError`; with
    ``keep_on_failure`` the rows up to the last converged step are returned instead, with
    the error's message under ``"failure"`` (absent when every step converged).

    Returns a dict of arrays: the :data:`CSV_COLUMNS` plus ``p`` (pore pressure, MPa),
    ``T_E`` (n, 3, 3), ``Y_fib`` and ``Y_m`` (MPa), the dissipation increments per step ``D_visc``
    (W_neq(predictor) - W_neq(corrected)), ``D_mono`` (-dW/dlambda_fm Delta lambda_fm) and
    ``D_dam`` ((Y^fib + Y^m) Delta d), all MPa, and ``stagger`` (local iterations per step).
    """
    if case not in CASES:
        raise ValueError(f"case = {case!r}; allowed: {', '.join(CASES)}")
    times = np.asarray(times, dtype=float)
    stretches = np.asarray(stretches, dtype=float)
    if times.shape != stretches.shape or times.ndim != 1 or times.size < 1:
        raise ValueError("times and stretches must be 1-D arrays of equal length")
    mp = point if point is not None else MaterialPoint(params, tol=tol)
    if point is not None and point.params != params:
        raise ValueError("run_history: the MaterialPoint was built for other parameters")
    mp.reset()
    n = times.size
    rec = {k: np.zeros(n) for k in CSV_COLUMNS + ("p", "Y_fib", "Y_m", "D_visc", "D_mono",
                                                   "D_dam", "H_TCA", "H_TC", "H_unfold")}
    rec["T_E"] = np.zeros((n, 3, 3))
    rec["stagger"] = np.zeros(n, dtype=int)
    lam2_prev = 1.0
    t_prev = times[0]
    for k in range(n):
        lam = float(stretches[k])
        dt = float(times[k] - t_prev) if k > 0 else 0.0
        lam_n, d_n = mp.committed("lam_fm"), mp.committed("d")
        guess = lam2_prev
        if k >= 2 and stretches[k - 1] != stretches[k - 2]:  # linear extrapolation in lambda
            dlam = stretches[k - 1] - stretches[k - 2]
            slope = (rec["lam2"][k - 1] - rec["lam2"][k - 2]) / dlam
            guess = lam2_prev + slope * (lam - stretches[k - 1])
        try:
            lam2, p, v = mp.uniaxial(lam, case, dt, lam2_guess=guess)
        except Exception as exc:
            err = MaterialPointError(
                f"step {k}: t = {times[k]:.6g} s, lambda = {lam:.6g}, case {case}: {exc}")
            if keep_on_failure:
                kept = {key: v[:k] for key, v in rec.items()}
                kept["failure"] = str(err)
                return kept
            raise err from exc
        T11 = float(v.T_E[0, 0]) - p
        rec["t"][k], rec["lam"][k], rec["lam2"][k] = times[k], lam, lam2
        rec["J"][k] = lam * lam2
        rec["T11"][k], rec["P11"][k], rec["p"][k] = T11, lam2 * T11, p
        rec["lambda_fm"][k], rec["d"][k], rec["Y_eqv"][k] = v.lam_fm, v.d, v.Y_eqv
        rec["T_E"][k], rec["Y_fib"][k], rec["Y_m"][k] = v.T_E, v.Y_fib, v.Y_m
        rec["D_visc"][k] = v.W_neq_trial - v.W_neq
        rec["D_mono"][k] = -v.dW_dlam * (v.lam_fm - lam_n)
        rec["D_dam"][k] = (v.Y_fib + v.Y_m) * (v.d - d_n)
        rec["stagger"][k] = v.stagger_iterations
        rec["H_TCA"][k], rec["H_TC"][k], rec["H_unfold"][k] = v.H_TCA, v.H_TC, v.H_unfold
        mp.commit()
        lam2_prev, t_prev = lam2, times[k]
    return rec


def run_uniaxial(params, case: str, stretch_rate: float, stretch_max: float,
                 steps: int | None = None, *, t_end: float | None = None,
                 point: MaterialPoint | None = None, tol: float = 1e-10) -> dict:
    """Load case ``case`` at |dlambda/dt| = ``stretch_rate`` (1/s) from rest to ``stretch_max``
    (> 1: tension, < 1: compression) in ``steps`` equal steps (default: :func:`default_steps`).

    With ``stretch_rate = 0`` the point stays at lambda = 1 for ``t_end`` seconds (a rest test).
    Returns the dict of :func:`run_history` (``steps + 1`` rows, row 0 the rest state).
    """
    if stretch_rate < 0 or not math.isfinite(stretch_rate):
        raise ValueError(f"stretch_rate = {stretch_rate!r} must be a finite number >= 0")
    if stretch_rate == 0.0:
        if t_end is None or t_end <= 0:
            raise ValueError("stretch_rate = 0 needs t_end > 0")
        steps = steps or 10
        times = np.linspace(0.0, t_end, steps + 1)
        return run_history(params, case, times, np.ones_like(times), point=point, tol=tol)
    if not (math.isfinite(stretch_max) and stretch_max > 0.0 and stretch_max != 1.0):
        raise ValueError(f"stretch_max = {stretch_max!r} must be > 1 (tension) or in (0, 1) "
                         "(compression)")
    steps = default_steps(stretch_max) if steps is None else int(steps)
    if steps < 1:
        raise ValueError(f"steps = {steps!r} must be >= 1")
    stretches = np.linspace(1.0, stretch_max, steps + 1)
    times = np.abs(stretches - 1.0) / stretch_rate
    return run_history(params, case, times, stretches, point=point, tol=tol)


def write_csv(result: dict, path: str | os.PathLike) -> None:
    """Write the :data:`CSV_COLUMNS` of a result (stresses in MPa, t in s)."""
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(CSV_COLUMNS)
        for k in range(len(result["t"])):
            w.writerow([f"{result[c][k]:.10g}" for c in CSV_COLUMNS])


def peak(result: dict) -> tuple[float, float, int]:
    """(max T11, lambda at the maximum, its row); the maximum is 'passed' when row < last."""
    i = int(np.argmax(result["T11"]))
    return float(result["T11"][i]), float(result["lam"][i]), i
