"""Compression in the fibrin model: the readings of the fibre stretch Lambda_0 in the switches
H, H_TC^fib and H_TCA (``switch_stretch``; docs/model.md, "Compression"), the paper's
compression statements at a material point, and the non-equilibrium branch of the 'current'
swelling reading in volumetric compression (J_v must stay above n_0S).

Load cases (material-point driver, plane strain, drained where not stated otherwise):
confined F = diag(lambda, 1, 1) (oedometric), biaxial F = diag(lambda, lambda, 1), and the
plane-strain uniaxial undrained / drained cases.

The material-point tests are serial only (``skip_in_parallel``: on 2 ranks each rank would
repeat the same single-point computation); the finite-element ones run on 2 ranks too.
"""

from __future__ import annotations

import numpy as np
import pytest

from clot_fenicsx.constitutive import FibrinNetwork
from clot_fenicsx.material_point import run_history, run_uniaxial
from clot_fenicsx.parameters import ParameterError, preset

RATE = 1 / 400  # 1/s



def compress(point, params, case, lam_end, increment=0.01):
    n = int(round(abs(1.0 - lam_end) / increment))
    return run_uniaxial(params, case, RATE, lam_end, n, point=point(params))


def random_F(n, seed=3, plane=False, amplitude=0.35):
    rng = np.random.default_rng(seed)
    F = np.eye(3) + amplitude * rng.standard_normal((n, 3, 3))
    if plane:
        F[:, 2, :] = F[:, :, 2] = 0.0
        F[:, 2, 2] = 1.0
    return F


def invariants(F):
    C = np.einsum("nki,nkj->nij", F, F)
    I1 = np.trace(C, axis1=1, axis2=2)
    I2 = 0.5 * (I1**2 - np.einsum("nij,nij->n", C, C))
    return C, I1, I2, np.linalg.det(F)


# ------------------------------------------------------------------ the readings (numpy)
def test_option_is_validated():
    with pytest.raises(ParameterError) as exc:
        preset("middle").replace(switch_stretch="principle")
    msg = str(exc.value)
    assert "'principle'" in msg and "as_formed" in msg and "principal" in msg and "dry" in msg
    assert preset("middle").switch_stretch == "dry"


@pytest.mark.parametrize("swelling", ["reference", "current"])
def test_as_formed_reading(swelling):
    """Lambda_0 = (lambda_sw/lambda_sw0) sqrt(I1/3): 1 at F = I (the boundary between tension
    and compression is the stress-free state, Fig. 6a), never < 1 in isochoric states
    (I1 >= 3 J^(2/3)), < 1 in isotropic compression, and always above J_cp^(1/3) (reference) or
    J_cp^(2/3) (current) > Lambda_cri = 0.605: the buckling switch is unreachable."""
    p = preset("middle").replace(swelling=swelling, switch_stretch="as_formed")
    fb = FibrinNetwork.from_parameters(p)
    assert float(fb.switch_stretch_sq(3.0, 1.0)) == 1.0
    F = random_F(20000)
    _, I1, _, J = invariants(F)
    ok = J > p.J_cp
    I1, J = I1[ok], J[ok]
    Lam0_sq = fb.switch_stretch_sq(I1, J)
    floor = p.J_cp ** (2 / 3) if swelling == "reference" else p.J_cp ** (4 / 3)
    assert np.all(Lam0_sq >= floor * (1 - 1e-12)) and floor > p.Lambda_cri**2
    assert np.all(fb.switches(I1, J)[0] == 1.0)  # H_TCA = 1 everywhere
    assert np.any(Lam0_sq < 1.0) and np.any(Lam0_sq > 1.0)
    # isochoric (J = 1): never compressed
    G = random_F(2000, seed=4)
    G = G / np.cbrt(np.linalg.det(G))[:, None, None]
    G = G[np.linalg.det(G) > 0]
    _, I1i, _, Ji = invariants(G)
    H_TCA, H_TC, H = fb.switches(I1i, Ji)
    assert np.all(H == 1.0) and np.all(H_TC == 1.0)
    # isotropic compression F = s I: compressed (H = 0, H_TC = hbar_TC = 0)
    for s in (0.99, 0.9, 0.82):
        H_TCA, H_TC, H = fb.switches(3 * s * s, s**3)
        assert float(H) == 0.0 and float(H_TC) == p.hbar_TC and float(H_TCA) == 1.0


