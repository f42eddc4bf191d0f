"""The clot free energy and everything derived from it (clot_fenicsx.constitutive).

States are set through ``fem.Constant``\\ s (F, Cv^{-1}, lambda_fm, d) of one compiled
Expression per parameter set (module-scoped fixtures), on a one-cell COMM_SELF mesh, so the
tests are valid serially and under ``mpirun -n 2``. The reference formulas below (printed
stresses of the paper, permeability) are typed in from the paper, in numpy, with their own
inverse Langevin function: nothing is taken from the code under test.

Serial only (``skip_in_parallel``): on 2 ranks each rank would only repeat the same one-cell
computation. The compiled point under MPI is tested by test_material_point's parallel tests
and by the distributed fit (test_fit).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from clot_fenicsx.parameters import preset

try:
    import mpmath
except ImportError:  # pragma: no cover
    mpmath = None

pytestmark = pytest.mark.skip_in_parallel

PRESETS = ("low", "middle", "high")


# ------------------------------------------------------------------ independent references
def inverse_langevin_ref(x: float) -> float:
    """Root of coth(b) - 1/b = x by bisection (float64; series below b = 1e-3)."""
    def L(b):
        return b / 3 - b**3 / 45 + 2 * b**5 / 945 if b < 1e-3 else 1 / math.tanh(b) - 1 / b

    lo, hi = 0.0, 3.0 / (1.0 - x) + 3.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if L(mid) < x else (lo, mid)
    return 0.5 * (lo + hi)


def zeta_printed(J, J_cp):
    """equ:zeta / equ:zeta_neq: zeta = J_cp [1 - J / (J^2 + J_cp^2/(1 - J_cp) (J - 1))]."""
    return J_cp * (1.0 - J / (J * J + J_cp**2 / (1.0 - J_cp) * (J - 1.0)))


def lambda_cp_printed(lam_l, J_cp):
    """equ:XI_lambda_cp (2nd part): lambda_cp = lambda_l [1 + J_cp (1 + J_cp^2/(1 - J_cp))]^-1."""
    return lam_l / (1.0 + J_cp * (1.0 + J_cp**2 / (1.0 - J_cp)))


def switches_reference(p, F):
    """(H_TCA, H_TC, H) of the ``switch_stretch`` reading, written independently of the
    package from the principal stretches (numpy eigenvalues; docs/model.md, "Compression")."""
    J = np.linalg.det(F)
    c = np.linalg.eigvalsh(F.T @ F)  # squared principal stretches
    ratio = J ** (2.0 / 3.0) if p.swelling == "current" else 1.0  # (lambda_sw/lambda_sw0)^2
    if p.switch_stretch == "principal":
        compressed = ratio * c.max() <= 1.0 + 1e-12
        buckled = compressed and ratio * c.min() < p.Lambda_cri**2
        return (p.R_TC if buckled else 1.0, p.hbar_TC if compressed else 1.0,
                0.0 if compressed else 1.0)
    lam_sw_sq = p.n_0S ** (-2.0 / 3.0) * ratio
    Lam0_sq = (lam_sw_sq if p.switch_stretch == "dry" else ratio) * c.sum() / 3.0
    return (p.R_TC if Lam0_sq < p.Lambda_cri**2 else 1.0,
            p.hbar_TC if Lam0_sq < 1.0 else 1.0, 0.0 if Lam0_sq < 1.0 else 1.0)


def printed_cauchy(p, F, Cv_inv, lam_fm, d):
    """T_E = T_eq^fib + T_neq^fib + T_eq^m as printed: equ:effective_solid_stress_eq,
    equ:effective_solid_stress_neq and equ:Cauchy_effective_PG_comp, with the readings of
    docs/model.md readings 1 (rho_0S^S throughout), 2 (zero-stress coefficient with
    Lambda_0 = n_0S^(-1/3)/lambda_fm), 3 (lambda_sw at n_0S), 5 (H_TCA), 13 (cells literal)."""
    Id = np.eye(3)
    n0S, sqn = p.n_0S, math.sqrt(p.n_monomer)
    J = np.linalg.det(F)
    B = F @ F.T
    Be = F @ Cv_inv @ F.T
    I1, I1e = np.trace(B), np.trace(Be)
    Je = math.sqrt(np.linalg.det(Be))
    J_cp_e = n0S * math.sqrt(np.linalg.det(Cv_inv))  # n_0S / J_v
    lam_sw = n0S ** (-1.0 / 3.0)
    H_TCA, H_TC, _ = switches_reference(p, F)  # docs/model.md readings 4, 5, 9, 17
    f_fib = 1.0 - H_TC * d / p.d_cri
    f_m = 1.0 - d / p.d_cri
    Lam = lam_sw * math.sqrt(I1 / 3.0) / lam_fm  # equ:decomposition_stretch_specific
    Lam_e = lam_sw * math.sqrt(I1e / 3.0) / lam_fm  # equ:decomposition_stretch_specific_neq
    Lam_0 = lam_sw / lam_fm  # undeformed-state fibre stretch (item 4)
    beta = inverse_langevin_ref(Lam / sqn)
    beta_e = inverse_langevin_ref(Lam_e / sqn)
    beta_0 = inverse_langevin_ref(Lam_0 / sqn)
    A = n0S ** (-2.0 / 3.0) * lam_fm ** (-2.0) * sqn / 3.0
    lcp = lambda_cp_printed(p.lambda_fib, p.J_cp)
    lcp_e = lambda_cp_printed(p.lambda_e_fib, J_cp_e)
    lcp_m = lambda_cp_printed(p.lambda_m, p.J_cp)
    lnJ, lnJe = math.log(J), math.log(Je)
    T_eq = H_TCA * p.n_fib * f_fib / J * (
        n0S * p.mu_fib * A * beta / Lam * B
        - n0S * p.mu_fib * A * beta_0 / Lam_0 * Id
        + lcp * (0.5 * (lnJ + J * (J - 1.0)) + zeta_printed(J, p.J_cp)) * Id)
    T_neq = H_TCA * p.n_fib * f_fib / J * (
        n0S * p.mu_e_fib * A * beta_e / Lam_e * Be
        - n0S * p.mu_e_fib * A * beta_0 / Lam_0 * Id
        + lcp_e * (0.5 * (lnJe + Je * (Je - 1.0)) + zeta_printed(Je, J_cp_e)) * Id)
    T_m = (1.0 - p.n_fib) * f_m / J * (
        p.mu_m * B - p.mu_m * Id + lcp_m * (lnJ + zeta_printed(J, p.J_cp)) * Id)
    return T_eq + T_neq + T_m


def permeability_printed(p, n_F):
    """equ:permeability with eta_F in MPa s (docs/model.md reading 11): k in mm^2/(MPa s)."""
    n_S = 1.0 - n_F
    n_m = 1.0 - p.n_fib
    D_eqv = 2.0 / (1.0 / ((p.n_fib * n_S) ** (-1.0 / 3.0) * p.D_fib)
                   + 1.0 / ((n_m * n_S) ** (-1.0 / 3.0) * p.D_m))
    return D_eqv**2 / (64.0 * n_S**1.5 * (1.0 + 56.0 * n_S**3) * p.eta_F)


# ------------------------------------------------------------------ compiled point evaluator
class PointExpressions:
    """W, T_E, P_E (chain rule), dW/dF (ufl.diff on F), Y's, dW/dlambda_fm, k(J) at a state
    given by Constants; one Expression, compiled once."""

    def __init__(self, params):
        import ufl
        from dolfinx import fem
        from mpi4py import MPI

        from clot_fenicsx import compat
        from clot_fenicsx.constitutive import ClotModel, MaterialState

        self.params = params
        self.model = m = ClotModel(params)
        mesh = compat.unit_square(MPI.COMM_SELF, 1, 1, cell="quadrilateral")
        self.F = fem.Constant(mesh, np.eye(3))
        self.Cv = fem.Constant(mesh, np.eye(3))
        self.lam = fem.Constant(mesh, 1.0)
        self.d = fem.Constant(mesh, 0.0)
        Fv = ufl.variable(self.F)
        s = MaterialState(Fv, self.Cv, self.lam, self.d, params.n_0S * ufl.sqrt(ufl.det(self.Cv)))
        W = m.energy(s)
        Y_fib, Y_m, Y_eqv = m.driving_forces(s)
        dW_dlam, _ = m.monomer_driving_force(s)
        points = compat.quadrature_points(mesh.topology.cell_type, 1)
        # Two Expressions: one holding both effective_cauchy and effective_first_piola takes
        # ~300 s to compile with FFCx 0.5 (each alone < 1 s), so P_E gets its own.
        parts = [W, m.effective_cauchy(s), ufl.diff(W, Fv), Y_fib, Y_m, Y_eqv, dW_dlam,
                 m.permeability_of(ufl.det(Fv))]
        self._expr = compat.expression(_flatten(parts), points, name="test_constitutive")
        self._expr_P = compat.expression(_flatten([m.effective_first_piola(s)]), points,
                                         name="test_constitutive_P")
        self._cells = np.array([0], dtype=np.int32)
        self._compat = compat
        self._mesh = mesh

    def __call__(self, F, Cv_inv=None, lam_fm=1.0, d=0.0, piola=False) -> dict:
        self.F.value[:] = F
        self.Cv.value[:] = np.eye(3) if Cv_inv is None else Cv_inv
        self.lam.value = lam_fm
        self.d.value = d
        ev = self._compat.evaluate_expression_on_cells
        v = ev(self._expr, self._cells, mesh=self._mesh)[0, 0]
        out = {"W": v[0], "T": v[1:10].reshape(3, 3), "P_direct": v[10:19].reshape(3, 3),
               "Y_fib": v[19], "Y_m": v[20], "Y_eqv": v[21], "dW_dlam": v[22], "k": v[23]}
        if piola:
            out["P"] = ev(self._expr_P, self._cells, mesh=self._mesh)[0, 0].reshape(3, 3)
        return out


def _flatten(parts):
    import ufl

    comps = []
    for e in parts:
        comps.extend([e] if e.ufl_shape == () else [e[i, j] for i in range(3) for j in range(3)])
    return ufl.as_vector(comps)


@pytest.fixture(scope="module")
def middle():
    return PointExpressions(preset("middle"))


@pytest.fixture(scope="module", params=PRESETS)
def each_preset(request):
    return PointExpressions(preset(request.param))


@pytest.fixture(scope="module")
def current_swelling():
    return PointExpressions(preset("middle").replace(swelling="current"))


def random_states(n: int, seed: int = 7):
    """Random admissible states: J > J_cp, Cv^{-1} SPD, lambda_fm in [1, 1.3], d < 0.6."""
    rng = np.random.default_rng(seed)
    states = []
    while len(states) < n:
        F = np.eye(3) + 0.35 * rng.standard_normal((3, 3))
        if not 0.75 < np.linalg.det(F) < 2.5:
            continue
        A = 0.25 * rng.standard_normal((3, 3))
        w, Q = np.linalg.eigh(A + A.T)
        Cv_inv = Q @ np.diag(np.exp(w)) @ Q.T
        states.append((F, Cv_inv, 1.0 + 0.3 * rng.random(), 0.6 * rng.random()))
    # plus plane-strain states of the material-point driver (stretch, no viscous flow)
    for lam in (1.5, 3.0):
        states.append((np.diag([lam, 1.0 / lam, 1.0]), np.eye(3), 1.01, 0.3))
    return states


def rel_err(a, b):
    return np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300)


# ------------------------------------------------------------------ reference state
def test_reference_state_is_stress_free(each_preset):
    """F = I, p = 0, lambda_fm = 1, Be = I, d = 0: no stress, no energy, no driving forces
    (the zero-stress terms of docs/model.md reading 2 cancel the entropic stress exactly)."""
    ev = each_preset
    v = ev(np.eye(3))
    scale = ev.params.mu_fib
    assert abs(v["W"]) < 1e-15
    assert np.max(np.abs(v["T"])) < 1e-10 * scale
    assert abs(v["Y_eqv"]) < 1e-12 and abs(v["dW_dlam"]) < 1e-12 * scale


def test_reference_state_stress_free_current_swelling(current_swelling):
    """The 'current' swelling option (docs/model.md reading 3) keeps F = I stress-free too."""
    v = current_swelling(np.eye(3))
    assert np.max(np.abs(v["T"])) < 1e-10 * current_swelling.params.mu_fib


def test_stress_nonzero_away_from_reference(middle):
    """Guard against a vacuous zero: a 10 % plane-strain stretch gives a tensile T11."""
    v = middle(np.diag([1.1, 1.0 / 1.1, 1.0]))
    assert v["T"][0, 0] - v["T"][1, 1] > 1e-3 * middle.params.mu_fib


# ------------------------------------------------------------------ objectivity, symmetry
def _rotation(rng):
    Q, R = np.linalg.qr(rng.standard_normal((3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    return Q if np.linalg.det(Q) > 0 else -Q


def test_cauchy_stress_symmetric(middle):
    for F, Cv, lam, d in random_states(6):
        T = middle(F, Cv, lam, d)["T"]
        assert np.max(np.abs(T - T.T)) <= 1e-12 * np.max(np.abs(T))


def test_objectivity(middle):
    """T(QF) = Q T(F) Q^T and W(QF) = W(F) (Cv^{-1} is a reference-configuration tensor)."""
    rng = np.random.default_rng(3)
    for F, Cv, lam, d in random_states(6):
        Q = _rotation(rng)
        a = middle(F, Cv, lam, d)
        b = middle(Q @ F, Cv, lam, d)
        assert b["W"] == pytest.approx(a["W"], rel=1e-12)
        assert rel_err(b["T"], Q @ a["T"] @ Q.T) < 1e-11
        assert b["Y_eqv"] == pytest.approx(a["Y_eqv"], rel=1e-12)


# ------------------------------------------------------------------ stress = dW/dF
def _fd_piola(ev, F, Cv, lam, d, h=1e-6):
    P = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            E = np.zeros((3, 3))
            E[i, j] = h
            P[i, j] = (ev(F + E, Cv, lam, d)["W"] - ev(F - E, Cv, lam, d)["W"]) / (2 * h)
    return P


@pytest.mark.parametrize("which", ["reference", "current"])
def test_stress_is_derivative_of_energy(middle, current_swelling, which):
    """Chain-rule P_E = central finite difference of W in F (1e-6 rel.) = ufl.diff(W, F)."""
    ev = middle if which == "reference" else current_swelling
    for F, Cv, lam, d in random_states(4, seed=11):
        v = ev(F, Cv, lam, d, piola=True)
        assert rel_err(v["P"], _fd_piola(ev, F, Cv, lam, d)) < 1e-6
        assert rel_err(v["P"], v["P_direct"]) < 1e-12
        J = np.linalg.det(F)
        assert rel_err(v["T"], v["P"] @ F.T / J) < 1e-12


def test_stress_matches_printed_formulas(middle):
    """AD stress = the paper's printed equ:effective_solid_stress_eq + _neq +
    equ:Cauchy_effective_PG_comp (default swelling reading), to 1e-6 relative; the random
    states include compressed ones (I1 < 3: H_TC = hbar_TC = 0, so f^fib = 1)."""
    p = middle.params
    states = random_states(8, seed=5) + [
        (np.diag([0.8, 0.85, 1.0]), np.eye(3), 1.0, 0.3),
        (0.85 * np.eye(3), np.diag([1.05, 1.05, 1.1]), 1.02, 0.2)]
    assert sum(np.trace(F.T @ F) < 3.0 for F, *_ in states) >= 2
    for F, Cv, lam, d in states:
        T = middle(F, Cv, lam, d)["T"]
        assert rel_err(T, printed_cauchy(p, F, Cv, lam, d)) < 1e-6


@pytest.mark.parametrize("reading", ["dry", "principal"])
def test_stress_matches_printed_formulas_other_readings(reading):
    """The same with the switch readings 'dry' and 'principal' (switches from numpy
    eigenvalues), at random states and at compressed ones (volumetric, plane strain,
    oedometric below Lambda_cri)."""
    p = preset("middle").replace(switch_stretch=reading)
    ev = PointExpressions(p)
    states = random_states(6, seed=11) + [
        (np.diag([0.8, 0.85, 1.0]), np.eye(3), 1.0, 0.3),
        (np.diag([0.58, 1.0, 1.0]), np.eye(3), 1.0, 0.3),
        (0.85 * np.eye(3), np.diag([1.05, 1.05, 1.1]), 1.02, 0.2)]
    for F, Cv, lam, d in states:
        T = ev(F, Cv, lam, d)["T"]
        assert rel_err(T, printed_cauchy(p, F, Cv, lam, d)) < 1e-6


def test_current_swelling_differs_from_printed(current_swelling):
    """With lambda_sw at the current n^S the stress is no longer the printed one (item 3):
    the option really changes the model (at J != 1)."""
    p = current_swelling.params
    F = np.diag([1.3, 1.1, 1.0])
    T = current_swelling(F)["T"]
    assert rel_err(T, printed_cauchy(p, F, np.eye(3), 1.0, 0.0)) > 1e-3


# ------------------------------------------------------------------ damage driving force
def test_damage_driving_force(middle):
    """Y^i = -(1/J) dW^i/dd: W is linear in d with f = 1 - d/d_cri, so
    Y^fib + Y^m = W(d = 0) / (J d_cri) (H_TC = 1 in tension), and Y_eqv follows
    equ:equivalent_driving_force."""
    p = middle.params
    F = np.diag([1.6, 1.2, 1.0])
    v0 = middle(F, np.eye(3), 1.0, 0.0)
    v1 = middle(F, np.eye(3), 1.0, 0.4)
    J = np.linalg.det(F)
    assert v0["Y_fib"] + v0["Y_m"] == pytest.approx(v0["W"] / (J * p.d_cri), rel=1e-12)
    assert v1["Y_eqv"] == pytest.approx(v0["Y_eqv"], rel=1e-12)  # independent of d
    Y_eqv = (v0["Y_fib"] / (p.n_fib**p.hbar * p.Y0_fib)
             + p.varpi * v0["Y_m"] / ((1 - p.n_fib) ** p.hbar * p.Y0_m))
    assert v0["Y_eqv"] == pytest.approx(Y_eqv, rel=1e-12)
    assert v0["Y_fib"] > 0 and v0["Y_m"] > 0
    # the energy degrades linearly: W(d) = (1 - d/d_cri) W(0) in tension
    assert v1["W"] == pytest.approx((1 - 0.4 / p.d_cri) * v0["W"], rel=1e-12)


def test_damage_law_numpy():
    """d(Ybar) = max(d_n, d_cri (1 - exp(-b <Ybar - 1>))) (equ:dam_model, reading 8) and
    the interaction function t(0) = 1, t(1) = t_min (equ:transient_nonlocal_function)."""
    from clot_fenicsx.constitutive import Damage

    p = preset("middle")
    dm = Damage.from_parameters(p)
    Y = np.array([0.0, 0.5, 1.0, 2.0, 10.0, 1e4])
    d = dm.damage_from_driving_force(Y, np.zeros_like(Y))
    assert np.all(d[:3] == 0.0)
    assert d[3] == pytest.approx(p.d_cri * (1 - math.exp(-p.b_S)), rel=1e-14)
    assert np.all(np.diff(d) >= 0) and np.all(d[:-1] < p.d_cri) and d[-1] <= p.d_cri
    assert d[-1] == pytest.approx(p.d_cri, rel=1e-12)  # exp(-700) underflows: d = d_cri
    # irreversibility: a smaller Ybar keeps the old damage
    assert dm.damage_from_driving_force(np.array(0.5), np.array(0.3)) == 0.3
    assert dm.interaction(0.0) == pytest.approx(1.0, abs=1e-14)
    assert dm.interaction(p.d_cri) == pytest.approx(p.t_min, abs=1e-14)
    assert dm.regularization(0.0) == pytest.approx(p.cd0_over_beta, rel=1e-14)


# ------------------------------------------------------------------ permeability
@pytest.mark.parametrize("name, expected", [("low", 22.1), ("middle", 13.4), ("high", 9.4)])
def test_reference_permeability(name, expected):
    """k at n_F = 1 - n_0S: ~22.1, 13.4, 9.4 mm^2/(MPa s) (docs/model.md reading 11), from an
    independent transcription of equ:permeability; the model's numpy path agrees."""
    from clot_fenicsx.constitutive import Permeability

    p = preset(name)
    k_ref = permeability_printed(p, 1.0 - p.n_0S)
    assert k_ref == pytest.approx(expected, abs=0.05)
    assert Permeability.from_parameters(p).reference == pytest.approx(k_ref, rel=1e-12)
    # k times a modulus of ~0.015 MPa is the paper's effective diffusivity ~2e-7 m^2/s
    assert 1e-7 < k_ref * 0.015 * 1e-6 < 4e-7


