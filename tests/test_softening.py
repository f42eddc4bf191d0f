r"""Loading past the peak force: the softening control
(``SOFTENING_CONTROL``: ``tau_d``, ``degrade_compaction``, ``f_res``; docs/parameters.md,
"Loading past the peak force").

* the viscous (Duvaut-Lions) damage update d_n + dt/(tau_d + dt) <d_inf(Ybar) - d_n>: it
  tends to the paper's max(d_n, d_inf) as tau_d/dt -> 0, never decreases d, and needs dt;
* a broken material point (f < f_res) has a finite energy and stress even beyond the 8-chain
  locking stretch, no driving force of its own, is stress-free at F = I, and keeps the
  compaction barrier;
* a coarse notched half strip (5 x 5 mm, 1 mm edge notch, 10 x 10 cells) passes its peak
  force and softens gradually to below half the peak without a SimulationError. With the
  paper's rate-independent law the same strip stops at a limit point of the equilibrium path
  (an eigenvalue of the Newton Jacobian crosses zero), see docs/parameters.md.
"""

from __future__ import annotations

import numpy as np
import pytest
import ufl
from helpers import SubField, global_max, integral, notched_half_strip, tagged_rectangle
from mpi4py import MPI

from clot_fenicsx.boundary import Displacement
from clot_fenicsx.constitutive import ClotModel
from clot_fenicsx.constitutive.damage import Damage
from clot_fenicsx.parameters import SOFTENING_CONTROL, preset
from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

WORLD = MPI.COMM_WORLD
CONTROLLED = preset("middle").with_overrides(SOFTENING_CONTROL)


# --- viscous damage law (numpy) ------------------------------------------------------------------

def test_viscous_damage_law():
    p = CONTROLLED
    Ybar = np.linspace(0.0, 60.0, 121)
    d_n = np.full_like(Ybar, 0.3)
    rate_independent = Damage.from_parameters(p.replace(tau_d=0.0))
    d_inf = rate_independent.equilibrium_damage(Ybar)
    assert np.array_equal(rate_independent.damage_from_driving_force(Ybar, d_n),
                          np.maximum(d_n, d_inf))
    viscous = Damage.from_parameters(p)
    for dt in (1e-3, 0.1, 1.0, 1e3):
        d = viscous.damage_from_driving_force(Ybar, d_n, dt=dt)
        theta = dt / (p.tau_d + dt)
        assert np.allclose(d, d_n + theta * np.maximum(d_inf - d_n, 0.0), rtol=0, atol=1e-15)
        assert np.all(d >= d_n) and np.all(d <= np.maximum(d_n, d_inf) + 1e-15)
    # tau_d / dt -> 0: the paper's law
    d = viscous.damage_from_driving_force(Ybar, d_n, dt=1e9)
    assert np.max(np.abs(d - np.maximum(d_n, d_inf))) < 1e-9
    with pytest.raises(ValueError, match="time step"):
        viscous.damage_from_driving_force(Ybar, d_n)


# --- broken material points ----------------------------------------------------------------------

class _Point:
    """W, Y_eqv and P_E of a ClotModel at one point (F, d, lambda_fm given as Constants)."""

    def __init__(self, params):
        import ufl
        from dolfinx import fem

        from clot_fenicsx import compat
        from clot_fenicsx.constitutive import MaterialState

        self.model = m = ClotModel(params)
        mesh = compat.unit_square(MPI.COMM_SELF, 1, 1, cell="quadrilateral")
        self.F = fem.Constant(mesh, np.eye(3))
        self.d = fem.Constant(mesh, 0.0)
        self.lam = fem.Constant(mesh, 1.0)
        eye = ufl.Identity(3)
        s = MaterialState(self.F, eye, self.lam, self.d, params.n_0S + 0.0 * self.d)
        P = m.effective_first_piola(s)
        parts = [m.energy(s), m.local_driving_force(s)] + [P[i, j] for i in range(3)
                                                            for j in range(3)]
        points = compat.quadrature_points(mesh.topology.cell_type, 1)
        self._expr = compat.expression(ufl.as_vector(parts), points, name="test_softening")
        self._mesh, self._compat = mesh, compat

    def __call__(self, F, d, lam_fm=1.0):
        self.F.value[:] = F
        self.d.value = d
        self.lam.value = lam_fm
        v = self._compat.evaluate_expression_on_cells(self._expr, np.array([0], dtype=np.int32),
                                                      mesh=self._mesh)[0, 0]
        return v[0], v[1], v[2:].reshape(3, 3)