def test_principal_reading_matches_eigenvalues():
    """'principal': compressed iff no principal stretch exceeds 1 (the invariant test of
    FibrinNetwork.principal_switches against numpy eigenvalues), buckled iff compressed and the
    smallest principal stretch is below Lambda_cri; 3D random states and plane-strain ones
    (whose out-of-plane stretch is exactly 1), plus volumetric compression states."""
    p = preset("middle").replace(switch_stretch="principal", hbar_TC=0.25)
    fb = FibrinNetwork.from_parameters(p)
    F = np.concatenate([random_F(4000), random_F(4000, seed=5, plane=True),
                        0.8 * random_F(4000, seed=6, amplitude=0.1)])
    C, I1, I2, J = invariants(F)
    ok = J > 0.2
    C, I1, I2, J = C[ok], I1[ok], I2[ok], J[ok]
    c = np.linalg.eigvalsh(C)
    compressed = c.max(axis=1) <= 1.0
    buckled = compressed & (c.min(axis=1) < p.Lambda_cri**2)
    # away from the boundaries (round-off of the invariants decides within ~1e-12)
    clear = (np.abs(c.max(axis=1) - 1.0) > 1e-9) | (np.abs(c.max(axis=1) - 1.0) == 0.0)
    clear &= np.abs(c.min(axis=1) - p.Lambda_cri**2) > 1e-9
    assert compressed[clear].sum() > 300 and buckled[clear].sum() > 50
    assert (~compressed[clear]).sum() > 1000
    H_TCA, H_TC, H = fb.switches(I1, J, I2)
    assert np.array_equal(H[clear], np.where(compressed, 0.0, 1.0)[clear])
    assert np.array_equal(H_TC[clear], np.where(compressed, p.hbar_TC, 1.0)[clear])
    assert np.array_equal(H_TCA[clear], np.where(buckled, p.R_TC, 1.0)[clear])
    # plane strain: equibiaxial compression is compressed although lambda_3 = 1 exactly
    s = 0.8
    H_TCA, H_TC, H = fb.switches(2 * s * s + 1, s * s, s**4 + 2 * s * s)
    assert float(H) == 0.0 and float(H_TCA) == 1.0
    with pytest.raises(ValueError, match="I2"):
        fb.switches(3.0, 1.0)


# ------------------------------------------------------------------ the paper's statements
@pytest.mark.skip_in_parallel
@pytest.mark.ci_lane("chroot")
@pytest.mark.parametrize("case,lam_end", [("confined", 0.54), ("biaxial", 0.73)])
@pytest.mark.parametrize("reading", ["as_formed", "principal"])
def test_volumetric_compression_does_not_damage_fibrin(point, case, lam_end, reading):
    """'Compression cannot lead to irreversible damage of fibrin fibers' (hbar_TC = 0) and
    monomers unfold only in tension: in drained volumetric compression to J = 0.54 / 0.53
    (J_cp = 0.526) the fibrin neither damages nor drives damage (Y^fib = 0), lambda_fm stays 1,
    the blood cells still drive damage (Y^m > 0, below their threshold here). With
    hbar_TC = 1 the same history damages (the switch acts; less with 'principal', whose
    buckled fibrin below Lambda_cri stores R_TC times the energy); with the default reading
    'dry' it damages as well (d > 0.3)."""
    p = preset("middle").replace(switch_stretch=reading)
    r = compress(point, p, case, lam_end)
    assert r["J"][-1] < 0.55
    assert np.all(r["d"] == 0.0) and np.all(r["Y_fib"] == 0.0)
    assert np.all(r["lambda_fm"] == 1.0)
    assert np.all(r["H_TC"][1:] == 0.0) and np.all(r["H_unfold"][1:] == 0.0)
    assert np.all(r["Y_m"][1:] > 0.0) and r["Y_eqv"][-1] > 0.3
    on = compress(point, p.replace(hbar_TC=1.0), case, lam_end)
    assert on["d"][-1] > 0.2 and on["Y_fib"][-1] > 0.0
    dry = compress(point, p.replace(switch_stretch="dry"), case, lam_end)
    assert dry["d"][-1] > 0.3 and dry["lambda_fm"][-1] > 1.0005
    assert np.all(dry["H_TC"] == 1.0)


