"""Local return maps (clot_fenicsx.return_map.ClotReturnMap) through the material-point driver:
rest, monomer stretch in compression, damage law along load-unload-reload, dissipation of
every step and first-order convergence of the Be update in the time step.

The driver evaluates the same compiled UFL expressions as the finite-element solver on a
one-cell COMM_SELF mesh, so every test is valid serially and under ``mpirun -n 2``; one
MaterialPoint (one set of compiled Expressions) per parameter set and module.
"""

from __future__ import annotations

import numpy as np
import pytest

from clot_fenicsx.material_point import run_history, run_uniaxial
from clot_fenicsx.parameters import preset


def ramp(points, rate):
    """(times, stretches) through the stretch ``points`` at |dlambda/dt| = rate, steps 0.02."""
    lam = [points[0]]
    for a, b in zip(points[:-1], points[1:]):
        n = max(1, int(round(abs(b - a) / 0.02)))
        lam.extend(np.linspace(a, b, n + 1)[1:])
    lam = np.asarray(lam)
    t = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(lam)) / rate)])
    return t, lam


# ------------------------------------------------------------------ rest
@pytest.mark.parametrize("name", ["low", "middle", "high"])
@pytest.mark.parametrize("case", ["undrained", "drained"])
def test_rest_stays_at_rest(point, name, case):
    """No load (dlambda/dt = 0) for 100 s: stress-free, lambda_fm = 1, Be = I, d = 0."""
    p = preset(name)
    mp = point(p)
    r = run_uniaxial(p, case, 0.0, 1.0, steps=10, t_end=100.0, point=mp)
    assert np.max(np.abs(r["T_E"])) < 1e-12 * p.mu_fib
    assert np.max(np.abs(r["T11"])) < 1e-12 * p.mu_fib
    assert np.all(r["lambda_fm"] == 1.0) and np.all(r["d"] == 0.0)
    assert np.allclose(r["lam2"], 1.0, rtol=0, atol=1e-12)
    assert np.max(np.abs(mp.committed("Cv_inv") - np.eye(3))) < 1e-14


# ------------------------------------------------------------------ monomer stretch
def test_plane_strain_compression_is_rotated_tension(point):
    """Undrained plane-strain 'compression' F = diag(1/l, l, 1) is the tension diag(l, 1/l, 1)
    rotated by 90 degrees: by isotropy lambda_fm, d and Y_eqv are identical and T11 changes
    sign. So lambda_fm grows in this compression exactly as in tension (the 8-chain stretch
    sqrt(I1/3) grows in both); it is not a case where the unfolding switch is off."""
    p = preset("middle")
    t, lam = ramp([1.0, 1.6], 1 / 30)
    mp = point(p)
    tension = run_history(p, "undrained", t, lam, point=mp)
    compression = run_history(p, "undrained", t, 1.0 / lam, point=mp)
    for key in ("lambda_fm", "d", "Y_eqv"):
        assert np.allclose(compression[key], tension[key], rtol=1e-9, atol=1e-13), key
    assert np.allclose(compression["T11"], -tension["T11"], rtol=1e-8, atol=1e-14)
    assert compression["lambda_fm"][-1] > 1.001