@pytest.fixture(scope="module")
def point():
    return _Point(CONTROLLED)


def test_broken_point(point):
    p = CONTROLLED
    d_broken = p.d_cri * (1.0 - 0.5 * p.f_res)  # f = f_res / 2
    # at rest: stress-free, no energy, no driving force
    W, Y, P = point(np.eye(3), d_broken)
    assert abs(W) < 1e-14 and abs(Y) < 1e-14 and np.abs(P).max() < 1e-14
    # far beyond the locking stretch of the chains (lambda_md ~ 17 > sqrt(n)/lambda_sw ~ 11.9)
    # and swollen (J = 3): finite, small, no driving force
    F = np.diag([30.0, 0.1, 1.0])
    W, Y, P = point(F, d_broken)
    assert np.isfinite(W) and np.all(np.isfinite(P)) and Y == 0.0
    mu_0 = p.n_fib * p.n_0S * p.mu_fib + (1 - p.n_fib) * p.mu_m
    # the residual solid is neo-Hookean with (mu_r, lambda_r) = r f_res (mu_0, lambda_0), r the
    # residual_ratio; the softening control's is the convex one (residual_convex, U_r =
    # lambda_r (J - 1 - ln J)): closed-form stress P_11 = mu_r (F_11 - 1/F_11) +
    # lambda_r (J - 1) / F_11; with U_r = lambda_r ln^2 J / 2 the last term is
    # lambda_r ln J / F_11 (J = 3 > 1: no barrier)
    mu_r = p.residual_ratio * p.f_res * mu_0
    lam_r = p.residual_ratio * p.f_res * (p.n_fib * p.lambda_fib + (1 - p.n_fib) * p.lambda_m)
    assert p.residual_convex is True
    assert P[0, 0] == pytest.approx(mu_r * (30.0 - 1.0 / 30.0) + lam_r * 2.0 / 30.0, rel=1e-9)
    P_ln = _Point(p.replace(residual_convex=False))(F, d_broken)[2]
    assert P_ln[0, 0] == pytest.approx(mu_r * (30.0 - 1.0 / 30.0) + lam_r * np.log(3.0) / 30.0,
                                       rel=1e-9)
    assert ClotModel(p).residual_moduli() == pytest.approx((mu_r, lam_r), rel=1e-12)
    # residual_ratio scales both moduli (the single-edge study uses 0.1)
    soft = ClotModel(p.replace(residual_ratio=0.1)).residual_moduli()
    assert soft == pytest.approx((0.1 * mu_r, 0.1 * lam_r), rel=1e-12)
    # compaction: the intact barrier survives (P -> -inf as J -> J_cp)
    J = p.J_cp * 1.001
    _, _, P_c = point(np.diag([J, 1.0, 1.0]), d_broken)
    _, _, P_c0 = point(np.diag([J, 1.0, 1.0]), 0.0)
    assert P_c[0, 0] < 0.5 * P_c0[0, 0] < 0.0
    # an intact point just above the threshold is the paper's (degraded) model
    d_intact = p.d_cri * (1.0 - 2.0 * p.f_res)
    F = np.diag([1.6, 1.0 / 1.6, 1.0])
    W0, Y0, _ = point(F, 0.0)
    W1, Y1, _ = point(F, d_intact)
    assert W1 == pytest.approx(2.0 * p.f_res * W0, rel=1e-9)  # J = 1: the barrier xi(1) = 0
    assert Y1 == pytest.approx(Y0, rel=1e-12)