@pytest.mark.skip_in_parallel
@pytest.mark.ci_lane("host")
def test_buckling_below_lambda_cri_principal(point):
    """Fig. 6: fibres buckle and soften (H_TCA = R_TC) below Lambda_cri = 0.605. Reachable in
    the 'principal' reading in confined compression (lambda = J < 0.605 > J_cp): T11 drops by
    the factor of the fibrin energy there; R_TC = 1 removes the drop; in 'as_formed' the
    8-chain stretch stays above J^(1/3) > 0.8 and nothing buckles."""
    p = preset("middle").replace(switch_stretch="principal")
    r = compress(point, p, "confined", 0.55)
    below = r["lam"] < p.Lambda_cri
    assert below.sum() >= 4
    assert np.all(r["H_TCA"][below] == p.R_TC) and np.all(r["H_TCA"][~below] == 1.0)
    stiff = compress(point, p.replace(R_TC=1.0), "confined", 0.55)
    assert np.allclose(r["T11"][~below], stiff["T11"][~below], rtol=1e-12, atol=0)
    assert np.all(np.abs(r["T11"][below]) < 0.9 * np.abs(stiff["T11"][below]))
    a = compress(point, preset("middle"), "confined", 0.55)
    assert np.all(a["H_TCA"] == 1.0)
    assert np.array_equal(a["T11"], compress(point, preset("middle").replace(R_TC=1.0),
                                             "confined", 0.55)["T11"])


@pytest.mark.skip_in_parallel
def test_uniaxial_compression_is_not_fibre_compression(point):
    """Plane-strain uniaxial compression to lambda = 0.5 extends the network laterally
    (undrained lambda2 = 2; drained lambda2 ~ 1.38): no isotropic reading can call it
    compression (undrained it *is* the tension diag(2, 1/2, 1) rotated by 90 degrees, see
    test_return_map), so fibrin damages (d ~ 0.32 / 0.25) and lambda_fm grows in every
    reading. Undrained, the readings give identical results."""
    results = {}
    for reading in ("dry", "as_formed", "principal"):
        p = preset("middle").replace(switch_stretch=reading)
        results[reading] = {c: compress(point, p, c, 0.5, 0.02) for c in ("undrained",
                                                                           "drained")}
    for reading, rr in results.items():
        assert rr["undrained"]["d"][-1] > 0.3 and rr["drained"]["d"][-1] > 0.2, reading
        assert rr["drained"]["lam2"][-1] > 1.3
        assert rr["undrained"]["lambda_fm"][-1] > 1.004
        assert np.array_equal(rr["undrained"]["d"], results["dry"]["undrained"]["d"])


@pytest.mark.skip_in_parallel
@pytest.mark.parametrize("case", ["undrained", "drained"])
def test_tension_unchanged_by_reading(point, case):
    """Uniaxial tension never has I1 < 3 or all principal stretches <= 1 after the first step:
    the three readings give bit-identical tension curves (default swelling)."""
    t = np.linspace(0.0, 1.0, 41) / RATE
    lam = 1.0 + 2.0 * t * RATE
    ref = run_history(preset("middle").replace(switch_stretch="dry"), case, t, lam,
                      point=point(preset("middle").replace(switch_stretch="dry")))
    assert ref["d"][-1] > 0.3
    for reading in ("as_formed", "principal"):
        p = preset("middle").replace(switch_stretch=reading)
        r = run_history(p, case, t, lam, point=point(p))
        for key in ("T11", "lambda_fm", "d", "Y_eqv", "lam2"):
            assert np.array_equal(r[key], ref[key]), (reading, key)


