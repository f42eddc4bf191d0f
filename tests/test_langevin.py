"""Inverse Langevin function and the chain entropy term (clot_fenicsx.constitutive.langevin).

The reference is independent of langevin.py's code path: the root of coth(b) - 1/b = x found by
mpmath at 40 digits (or, without mpmath, by bisection on a float64 Langevin function with its
own series for small b). Both the numpy path and a compiled UFL Expression are checked.
Valid serially and under ``mpirun -n 2`` (every rank uses its own one-cell COMM_SELF mesh).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from clot_fenicsx.constitutive.backend import NUMPY
from clot_fenicsx.constitutive.langevin import chain_entropy_term, inverse_langevin, langevin

try:
    import mpmath
except ImportError:  # pragma: no cover - mpmath comes with Debian's sympy stack
    mpmath = None


def _langevin_float(b: float) -> float:
    if b < 1e-3:  # coth b - 1/b = b/3 - b^3/45 + 2 b^5/945 - ...
        return b / 3.0 - b**3 / 45.0 + 2.0 * b**5 / 945.0
    return 1.0 / math.tanh(b) - 1.0 / b


def reference_inverse_langevin(x: float) -> float:
    """beta with L(beta) = x, to ~1e-15 relative (independent of the code under test)."""
    if x == 0.0:
        return 0.0
    if mpmath is not None:
        with mpmath.workdps(40):
            xm = mpmath.mpf(x)
            f = lambda b: mpmath.coth(b) - 1 / b - xm  # noqa: E731
            lo, hi = mpmath.mpf(3) * xm * 0.5, 3 * xm / (1 - xm * xm) + 1  # L(lo) < x < L(hi)
            root = mpmath.findroot(f, (lo, hi), solver="anderson")
            return float(root)
    lo, hi = 0.0, 3.0 / (1.0 - x) + 3.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _langevin_float(mid) < x:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


# grid: both sides of the series switch (2e-3), small, moderate and near-locking arguments
X_ACCURATE = np.concatenate([
    [1e-8, 1e-5, 1e-4, 1.999e-3, 2.0e-3, 2.001e-3, 5e-3],
    np.linspace(0.01, 0.95, 95),
])
X_NEAR_LOCK = np.array([0.96, 0.97, 0.98, 0.99, 0.995, 0.998, 0.999])


@pytest.fixture(scope="module")
def reference():
    xs = np.concatenate([X_ACCURATE, X_NEAR_LOCK])
    return {float(x): reference_inverse_langevin(float(x)) for x in xs}


def test_reference_is_a_root(reference):
    """Guard for the reference itself: L(beta_ref) = x to float accuracy."""
    for x, b in reference.items():
        assert _langevin_float(b) == pytest.approx(x, rel=1e-13)


def test_numpy_inverse_langevin_accuracy(reference):
    """Relative error <= 1e-8 on (0, 0.95] (the module claims < 4e-10 up to 0.999)."""
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        beta = inverse_langevin(X_ACCURATE)
    ref = np.array([reference[float(x)] for x in X_ACCURATE])
    rel = np.abs(beta - ref) / ref
    assert rel.max() <= 1e-8, f"max rel. error {rel.max():.2e} at x = {X_ACCURATE[rel.argmax()]}"


def test_numpy_inverse_langevin_near_locking(reference):
    """Finite, overflow-free and still accurate up to x = 0.999 (beta ~ 1000)."""
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        beta = inverse_langevin(X_NEAR_LOCK)
        chi, _ = chain_entropy_term(X_NEAR_LOCK * math.sqrt(216.0), 216)
    assert np.all(np.isfinite(beta)) and np.all(np.isfinite(chi))
    ref = np.array([reference[float(x)] for x in X_NEAR_LOCK])
    assert np.max(np.abs(beta - ref) / ref) <= 1e-8
    # near locking beta ~ 1/(1 - x): the hallmark of the inverse Langevin singularity
    assert beta[-1] == pytest.approx(1.0 / (1.0 - 0.999), rel=2e-3)


def test_inverse_langevin_at_zero_and_small_x():
    with np.errstate(all="ignore"):
        assert float(inverse_langevin(np.array(0.0))) == 0.0
    x = 1e-6
    assert float(inverse_langevin(np.array(x))) == pytest.approx(3.0 * x, rel=1e-11)


def test_langevin_roundtrip():
    """L(L^-1(x)) = x with the module's own Langevin function (consistency of both)."""
    x = np.linspace(0.02, 0.999, 400)  # below, coth b - 1/b itself loses digits
    assert np.max(np.abs(langevin(inverse_langevin(x)) - x) / x) < 1e-10