# --- notched half strip past the peak ------------------------------------------------------------

class _Softened(Exception):
    pass


def test_notched_strip_softens():
    """5 x 5 mm half strip, 1 mm edge notch, 10 x 10 cells, top pulled at 0.5 mm/s, all faces
    impermeable: the force passes its peak and falls below half of it, step by step."""
    msh, tags, groups = notched_half_strip(WORLD, W=5.0, H=5.0, notch=1.0, nx=10, ny=10)
    conditions = [Displacement("ligament", 1), Displacement("left", 0),
                  Displacement("top", 1, rate=0.5)]
    pb = CoupledProblem(msh, tags, groups, ClotModel(CONTROLLED), conditions, thickness=6.5,
                        prefix="softening_")
    peak = {"F": 0.0}

    def stop_when_softened(sim, rec):  # the force is summed over ranks: all ranks stop alike
        peak["F"] = max(peak["F"], rec.force)
        if rec.force < 0.5 * peak["F"]:
            raise _Softened

    sim = Simulation(pb, TimeStepping(t_end=20.0, dt=0.5, dt_max=1.0, max_cutbacks=8),
                     on_step=stop_when_softened)
    with pytest.raises(_Softened):
        sim.run()  # a SimulationError would fail the test
    u = np.array([r.displacement for r in sim.records])
    F = np.array([r.force for r in sim.records])
    i = int(np.argmax(F))
    print(f"peak {F[i]:.4f} N at u = {u[i]:.3f} mm; {len(F) - 1 - i} steps after it, last "
          f"F = {F[-1]:.4f} N at u = {u[-1]:.3f} mm; SNES iterations "
          f"{[r.snes_iterations for r in sim.records]}")
    assert 0 < i < len(F) - 4  # a rising branch, then at least four softening steps
    assert np.all(np.diff(F[i:]) < 0.0)  # gradual, monotonic softening
    # tau_d = 0.0125 s: measured peak 0.1596 N at 1.648 mm, half of it 0.12 mm later in 16
    # steps (with 0.1 s the softening took 20 % of u_c: the viscous damage slows it)
    assert F[-1] < 0.5 * F[i] and u[-1] > 1.04 * u[i]
    assert np.all(np.diff(F[: i + 1]) > 0.0)


# --- the hand-over to the residual solid (docs/fracture.md) ------------------------------------

def test_breaking_weight_is_c1_from_degraded_to_broken():
    """s(d) = 0 for f >= 2 f_res (the paper's degraded model), 1 for f <= f_res/2, monotone and
    C1 in between: no jump of the stress when a point breaks (a jump made the residual of the
    accepted state jump by a step-size independent amount, docs/fracture.md)."""
    dmg = Damage.from_parameters(CONTROLLED)
    f_res, d_cri = dmg.f_res, dmg.d_cri
    f = np.geomspace(4.0 * f_res, f_res / 4.0, 4001)
    d = d_cri * (1.0 - f)
    s = dmg.breaking_weight(d, 1.0)
    assert np.all(s[f >= 2.0 * f_res] == 0.0) and np.all(s[f <= 0.5 * f_res] == 1.0)
    assert np.all(np.diff(s) >= 0.0)
    ds = np.diff(s) / np.diff(d)
    # C1: the slope starts and ends at 0 and has no jump between neighbouring samples
    assert abs(ds[0]) < 1e-12 and abs(ds[-1]) < 1e-12
    assert np.max(np.abs(np.diff(ds))) < 0.01 * np.max(np.abs(ds))
    # compressed fibrin with H_TC = 0 never breaks
    assert np.all(dmg.breaking_weight(d, 0.0) == 0.0)


