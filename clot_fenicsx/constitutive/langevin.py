r"""Inverse Langevin function and the freely-jointed-chain entropy term.

The chain energy per fibre (paper, equ:entropy_equilibrium_specific) is

    chi(Lambda) = n [ (Lambda/sqrt(n)) beta + ln(beta / sinh beta) ],
    beta = L^{-1}(Lambda/sqrt(n)),   L(b) = coth b - 1/b.

Its derivative is d chi / d Lambda = sqrt(n) beta + n (x - L(beta)) d beta/d Lambda,
which equals sqrt(n) beta only when beta is the *exact* inverse: the error of an
approximant goes straight into the automatically differentiated stress.  We therefore
use

1. Jedynak's (2015) rational approximant  beta0 = x (3 - 2.6 x + 0.7 x^2) / ((1 - x)(1 + 0.1 x))
   (max. relative error 1.5 %), then
2. two Newton steps on the transformed equation  1/(1 - L(beta)) = 1/(1 - x), which is
   nearly linear in beta both for small beta (1 + beta/3) and near the locking stretch
   (~ beta), so two steps reach a relative error below 4e-10 on (0, 0.999];
3. the series beta = 3x + 9/5 x^3 + 297/175 x^5 for x < 2e-3, where the subtraction
   coth b - 1/b loses digits.

coth and 1/sinh^2 are written with exp(-2 beta), so nothing overflows up to x = 0.999
(beta ~ 1000).  The same code runs on UFL expressions and on numpy arrays.
"""

from __future__ import annotations

from .backend import NUMPY

_SERIES_BELOW = 2.0e-3


def _langevin_and_derivative(b, m):
    e = m.exp(-2.0 * b)
    one_minus_e = 1.0 - e
    coth = (1.0 + e) / one_minus_e
    L = coth - 1.0 / b
    dL = 1.0 / (b * b) - 4.0 * e / (one_minus_e * one_minus_e)
    return L, dL


def inverse_langevin(x, m=NUMPY, newton_steps: int = 2):
    """beta = L^{-1}(x) for 0 <= x < 1 (see the module docstring for accuracy)."""
    b = x * (3.0 - 2.6 * x + 0.7 * x * x) / ((1.0 - x) * (1.0 + 0.1 * x))
    target = 1.0 / (1.0 - x)
    for _ in range(newton_steps):
        L, dL = _langevin_and_derivative(b, m)
        om = 1.0 - L
        # Newton on h(b) = 1/(1 - L(b)) - 1/(1 - x), h' = L'/(1 - L)^2
        b = b - (1.0 / om - target) * om * om / dL
    x2 = x * x
    series = x * (3.0 + x2 * (9.0 / 5.0 + x2 * (297.0 / 175.0)))
    return m.where_lt(x, _SERIES_BELOW, series, b)


def langevin(b, m=NUMPY):
    """L(b) = coth b - 1/b (for b > 0)."""
    return _langevin_and_derivative(b, m)[0]


def chain_entropy_term(Lam, n, m=NUMPY):
    r"""chi(Lambda) = n [x beta + ln(beta/sinh beta)], x = Lambda/sqrt(n).

    ln(beta/sinh beta) = ln(2 beta) - beta - ln(1 - exp(-2 beta)) avoids overflow.
    """
    sqrt_n = float(n) ** 0.5
    x = Lam / sqrt_n
    beta = inverse_langevin(x, m)
    log_b_over_sinh = m.ln(2.0 * beta) - beta - m.ln(1.0 - m.exp(-2.0 * beta))
    return float(n) * (x * beta + log_b_over_sinh), beta


def _chain_derivatives_at(x_c: float, n: int):
    """(chi, dchi/dx, d2chi/dx2) of chi(x sqrt(n)) at the number x_c (numpy path):
    dchi/dx = n beta (exact for the inverse), d2chi/dx2 = n/L'(beta)."""
    import numpy as np

    sqrt_n = float(n) ** 0.5
    chi, beta = chain_entropy_term(np.array(x_c * sqrt_n), n, NUMPY)
    _, dL = _langevin_and_derivative(beta, NUMPY)
    return float(chi), float(n) * float(beta), float(n) / float(dL)


def chain_entropy_extended(Lam, n, x_ext, m=NUMPY):
    r"""chi(Lambda) below the stretch ratio x = Lambda/sqrt(n) = ``x_ext`` and its
    second-order Taylor extension above it (C2 at x_ext, finite for every x):

        chi_ext(x) = chi(x_e) + n beta_e (x - x_e) + n/(2 L'(beta_e)) (x - x_e)^2.

    Used for the fibrin chains of the softening control (``f_res`` > 0): in an opening
    crack the remaining chains of breaking points are stretched towards locking (x -> 1,
    chi -> infinity), where no Newton iterate could be evaluated (docs/fracture.md).
    ``x_ext = None``: the chain term itself. Returns chi only."""
    if x_ext is None:
        return chain_entropy_term(Lam, n, m)[0]
    sqrt_n = float(n) ** 0.5
    x = Lam / sqrt_n
    chi_e, d1, d2 = _chain_derivatives_at(x_ext, n)
    below = chain_entropy_term(m.min(Lam, x_ext * sqrt_n + 0.0 * Lam), n, m)[0]
    dx = x - x_ext
    above = chi_e + d1 * dx + 0.5 * d2 * dx * dx
    return m.where_lt(x, x_ext, below, above)