# ------------------------------------------------------------------ the lagged switches (FE)
def test_switches_are_taken_at_F_switch():
    """In the finite-element forms the switches are evaluated at the committed deformation
    (``F_switch``), not at the iterate: a compressed iterate F (I1 < 3) with an unstretched
    committed state F_switch = I gets the tension switches (H_TC = H = 1); without F_switch
    it gets the compression ones (H_TC = hbar_TC = 0, H = 0)."""
    import ufl

    from clot_fenicsx.constitutive import ClotModel, MaterialState
    from clot_fenicsx.constitutive.evaluate import evaluate_scalar

    model = ClotModel(preset("middle").replace(switch_stretch="as_formed"))
    F = ufl.as_matrix([[0.8, 0.0, 0.0], [0.0, 0.8, 0.0], [0.0, 0.0, 1.0]])
    eye = ufl.Identity(3)

    def values(F_switch):
        s = MaterialState(F, eye, 1.0, 0.0, 0.5, F_switch=F_switch)
        return [evaluate_scalar(h) for h in model.switches_of(s)]

    assert values(None) == [1.0, 0.0, 0.0]
    assert values(eye) == [1.0, 1.0, 1.0]


def _compress_block(reading):
    """A drained 1 x 1 mm block (2 x 2 cells, middle clot) compressed biaxially in plane
    strain to J = 0.56 at 0.001 mm/s (right and top faces move in and drain)."""
    from helpers import global_max, tagged_rectangle
    from mpi4py import MPI

    from clot_fenicsx.boundary import Displacement, Drained
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

    world = MPI.COMM_WORLD
    msh, tags, groups = tagged_rectangle(world, 1.0, 1.0, 2, 2)
    conditions = [Displacement("left", 0), Displacement("bottom", 1),
                  Displacement("right", 0, rate=-0.001), Displacement("top", 1, rate=-0.001),
                  Drained("right"), Drained("top")]
    p = preset("middle").replace(switch_stretch=reading)
    pb = CoupledProblem(msh, tags, groups, ClotModel(p), conditions, prefix="blk_")
    records = Simulation(pb, TimeStepping(t_end=250.0, dt=25.0)).run()
    J = pb.layout.evaluator(pb.forms.J)()
    return (len(records), global_max(world, np.abs(J - 0.5625)),
            global_max(world, pb.state.get("d")), global_max(world, pb.state.get("lam_fm")))


def test_volumetric_compression_of_a_block():
    """The finite-element counterpart of the material-point statement: with 'as_formed' a
    drained block compressed to J = 0.56 takes every step without a cut-back, its fibrin
    neither damages nor unfolds (lambda_fm moves only in the first step, whose switches
    are those of the unstretched committed state: < 1e-5), while with 'dry' the same
    compression damages it (d > 0.3) and unfolds monomers (lambda_fm - 1 > 5e-4)."""
    steps, dJ, d, lam = _compress_block("as_formed")
    assert steps == 10 and dJ < 2e-3
    assert d == 0.0 and 1.0 <= lam < 1.0 + 1e-5
    steps, dJ, d, lam = _compress_block("dry")
    assert steps == 10 and dJ < 2e-3
    assert d > 0.3 and lam > 1.0 + 5e-4