def test_permeability_ufl(each_preset):
    """The UFL path k(J) at J = 1 equals the reference value; swelling (J > 1) opens pores."""
    p = each_preset.params
    k1 = each_preset(np.eye(3))["k"]
    assert k1 == pytest.approx(permeability_printed(p, 1.0 - p.n_0S), rel=1e-12)
    F = np.diag([1.2, 1.1, 1.0])
    k2 = each_preset(F)["k"]
    J = np.linalg.det(F)
    assert k2 == pytest.approx(permeability_printed(p, 1.0 - p.n_0S / J), rel=1e-12)
    assert k2 > k1


# ------------------------------------------------------------------ switches
def test_fibres_never_compressed_in_dry_reading():
    """With Lambda_0 = lambda_sw sqrt(I1/3) (switch_stretch = 'dry', the default) and
    lambda_sw at n_0S, Lambda_0^2 = n_0S^(-2/3) I1/3 >= (J/n_0S)^(2/3) > 1 for every
    admissible J > J_cp = n_0S (I1/3 >= J^(2/3)): H = H_TC = H_TCA = 1 always, so R_TC,
    Lambda_cri and hbar_TC have no effect (docs/model.md readings 4, 5, 9, 17); they act only
    with swelling = 'current' (see test_return_map) or another reading (test_compression)."""
    from clot_fenicsx.constitutive import FibrinNetwork

    p = preset("middle").replace(switch_stretch="dry")
    fb = FibrinNetwork.from_parameters(p)
    rng = np.random.default_rng(1)
    Fs = np.eye(3) + 0.5 * rng.standard_normal((20000, 3, 3))
    J = np.linalg.det(Fs)
    Fs, J = Fs[J > p.J_cp], J[J > p.J_cp]
    I1 = np.einsum("nij,nij->n", Fs, Fs)
    Lam0_sq = fb.rigid_stretch_sq(I1, J)
    assert Fs.shape[0] > 5000 and np.all(Lam0_sq > 1.0)
    assert np.array_equal(Lam0_sq, fb.switch_stretch_sq(I1, J))
    assert all(np.all(H == 1.0) for H in fb.switches(I1, J))
    # the infimum, isotropic compaction to J = J_cp, is exactly 1
    assert float(fb.rigid_stretch_sq(3 * p.J_cp ** (2 / 3), p.J_cp)) == pytest.approx(1.0)
    # with the current swelling the switches are reachable: F = diag(0.8, 0.8, 1)
    fc = FibrinNetwork.from_parameters(p.replace(swelling="current"))
    assert float(fc.rigid_stretch_sq(0.64 + 0.64 + 1.0, 0.64)) < 1.0