def test_monomer_stretch_frozen_when_fibres_compressed(point):
    """The switches at Lambda_0 = lambda_sw lambda_md < 1 (switch_stretch = 'dry', docs/model.md
    readings 4, 9): reachable only with swelling = 'current' (with lambda_sw at n_0S, J > J_cp
    implies Lambda_0 > 1; the faithful reading 'as_formed' is tested in test_compression). In
    plane-strain biaxial compression F = diag(s, s, 1), once Lambda_0 < 1: lambda_fm stays at
    its last value although dW/dlambda_fm != 0 (H = 0), and the fibrin no longer drives damage
    (Y^fib = 0, H_TC = hbar_TC = 0)."""
    p = preset("middle").replace(swelling="current", switch_stretch="dry")
    mp = point(p)
    mp.reset()
    rows = []
    for s_ in np.linspace(1.0, 0.76, 25):
        F = np.diag([s_, s_, 1.0])
        J = s_ * s_
        Lam0_sq = (p.n_0S / J) ** (-2.0 / 3.0) * np.trace(F @ F.T) / 3.0
        v = mp.solve(F, 1.0)
        mp.commit()
        rows.append((Lam0_sq, v.lam_fm, v.dW_dlam, v.Y_fib, v.Y_m))
    rows = np.array(rows)
    on, off = rows[:, 0] >= 1.0, rows[:, 0] < 1.0
    assert on.sum() > 3 and off.sum() > 3
    lam_at_switch = rows[on][-1, 1]
    assert lam_at_switch > 1.0 + 1e-4  # it unfolded while the fibres were 'in tension'
    assert np.all(rows[off, 1] == lam_at_switch)
    assert np.all(rows[off, 2] < -1e-5)  # a driving force is there, but H = 0
    assert np.all(rows[off, 3] == 0.0) and np.all(rows[on][1:, 3] > 0.0)
    assert np.all(rows[off, 4] > 0.0)  # blood cells still drive damage (H_TC^m = 1)


def test_monomer_stretch_grows_in_tension(point):
    """Guard: in tension lambda_fm > 1 and it rises monotonically with the stretch."""
    p = preset("middle")
    r = run_uniaxial(p, "undrained", 1 / 30, 2.0, 50, point=point(p))
    assert r["lambda_fm"][-1] > 1.001
    assert np.all(np.diff(r["lambda_fm"]) > 0)


# ------------------------------------------------------------------ damage
def test_damage_threshold_irreversible_bounded(point):
    """b_S = 2.5 (plate example): d = 0 while Y_eqv <= 1; d never decreases along
    load-unload-reload; d = d_cri (1 - exp(-b <max_history Ybar - 1>)) (max rule, docs/model.md
    reading 8, with Ybar = Y_eqv at a homogeneous point); d < d_cri."""
    p = preset("middle").replace(b_S=2.5)
    t, lam = ramp([1.0, 2.5, 1.4, 3.5], 1 / 30)
    r = run_history(p, "undrained", t, lam, point=point(p))
    d, Y = r["d"], r["Y_eqv"]
    Y_max = np.maximum.accumulate(Y)
    below = Y_max <= 1.0
    assert below.any() and np.all(d[below] == 0.0)
    assert np.all(np.diff(d) >= 0.0)
    expected = p.d_cri * (1.0 - np.exp(-p.b_S * np.maximum(Y_max - 1.0, 0.0)))
    assert np.max(np.abs(d - expected)) < 1e-9
    # d <= d_cri; d = d_cri only once exp(-b (Y - 1)) underflows against 1 (Y - 1 > ~15)
    assert d.max() > 0.99 * p.d_cri and np.all(d <= p.d_cri)
    assert np.all(d[Y_max - 1.0 < 10.0] < p.d_cri)
    unloading = np.diff(lam) < 0
    assert np.all(np.diff(d)[unloading] == 0.0)  # no damage growth on unloading
    assert np.any(np.diff(Y)[unloading] < 0)


# ------------------------------------------------------------------ dissipation
@pytest.mark.parametrize("case", ["undrained", "drained"])
def test_dissipation_of_every_step_nonnegative(point, case):
    """Along load-unload-reload at dlambda/dt = 1/30 1/s, every step dissipates:
    viscous  W_neq(Be_trial) - W_neq(Be_{n+1}) >= 0,
    monomer  -dW/dlambda_fm (lambda_{n+1} - lambda_n) >= 0,
    damage   Y^S (d_{n+1} - d_n) >= 0,
    and each mechanism is active somewhere (the test is not vacuous)."""
    p = preset("middle")
    t, lam = ramp([1.0, 2.5, 1.5, 3.0], 1 / 30)
    r = run_history(p, case, t, lam, point=point(p))
    tol = 1e-13 * p.mu_fib
    for key in ("D_visc", "D_mono", "D_dam"):
        assert r[key].min() >= -tol, (key, r[key].min())
        assert r[key].max() > 1e3 * tol, key
    assert np.all(r["Y_fib"] >= 0.0) and np.all(r["Y_m"] >= 0.0)


