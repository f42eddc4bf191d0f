"""Least squares with bounds for the fit (docs/fit.md): the model's nominal stress at the
measured stretches from the material-point driver, the scaled residuals, a finite-difference
Jacobian whose columns are computed in parallel over the ranks, and the statistics at the
optimum.

Residual of point i of curve c (``FitInput.curves``):

    r_ci = sqrt(w_c) (P_model(lambda_ci) - P_ci) / range_c,   range_c = max P_c - min P_c,

minimised over z (z_j = ln p_j for positive parameters with ``log_parameters``, else p_j)
by ``scipy.optimize.least_squares`` (trust-region reflective, bounds in z). The model runs
each curve from rest at the curve's times, with sub-steps of at most ``stretch_increment``
in stretch between the measured points; a curve whose local problem stops converging (a
broken point) has zero stress from there on.

Parallel: the evaluations of a residual (one per curve) and of a Jacobian (one per
parameter and curve) are dealt out to the ranks round-robin; every rank runs its own
material point (``MPI.COMM_SELF``, the fitted parameters as constants, so nothing is
compiled again), and the results are gathered on every rank, so every rank takes the same
optimiser steps.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..material_point import TUNABLE_PARAMETERS, MaterialPoint, run_history
from ..parameters import ClotParameters
from .data import Curve, FitInput

__all__ = ["FitResult", "FitStatistics", "ModelCurves", "fit", "FD_STEP", "CORRELATION_WARNING"]

#: Forward-difference step of the Jacobian in z (relative change 1e-4 of a log parameter).
FD_STEP = 1e-4
#: |correlation| above which two fitted parameters are reported as not identifiable.
CORRELATION_WARNING = 0.95
#: Stopping tolerances of least_squares (relative change of cost, of z, scaled gradient).
TOLERANCES = {"ftol": 1e-8, "xtol": 1e-8, "gtol": 1e-8}


class ModelCurves:
    """The model's stress at the measured stretches of every curve, for parameter sets that
    differ from ``fit.start`` in the fitted parameters only."""

    def __init__(self, fit: FitInput, comm=None):
        from mpi4py import MPI

        self.fit = fit
        self.comm = comm if comm is not None else MPI.COMM_WORLD
        self.tunable = tuple(n for n in fit.names if n in TUNABLE_PARAMETERS)
        self._points: dict = {}
        self.curve_runs = 0  # material-point runs of one curve, on this rank
        self._grids = [self._grid(c) for c in fit.curves]

    # ---- parameter sets ----------------------------------------------------------------
    def values(self, z) -> dict:
        z = np.asarray(z, dtype=float)
        p = np.where(self.fit.log, np.exp(z), z)
        return {n: float(v) for n, v in zip(self.fit.names, p)}

    def parameter_set(self, z) -> ClotParameters:
        return self.fit.start.replace(**self.values(z))

    def _point(self, params: ClotParameters) -> MaterialPoint:
        fixed = tuple(getattr(params, n) for n in self.fit.names if n not in self.tunable)
        point = self._points.get(fixed)
        if point is None:  # a parameter that is not tunable: one compiled point per value
            if len(self._points) > 4:
                self._points.clear()
            point = self._points[fixed] = MaterialPoint(params, tunable=self.tunable)
        point.set_parameters(params)
        return point

    # ---- one curve -----------------------------------------------------------------------
    def _grid(self, curve: Curve):
        """(times, stretches, rows of the measured points) from rest, with sub-steps."""
        t_pts = np.concatenate([[0.0], curve.time])
        l_pts = np.concatenate([[1.0], curve.stretch])
        times, stretches, rows = [0.0], [1.0], []
        for k in range(1, t_pts.size):
            n = max(1, math.ceil((l_pts[k] - l_pts[k - 1]) / self.fit.stretch_increment - 1e-9))
            if l_pts[k] == l_pts[k - 1] and t_pts[k] == t_pts[k - 1]:
                rows.append(len(times) - 1)
                continue
            s = np.arange(1, n + 1) / n
            times.extend(t_pts[k - 1] + s * (t_pts[k] - t_pts[k - 1]))
            stretches.extend(l_pts[k - 1] + s * (l_pts[k] - l_pts[k - 1]))
            rows.append(len(times) - 1)
        return np.array(times), np.array(stretches), np.array(rows)

    def curve_stress(self, params: ClotParameters, index: int) -> tuple[np.ndarray, str | None]:
        """Nominal stress (MPa) at the measured stretches of curve ``index``, and the failure
        message if the local problem stopped converging (zero stress from there on)."""
        curve = self.fit.curves[index]
        times, stretches, rows = self._grids[index]
        rec = run_history(params, curve.condition, times, stretches,
                          point=self._point(params), keep_on_failure=True)
        self.curve_runs += 1
        P = np.zeros(times.size)
        P[:rec["P11"].size] = rec["P11"]
        return P[rows], rec.get("failure")

    def residual_of(self, stress: np.ndarray, index: int) -> np.ndarray:
        c = self.fit.curves[index]
        return math.sqrt(c.weight) * (stress - c.stress) / c.scale

    # ---- collective evaluations -------------------------------------------------------------
    def evaluate(self, zs: list) -> list[list[np.ndarray]]:
        """Residual vectors per curve for every parameter vector of ``zs`` (collective)."""
        tasks = [(i, c) for i in range(len(zs)) for c in range(len(self.fit.curves))]
        mine = []
        for t, (i, c) in enumerate(tasks):
            if t % self.comm.size == self.comm.rank:
                stress, _ = self.curve_stress(self.parameter_set(zs[i]), c)
                mine.append((i, c, self.residual_of(stress, c)))
        out = [[None] * len(self.fit.curves) for _ in zs]
        for part in self.comm.allgather(mine):
            for i, c, r in part:
                out[i][c] = r
        return out


@dataclass
class FitStatistics:
    """Standard errors (of the parameters, from the Jacobian at the optimum and the residual
    variance) and the correlation matrix."""

    std_error: np.ndarray
    correlation: np.ndarray
    residual_variance: float
    dof: int


@dataclass
class FitResult:
    names: tuple[str, ...]
    start: dict
    values: dict
    parameters: ClotParameters
    stats: FitStatistics
    rms: dict  # per curve: RMS error (MPa)
    rms_relative: dict  # per curve: RMS error / stress range
    failures: dict  # per curve: failure message of the fitted model, or None
    evaluations: int  # parameter sets evaluated (residuals + Jacobian columns)
    curve_runs: int  # material-point runs of a curve, all ranks
    optimizer: dict  # status, message, nfev, njev, cost, optimality
    wall_time: float
    ranks: int
    warnings: list = field(default_factory=list)
    model_start: list = field(default_factory=list)  # stress per curve at the start
    model_fit: list = field(default_factory=list)  # stress per curve at the optimum


def _statistics(jac: np.ndarray, residual: np.ndarray, z: np.ndarray, log: np.ndarray):
    """Covariance s^2 (J^T J)^-1 in z, s^2 = |r|^2/(m - n), mapped to the parameters (delta
    method). A parameter without effect on the residuals (a zero column) is undetermined:
    infinite standard error, no correlation."""
    m, n = jac.shape
    dof = max(m - n, 1)
    s2 = float(residual @ residual) / dof
    norms = np.linalg.norm(jac, axis=0)
    live = norms > 1e-12 * max(float(np.max(norms, initial=0.0)), 1e-300)
    sd_z = np.full(n, np.inf)
    corr = np.full((n, n), np.nan)
    if np.any(live):
        J = jac[:, live] / norms[live]  # column scaling: the conditioning of the pair matters
        cov = s2 * np.linalg.pinv(J.T @ J, rcond=1e-14) / np.outer(norms[live], norms[live])
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        sd_z[live] = sd
        with np.errstate(invalid="ignore", divide="ignore"):
            corr[np.ix_(live, live)] = cov / np.outer(sd, sd)
    dp_dz = np.where(log, np.exp(z), 1.0)
    return FitStatistics(std_error=np.abs(dp_dz) * sd_z, correlation=corr,
                         residual_variance=s2, dof=dof)


def _bounds_z(fit: FitInput):
    """The bounds in z (ln of the bounds of the log parameters)."""
    def z_of(value, log):
        if not log:
            return value
        return math.log(value) if value > 0 else (-math.inf if value == 0 else math.inf)
    lo = np.array([z_of(v, lg) for v, lg in zip(fit.lower, fit.log)])
    hi = np.array([z_of(v, lg) for v, lg in zip(fit.upper, fit.log)])
    return lo, hi


def fit(fit_input: FitInput, comm=None) -> FitResult:
    """Run the fit (collective); the same result on every rank."""
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    model = ModelCurves(fit_input, comm)
    names = fit_input.names
    z0 = np.array([math.log(getattr(fit_input.start, n)) if lg else getattr(fit_input.start, n)
                   for n, lg in zip(names, fit_input.log)], dtype=float)
    lo, hi = _bounds_z(fit_input)
    # strictly inside the bounds (the allowed ranges are often open, e.g. > 0)
    span = np.where(np.isfinite(hi - lo), hi - lo, 1.0)
    lo_in, hi_in = lo + 1e-9 * span, hi - 1e-9 * span
    z0 = np.clip(z0, lo_in, hi_in)
    cache: dict = {}
    counter = {"sets": 0}

    def residual(z):
        key = np.asarray(z, dtype=float).tobytes()
        if key not in cache:
            counter["sets"] += 1
            cache.clear()
            cache[key] = np.concatenate(model.evaluate([z])[0])
        return cache[key]

    def jacobian(z):
        r0 = residual(z)
        z = np.asarray(z, dtype=float)
        # log parameters: a relative change FD_STEP; the others: FD_STEP of their size
        steps = np.where(fit_input.log, FD_STEP, FD_STEP * np.maximum(np.abs(z), 1e-12))
        steps = np.where(z + steps > hi_in, -steps, steps)
        zs = []
        for j in range(z.size):
            zj = z.copy()
            zj[j] += steps[j]
            zs.append(zj)
        counter["sets"] += len(zs)
        cols = [np.concatenate(r) for r in model.evaluate(zs)]
        return np.column_stack([(c - r0) / h for c, h in zip(cols, steps)])

    res = least_squares(residual, z0, jac=jacobian, bounds=(lo_in, hi_in), method="trf",
                        x_scale="jac", max_nfev=fit_input.max_evaluations, **TOLERANCES)
    z = res.x
    stats = _statistics(res.jac, res.fun, z, fit_input.log)
    final, start = model.values(z), model.values(z0)
    params = model.parameter_set(z)

    # the curves at the start and at the optimum (for rms, failures and figures)
    def curves_at(zz):
        tasks = list(range(len(fit_input.curves)))
        mine = [(c, *model.curve_stress(model.parameter_set(zz), c)) for c in tasks
                if c % model.comm.size == model.comm.rank]
        out = [None] * len(tasks)
        for part in model.comm.allgather(mine):
            for c, stress, failure in part:
                out[c] = (stress, failure)
        return out

    at_fit, at_start = curves_at(z), curves_at(z0)
    rms, rel, failures = {}, {}, {}
    for c, (stress, failure) in zip(fit_input.curves, at_fit):
        err = stress - c.stress
        rms[c.name] = float(np.sqrt(np.mean(err * err)))
        rel[c.name] = rms[c.name] / c.scale
        failures[c.name] = failure
    warnings = list(fit_input.warnings) + _warnings(fit_input, z, lo, hi, res, stats, failures)
    runs = model.comm.allreduce(model.curve_runs)
    return FitResult(
        names=names, start=start, values=final, parameters=params, stats=stats, rms=rms,
        rms_relative=rel, failures=failures, evaluations=counter["sets"], curve_runs=runs,
        optimizer={"method": "trf", "status": int(res.status), "message": str(res.message),
                   "nfev": int(res.nfev), "njev": int(res.njev or 0), "cost": float(res.cost),
                   "optimality": float(res.optimality), **TOLERANCES,
                   "max_evaluations": fit_input.max_evaluations, "fd_step": FD_STEP},
        wall_time=time.perf_counter() - t0, ranks=model.comm.size, warnings=warnings,
        model_start=[s for s, _ in at_start], model_fit=[s for s, _ in at_fit])


def _warnings(fit_input, z, lo, hi, res, stats, failures) -> list[str]:
    out = []
    names = fit_input.names
    for j, n in enumerate(names):
        span = (hi[j] - lo[j]) if np.isfinite(hi[j] - lo[j]) else max(1.0, abs(z[j]))
        near_lo = np.isfinite(lo[j]) and z[j] - lo[j] <= 1e-6 * span
        near_hi = np.isfinite(hi[j]) and hi[j] - z[j] <= 1e-6 * span
        if res.active_mask[j] != 0 or near_lo or near_hi:
            side = "lower" if (res.active_mask[j] < 0 or near_lo) else "upper"
            bound = fit_input.lower[j] if side == "lower" else fit_input.upper[j]
            out.append(f"{n} is at its {side} bound ({bound:g}): the data would move it "
                       f"further; widen the bound or check the model reading")
    for j, n in enumerate(names):
        value = math.exp(z[j]) if fit_input.log[j] else z[j]
        se = stats.std_error[j]
        if not np.isfinite(se):
            out.append(f"{n} has no effect on these curves: it is not determined by them")
        elif value != 0 and se > abs(value):
            out.append(f"{n} = {value:.4g} has a standard error of {se:.3g}, larger than "
                       f"itself: these curves hardly determine it")
    corr = stats.correlation
    for i in range(len(names)):
        for j in range(i + 1, len(names)):
            if np.isfinite(corr[i, j]) and abs(corr[i, j]) > CORRELATION_WARNING:
                out.append(f"{names[i]} and {names[j]} correlate ({corr[i, j]:+.3f}): they are "
                           f"not identifiable separately from these data")
    for name, failure in failures.items():
        if failure:
            out.append(f"curve {name}: the fitted model's local problem stopped converging "
                       f"({failure}); the stress is taken as 0 from there on")
    if res.status == 0:
        out.append(f"the optimiser stopped at max_evaluations = {fit_input.max_evaluations} "
                   f"before its tolerances were met")
    return out