def test_compaction_barrier_is_c2_where_it_switches_on():
    """The compaction barrier kept in damaged material: 0 above J_on = (1 + J_cp)/2, C2 there,
    non-negative, and still growing without bound towards J_cp."""
    from clot_fenicsx.constitutive.compaction import compaction_barrier

    J_cp = CONTROLLED.J_cp
    J_on = 0.5 * (1.0 + J_cp)
    J = np.linspace(J_cp + 1e-9, 1.5, 200001)
    X = compaction_barrier(J, J_cp)
    assert np.all(X >= -1e-14) and np.all(X[J >= J_on] == 0.0)
    h = 1e-4
    for side in (-1.0, 1.0):
        j = J_on + side * 1e-3
        d2 = (compaction_barrier(j + h, J_cp) - 2 * compaction_barrier(j, J_cp)
              + compaction_barrier(j - h, J_cp)) / h**2
        assert abs(d2) < 0.1  # the old barrier (xi switched on at J = 1) jumped by xi''(1) = 0.84
    assert compaction_barrier(J_cp + 1e-9, J_cp) > 5.0 * compaction_barrier(J_cp + 0.05, J_cp)


def test_stress_is_continuous_through_breaking(point):
    """At a fixed stretch, the stress goes from the paper's degraded stress (f = 2 f_res) to the
    residual solid's (f = f_res/2) continuously in d: the largest change between neighbouring
    damage values shrinks with their spacing (a jump would not)."""
    p = CONTROLLED
    F = np.diag([1.6, 1.0 / 1.6, 1.0])

    def max_jump(n):
        f = np.geomspace(2.5 * p.f_res, 0.4 * p.f_res, n)
        P = np.array([point(F, p.d_cri * (1.0 - fi))[2][0, 0] for fi in f])
        return np.max(np.abs(np.diff(P))), P

    coarse, P = max_jump(21)
    fine, _ = max_jump(81)
    assert fine < 0.35 * coarse
    # the ends: the degraded 8-chain stress and the residual solid (both positive in tension)
    assert P[0] > P[-1] > 0.0


def _min_acoustic(point, F, d, h=1e-6):
    """Smallest eigenvalue of the in-plane acoustic tensor Q_ik = dP_iJ/dF_kL n_J n_L of the
    point's effective stress at F (central differences of P), over 181 directions n."""
    A = np.zeros((2, 2, 2, 2))
    for k in range(2):
        for l_ in range(2):
            step = h * max(1.0, abs(F[k, l_]))
            Fp, Fm = F.copy(), F.copy()
            Fp[k, l_] += step
            Fm[k, l_] -= step
            A[:, :, k, l_] = (point(Fp, d)[2][:2, :2] - point(Fm, d)[2][:2, :2]) / (2 * step)
    lowest = np.inf
    for th in np.linspace(0.0, np.pi, 181):
        n = np.array([np.cos(th), np.sin(th)])
        Q = np.einsum("iJkL,J,L->ik", A, n, n)
        lowest = min(lowest, np.linalg.eigvalsh(0.5 * (Q + Q.T)).min())
    return lowest


def test_convex_residual_solid_stays_elliptic_in_an_opened_crack(point):
    """A broken cell opened to J = 172 in one direction (the notch-root cells of the
    paper-resolution SENT open to J = 4-172, docs/fracture.md): with the ln^2 J volumetric
    term the residual solid has lost
    ellipticity (acoustic eigenvalue about -9.7 mu_r: a mechanism), with residual_convex,
    U_r = lambda_r (J - 1 - ln J), it keeps mu_r; the convex form has the closed-form stress
    P_11 = mu_r (F_11 - 1/F_11) + lambda_r (J - 1)/F_11 and the same moduli at F = I."""
    p = CONTROLLED.replace(residual_convex=False)
    d_broken = p.d_cri * (1.0 - 0.25 * p.f_res)
    mu_r, lam_r = ClotModel(p).residual_moduli()
    F = np.diag([172.0, 1.0, 1.0])
    ln_squared = _Point(p)
    assert _min_acoustic(ln_squared, F, d_broken) < -5.0 * mu_r
    convex = point  # the softening control's residual solid is the convex one
    assert CONTROLLED.residual_convex is True
    assert _min_acoustic(convex, F, d_broken) == pytest.approx(mu_r, rel=1e-3)
    assert _min_acoustic(convex, np.eye(3), d_broken) == pytest.approx(
        _min_acoustic(ln_squared, np.eye(3), d_broken), rel=1e-6)
    F = np.diag([30.0, 0.1, 1.0])
    P = convex(F, d_broken)[2]
    assert P[0, 0] == pytest.approx(mu_r * (30.0 - 1.0 / 30.0) + lam_r * 2.0 / 30.0, rel=1e-9)