# -------------------------------------------------------------------- compiled UFL path
@pytest.fixture(scope="module")
def ufl_langevin():
    """One compiled Expression (beta, chi, dchi/dLambda) of a Constant argument Lambda."""
    import ufl
    from dolfinx import fem
    from mpi4py import MPI

    from clot_fenicsx import compat
    from clot_fenicsx.constitutive.backend import ufl_backend

    n = 216
    mesh = compat.unit_square(MPI.COMM_SELF, 1, 1, cell="quadrilateral")
    Lam = fem.Constant(mesh, 1.0)
    Lv = ufl.variable(Lam)
    chi, beta = chain_entropy_term(Lv, n, ufl_backend())
    expr = compat.expression(ufl.as_vector([beta, chi, ufl.diff(chi, Lv)]),
                             compat.quadrature_points(mesh.topology.cell_type, 1),
                             name="test_langevin")

    def evaluate(x: float):
        Lam.value = x * math.sqrt(n)
        return compat.evaluate_expression_on_cells(expr, np.array([0], dtype=np.int32),
                                                   mesh=mesh)[0, 0]

    return evaluate, n


def test_ufl_inverse_langevin_accuracy(ufl_langevin, reference):
    evaluate, _ = ufl_langevin
    for x in np.concatenate([X_ACCURATE, X_NEAR_LOCK]):
        beta = evaluate(float(x))[0]
        assert np.isfinite(beta)
        assert abs(beta - reference[float(x)]) <= 1e-8 * reference[float(x)], x


def test_ufl_matches_numpy_path(ufl_langevin):
    evaluate, n = ufl_langevin
    for x in (1e-4, 0.01, 0.1, 0.5, 0.9, 0.999):
        beta, chi, _ = evaluate(x)
        chi_np, beta_np = chain_entropy_term(np.array(x * math.sqrt(n)), n, NUMPY)
        assert beta == pytest.approx(float(beta_np), rel=1e-13)
        if x >= 0.01:  # ln(beta/sinh beta) = -beta^2/6 + ... cancels for small beta
            assert chi == pytest.approx(float(chi_np), rel=1e-12)


def test_chain_force_identity(ufl_langevin):
    """d chi/d Lambda = sqrt(n) beta holds only for the exact inverse: the AD derivative of the
    approximant (what enters the stress) must satisfy it to 1e-8 relative. Its error is what
    would leave a residual stress at F = I.

    Only for x >= 2e-3: below, ln(beta/sinh beta) = ln(2 beta) - beta - ln(1 - exp(-2 beta))
    cancels and its derivative is useless (x < 2e-3 means Lambda < 0.03 for n = 216; the model
    has Lambda > 0.8, x > 0.05). Measured: <= 3e-10 on [2e-3, 0.01], <= 2e-12 above.
    """
    evaluate, n = ufl_langevin
    for x in (2e-3, 5e-3, 0.01, 0.0845, 0.3, 0.6, 0.9, 0.95, 0.999):
        _, _, dchi = evaluate(x)
        exact = math.sqrt(n) * reference_inverse_langevin(x)
        assert dchi == pytest.approx(exact, rel=1e-8), x


# -------------------------------------------------------------------- locking-free extension
def test_chain_extension_is_c2_and_finite_beyond_locking():
    """chain_entropy_extended (softening control, docs/fracture.md): the chain term
    below x_ext, its Taylor polynomial above, C2 at x_ext, finite (and growing) beyond x = 1."""
    from clot_fenicsx.constitutive.langevin import chain_entropy_extended

    n, x_e = 216, 0.9
    sq = math.sqrt(n)
    x = np.array([0.1, 0.5, 0.85, 0.8999])
    assert np.array_equal(chain_entropy_extended(x * sq, n, x_e),
                          chain_entropy_term(x * sq, n)[0])
    def f(x):
        return float(chain_entropy_extended(np.array(x) * sq, n, x_e))

    # one-sided second-order differences at x_e from below (the chain) and from above
    h = 1e-4
    d1 = [s * (3 * f(x_e) - 4 * f(x_e - s * h) + f(x_e - 2 * s * h)) / (2 * h) for s in (1, -1)]
    h = 1e-3
    d2 = [(2 * f(x_e) - 5 * f(x_e - s * h) + 4 * f(x_e - 2 * s * h) - f(x_e - 3 * s * h)) / h**2
          for s in (1, -1)]
    assert d1[0] == pytest.approx(d1[1], rel=1e-5) and d2[0] == pytest.approx(d2[1], rel=1e-3)
    assert d1[0] == pytest.approx(n * reference_inverse_langevin(x_e), rel=1e-5)
    beyond = chain_entropy_extended(np.array([0.95, 1.0, 1.5, 3.0]) * sq, n, x_e)
    assert np.all(np.isfinite(beyond)) and np.all(np.diff(beyond) > 0)
    plain = chain_entropy_term(x * sq, n)[0]
    assert np.array_equal(chain_entropy_extended(x * sq, n, None), plain)