# ------------------------------------------------------------------ current swelling, J_v
def test_current_swelling_neq_branch_stress_free_at_Be_identity():
    """The cause of J_v < n_0S: with swelling = 'current' the non-equilibrium branch must be
    stress-free at Be = I for every J, else viscous flow relaxes a swelling stress by a
    volumetric viscous strain. Kirchhoff tau_neq at Be = I (Cv^{-1} = C^{-1}), J = 0.6 .. 1.4."""
    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    from clot_fenicsx import compat
    from clot_fenicsx.constitutive import ClotModel, MaterialState

    p = preset("middle").replace(swelling="current")
    m = ClotModel(p)
    mesh = compat.unit_square(MPI.COMM_SELF, 1, 1, cell="quadrilateral")
    F = fem.Constant(mesh, np.eye(3))
    Cv = fem.Constant(mesh, np.eye(3))
    s = MaterialState(F, Cv, 1.02, 0.0, p.n_0S * ufl.sqrt(ufl.det(Cv)))
    tau = m.kirchhoff_neq(s)
    expr = compat.expression(ufl.as_vector([tau[i, j] for i in range(3) for j in range(3)]),
                             compat.quadrature_points(mesh.topology.cell_type, 1),
                             name="test_compression_tau")
    cells = np.array([0], dtype=np.int32)
    for Fv in (np.diag([0.8, 0.75, 1.0]), 0.85 * np.eye(3), np.diag([1.3, 1.0, 1.08])):
        F.value[:] = Fv
        Cv.value[:] = np.linalg.inv(Fv.T @ Fv)
        t = compat.evaluate_expression_on_cells(expr, cells, mesh=mesh)[0, 0]
        assert np.max(np.abs(t)) < 1e-12 * p.mu_fib, Fv


@pytest.mark.skip_in_parallel
@pytest.mark.parametrize("load", ["biaxial", "isotropic"])
def test_current_swelling_volumetric_compression_to_compaction(point, load):
    """swelling = 'current', drained volumetric compression at 1/400 1/s down to J = 0.527
    (J_cp = 0.526): every step finite, J_v between J and 1, J_cp^e = n_0S/J_v < 1 (it used to
    end in Y_eqv = NaN at J ~ 0.58-0.60 with J_v < n_0S)."""
    p = preset("middle").replace(swelling="current", switch_stretch="as_formed")
    mp = point(p)
    mp.reset()
    s_end = 0.527 ** 0.5 if load == "biaxial" else 0.527 ** (1 / 3)
    ss = np.linspace(1.0, s_end, 61)
    dt = (ss[0] - ss[1]) / RATE
    for s_ in ss[1:]:
        F = np.diag([s_, s_, 1.0]) if load == "biaxial" else s_ * np.eye(3)
        v = mp.solve(F, dt)
        mp.commit()
        J = np.linalg.det(F)
        J_v = 1.0 / np.sqrt(np.linalg.det(mp.committed("Cv_inv")))
        assert np.isfinite(v.Y_eqv) and np.all(np.isfinite(v.T_E))
        assert J < J_v < 1.0 and p.n_0S / J_v < 1.0
    assert J < 0.5275 and v.d == 0.0 and v.lam_fm == 1.0


@pytest.mark.skip_in_parallel
def test_cli_confined_compression(tmp_path):
    """``clot-fenicsx material-point --case confined --stretch-max 0.6``: a compression ramp
    from the command line; the CSV shows no damage and lambda_fm = 1 with
    ``--set switch_stretch=as_formed`` (the faithful reading), and
    with ``--set switch_stretch=dry`` damage."""
    from clot_fenicsx.cli import main

    out = {}
    for reading in ("as_formed", "dry"):
        path = tmp_path / f"{reading}.csv"
        rc = main(["material-point", "--case", "confined", "--stretch-rate", "0.0025",
                   "--stretch-max", "0.6", "--steps", "20", "--out", str(path),
                   "--set", f"switch_stretch={reading}"])
        assert rc == 0
        out[reading] = np.genfromtxt(path, delimiter=",", names=True)
    a, d = out["as_formed"], out["dry"]
    assert a["lam"][-1] == pytest.approx(0.6) and np.allclose(a["J"], a["lam"])
    assert np.all(a["d"] == 0.0) and np.all(a["lambda_fm"] == 1.0) and np.all(a["T11"][1:] < 0)
    assert d["d"][-1] > 0.2 and d["lambda_fm"][-1] > 1.0