# --- drainage of broken points into the open crack (tau_drain) -----------------------------------

def _drained_block(d_value, top_moves, params=CONTROLLED):
    """A 1 x 1 mm block of the controlled "middle" clot (impermeable faces), damage d_value
    everywhere; the right face moves out at 0.01 mm/s, the top too if ``top_moves``.
    Returns (problem, the accepted records)."""
    msh, tags, groups = tagged_rectangle(WORLD, 1.0, 1.0, 2, 2)
    conditions = [Displacement("left", 0), Displacement("bottom", 1),
                  Displacement("right", 0, rate=0.01)]
    if top_moves:
        conditions.append(Displacement("top", 1, rate=0.01))
    pb = CoupledProblem(msh, tags, groups, ClotModel(params), conditions, prefix="drain_")
    d = np.full_like(pb.state.get("d"), d_value)
    pb.state.set("d", d)
    pb.state.commit()
    records = Simulation(pb, TimeStepping(t_end=2.0, dt=0.5)).run()
    return pb, records


def test_broken_points_drain_into_the_crack():
    """A broken block (f = f_res/4 everywhere: breaking weight 1) expanded biaxially at a
    uniform rate exchanges fluid with the crack: the volume balance (J - J_n) + dt c p = 0
    with c = 1/(tau_drain mu_r) gives the closed form p = -tau_drain mu_r (J - J_n)/dt (no
    flux: p is uniform). Intact points do not drain: the same block undamaged, pulled with
    its top free, keeps J = 1 (undrained, impermeable)."""
    p = CONTROLLED
    assert p.tau_drain > 0.0
    mu_r, _ = ClotModel(p).residual_moduli()
    pb, records = _drained_block(p.d_cri * (1.0 - 0.25 * p.f_res), top_moves=True)
    assert len(records) == 4
    J, J_n = (1.0 + 0.01 * 2.0) ** 2, (1.0 + 0.01 * 1.5) ** 2
    expected = -p.tau_drain * mu_r * (J - J_n) / 0.5
    pressure = SubField(pb.W.sub(1), pb.w).values()
    assert global_max(WORLD, np.abs(pressure - expected)) < 1e-8 * abs(expected)

    pb, records = _drained_block(0.0, top_moves=False)
    assert len(records) == 4
    J_q = pb.layout.evaluator(pb.forms.J)()
    assert global_max(WORLD, np.abs(J_q - 1.0)) < 1e-9