# ------------------------------------------------------------------ time integration
@pytest.mark.skip_in_parallel
def test_be_update_first_order_in_dt(point):
    """Relaxation at fixed F (instantaneous undrained stretch 1.25, hold 20 s): the error of
    the stress and of Cv^{-1} against a fine-step reference halves when dt halves
    (backward-Euler exponential map: first order)."""
    p = preset("middle")
    mp = point(p)
    F = np.diag([1.25, 1.0 / 1.25, 1.0])

    def relax(n, t_hold=20.0):
        mp.reset()
        mp.solve(F, 0.0)
        mp.commit()
        for _ in range(n):
            v = mp.solve(F, t_hold / n)
            mp.commit()
        return np.array([v.T_E[0, 0] - v.T_E[1, 1], mp.committed("Cv_inv")[0, 0]])

    mp.reset()
    elastic = mp.solve(F, 0.0).T_E
    ref = relax(512)
    assert ref[0] < 0.9 * (elastic[0, 0] - elastic[1, 1])  # it really relaxes
    err = {n: np.abs(relax(n) - ref) for n in (4, 8, 16)}
    for n in (4, 8):
        ratio = err[n] / err[2 * n]
        assert np.all((1.8 < ratio) & (ratio < 2.25)), (n, ratio)


@pytest.mark.parametrize("dt", [1e-3, 1.0])
@pytest.mark.parametrize("stretch", [0.9, 0.8])
def test_viscous_corrector_stays_above_the_compaction_point(stretch, dt):
    """The viscous corrector's initial guess is the correction of the last update. Started
    from a guess just beyond the elastic compaction point (Je = J_cp^e e^(-delta)), where
    the barrier xi^e is undefined but its derivatives are finite, an undamped Newton
    iteration converged to a spurious root with Je < J_cp^e (measured: Je/J_cp^e = 0.92 to
    0.99994); such a state gave NaN in the nonlocal source after a cut-back of the
    slow-rate SENT. The damped corrector must return the root of a fresh start (biaxial
    drained compression F = diag(s, s, 1), middle clot, one update from rest)."""
    from clot_fenicsx.material_point import MaterialPoint

    p = preset("middle")
    mp = MaterialPoint(p)
    rm = mp.return_map
    F = np.diag([stretch, stretch, 1.0])
    J = stretch * stretch

    def update(correction):
        mp.reset()
        mp.set_F(F)
        mp.dt.value = dt
        rm._eps_correction = correction
        rm.update()
        return mp.current("Cv_inv").reshape(3, 3).copy()

    fresh = update(None)
    assert J * np.sqrt(np.linalg.det(fresh)) / p.n_0S > 1.1
    for delta in (1e-5, 1e-3, 1e-2):
        shift = (np.log(p.n_0S) - np.log(J) - delta) / 3.0
        Cv_inv = update(np.full((3, 1), shift))
        assert J * np.sqrt(np.linalg.det(Cv_inv)) / p.n_0S > 1.1, delta
        assert np.allclose(Cv_inv, fresh, rtol=0.0, atol=1e-9), delta


def test_trial_beyond_the_compaction_point_is_rejected():
    """A deformation with J <= J_cp = n_0S has its elastic trial at or beyond the elastic
    compaction point: the update raises a ReturnMapError naming it (so the solver cuts the
    step back) instead of returning NaN."""
    from clot_fenicsx.material_point import MaterialPoint
    from clot_fenicsx.return_map import ReturnMapError

    p = preset("middle")
    mp = MaterialPoint(p)
    s = 0.99 * np.sqrt(p.n_0S)
    mp.set_F(np.diag([s, s, 1.0]))
    mp.dt.value = 1.0
    with pytest.raises(ReturnMapError, match="elastic compaction point"):
        mp.return_map.update()