def test_nearly_broken_points_drain_from_the_drain_onset():
    """With drain_onset m = 3 a point at f = 3 f_res (breaking weight 0: not broken) drains
    with the weight of the earlier ramp, s = 3u^2 - 2u^3 at u = ln(2 m f_res/f)/ln(4 m) =
    ln 2/ln 12 (0.190), so the expanded block holds p = -tau_drain mu_r (J - J_n)/(dt s);
    with the default m = 1 the breaking weight, 0 there, is the drainage weight."""
    p = CONTROLLED.with_overrides({"drain_onset": 3.0})
    d_value = p.d_cri * (1.0 - 3.0 * p.f_res)
    model = ClotModel(p)
    assert model.damage.breaking_weight(d_value, 1.0) == 0.0
    u = np.log(2.0) / np.log(12.0)
    s_d = 3 * u**2 - 2 * u**3
    assert model.damage.breaking_ramp(d_value, 1.0, 3.0) == pytest.approx(s_d, rel=1e-12)
    assert ClotModel(CONTROLLED).damage.breaking_ramp(d_value, 1.0, 1.0) == 0.0
    mu_r, _ = model.residual_moduli()
    pb, records = _drained_block(d_value, top_moves=True, params=p)
    assert len(records) == 4
    J, J_n = (1.0 + 0.01 * 2.0) ** 2, (1.0 + 0.01 * 1.5) ** 2
    expected = -p.tau_drain * mu_r * (J - J_n) / (0.5 * s_d)
    pressure = SubField(pb.W.sub(1), pb.w).values()
    assert global_max(WORLD, np.abs(pressure - expected)) < 1e-8 * abs(expected)


def test_broken_points_store_their_fluid_at_any_time_step():
    """With crack_storage s > 0 the broken block's volume balance is S (p - p_n) + (J - J_n)
    + dt c p = 0 with S = s/mu_r, c = 1/(tau_drain mu_r): the pressure follows the
    recursion p_k = (S p_{k-1} - (J_k - J_{k-1}))/(S + dt c) from p_0 = 0, a storage that
    stays when dt is cut, unlike the drainage (which alone gives -tau_drain mu_r (J - J_n)/dt,
    the test above)."""
    p = CONTROLLED.with_overrides({"crack_storage": 2000.0})
    mu_r, _ = ClotModel(p).residual_moduli()
    pb, records = _drained_block(p.d_cri * (1.0 - 0.25 * p.f_res), top_moves=True, params=p)
    assert len(records) == 4
    S, dt_c = 2000.0 / mu_r, 0.5 / (p.tau_drain * mu_r)
    expected = 0.0
    for k in range(1, 5):
        J, J_n = (1.0 + 0.005 * k) ** 2, (1.0 + 0.005 * (k - 1)) ** 2
        expected = (S * expected - (J - J_n)) / (S + dt_c)
    pressure = SubField(pb.W.sub(1), pb.w).values()
    assert global_max(WORLD, np.abs(pressure - expected)) < 1e-8 * abs(expected)
    # the storage holds the pressure 41 % below the drained-only value after four steps (it
    # tends to it as the steps go on: with s = 200 the gap is 0.85 %)
    drained_only = -p.tau_drain * mu_r * ((1.02) ** 2 - (1.015) ** 2) / 0.5
    assert abs(expected - drained_only) > 0.3 * abs(drained_only)


def test_crack_storage_without_broken_points_is_refused():
    with pytest.raises(ValueError, match="crack_storage.*f_res"):
        CONTROLLED.with_overrides({"crack_storage": 1.0, "f_res": 0.0, "tau_drain": 0.0})


def test_permeability_cap_holds_opened_cells_near_k_of_the_cap():
    """permeability_cap J_k: k(J)/(1 + (J/J_k)^4)^(1/4) stays below k(J_k), tends to it for
    J >> J_k, is monotone, and moves intact material (J = 1) by 1.2/J_k^4 only; the UFL
    form the Darcy flux uses gives the same values as the floats."""
    from dolfinx import fem, mesh

    from clot_fenicsx.constitutive.permeability import Permeability

    plain = Permeability.from_parameters(preset("low"))
    for J_k in (5.0, 10.0):
        p = preset("low").with_overrides({"permeability_cap": J_k})
        capped = ClotModel(p).permeability
        J = np.geomspace(1.0, 1e4, 200)
        k = capped(J)
        assert np.all(np.diff(k) > 0.0)
        assert np.all(k < plain(J_k)) and k[-1] == pytest.approx(plain(J_k), rel=1e-12)
        assert plain(1e4) / k[-1] > 1e4 / J_k  # uncapped it grows faster than J
        assert capped(1.0) / plain(1.0) - 1.0 == pytest.approx(-1.2 / J_k**4, rel=0.02)
    msh = mesh.create_unit_square(WORLD, 1, 1)
    model = ClotModel(preset("low").with_overrides({"permeability_cap": 5.0}))
    for J in (1.0, 3.0, 428.0):
        value = integral(msh, model.permeability_of(fem.Constant(msh, J)), ufl.dx)
        assert value == pytest.approx(float(model.permeability_of(J)), rel=1e-12)


def test_permeability_cap_of_intact_material_is_refused():
    with pytest.raises(ValueError, match="permeability_cap = 1.5.*intact.*>= 2"):
        preset("low").with_overrides({"permeability_cap": 1.5})
    assert preset("low").with_overrides({"permeability_cap": 2.0}).permeability_cap == 2.0


def test_drain_onset_below_one_is_refused():
    with pytest.raises(ValueError, match="drain_onset"):
        CONTROLLED.with_overrides({"drain_onset": 0.5})


def test_drainage_needs_broken_points():
    with pytest.raises(ValueError, match="tau_drain = 0.001 needs broken points.*f_res > 0"):
        preset("middle").with_overrides({"tau_drain": 1e-3})


# --- the nonlocal equation of broken points (reference configuration) ----------------------------

def _ybar_rows(d_value, stretch):
    """The Ybar rows of the residual of a 1 x 1 mm block of the controlled clot with damage
    d_value everywhere, a non-uniform Ybar = 1 + x^2 + y and the homogeneous deformation
    x -> (stretch x, (1 + 0.3 (stretch - 1)) y)."""
    from clot_fenicsx import compat

    msh, tags, groups = tagged_rectangle(WORLD, 1.0, 1.0, 2, 2)
    conditions = [Displacement("left", 0), Displacement("bottom", 1)]
    pb = CoupledProblem(msh, tags, groups, ClotModel(CONTROLLED), conditions, prefix="ybrow_")
    pb.state.set("d", np.full_like(pb.state.get("d"), d_value))
    pb.state.commit()
    ybar = SubField(pb.W.sub(2), pb.w)
    ux, uy = SubField(pb.W.sub(0).sub(0), pb.w), SubField(pb.W.sub(0).sub(1), pb.w)
    a = pb.w.x.array
    a[ybar.owned] = 1.0 + ybar.x[:, 0] ** 2 + ybar.x[:, 1]
    a[ux.owned] = (stretch - 1.0) * ux.x[:, 0]
    a[uy.owned] = 0.3 * (stretch - 1.0) * uy.x[:, 1]
    pb.w.x.scatter_forward()
    x = compat.petsc_vector(pb.w)
    b = x.duplicate()
    pb.solver._residual(pb.solver.snes, x, b)
    return b.array[ybar.owned].copy()


def test_ybar_equation_of_broken_points_is_posed_in_the_reference_configuration():
    """At broken points (f = f_res/4: breaking weight 1) the Ybar equation does not depend
    on the deformation: its source is Y_sat and its volume and metric are the reference
    configuration's (in an opened crack the current metric of elements stretched to I1 ~
    1e3 made the Jacobian singular, docs/fracture.md "The nonlocal equation in broken
    elements"). At intact points it is the paper's current-configuration equation: the
    same stretch changes its rows by far more than round-off."""
    broken = CONTROLLED.d_cri * (1.0 - 0.25 * CONTROLLED.f_res)
    r1, r3 = _ybar_rows(broken, 1.0), _ybar_rows(broken, 3.0)
    scale = global_max(WORLD, np.abs(r1))
    assert scale > 0.0
    assert global_max(WORLD, np.abs(r3 - r1)) < 1e-12 * scale
    i1, i3 = _ybar_rows(0.0, 1.0), _ybar_rows(0.0, 3.0)
    assert global_max(WORLD, np.abs(i3 - i1)) > 0.1 * global_max(WORLD, np.abs(i1))
