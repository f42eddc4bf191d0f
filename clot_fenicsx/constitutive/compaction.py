r"""Compaction-point volumetric terms (paper, equ:XI_lambda_cp, equ:XI_lambda_cp_neq).

    xi(J) = J_cp ln J
            + (1 - J_cp)/(J_cp - 2) [ ln((J_cp - J)/(J (J_cp - 1) - J_cp)) - ln(1 - J_cp) ]
    lambda_cp = lambda_l [1 + J_cp (1 + J_cp^2/(1 - J_cp))]^{-1}

xi(1) = 0, xi'(1) = 0, and xi -> +inf as J -> J_cp (all pores closed): the volumetric
energy forbids compression beyond the compaction point.  Written for UFL or numpy
operands (J_cp may be a number or an expression, e.g. the elastic J_cp^e).
"""

from __future__ import annotations

from .backend import NUMPY


def compaction_xi(J, J_cp, m=NUMPY):
    a = (1.0 - J_cp) / (J_cp - 2.0)
    return J_cp * m.ln(J) + a * (m.ln((J_cp - J) / (J * (J_cp - 1.0) - J_cp)) - m.ln(1.0 - J_cp))


def compaction_xi_derivatives(J, J_cp, m=NUMPY):
    """(xi'(J), xi''(J)) in closed form."""
    a = (1.0 - J_cp) / (J_cp - 2.0)
    g = J * (J_cp - 1.0) - J_cp
    d1 = J_cp / J + a * (-1.0 / (J_cp - J) - (J_cp - 1.0) / g)
    d2 = -J_cp / (J * J) + a * (-1.0 / ((J_cp - J) * (J_cp - J)) + (J_cp - 1.0) ** 2 / (g * g))
    return d1, d2


def compaction_barrier(J, J_cp, m=NUMPY):
    """The barrier kept intact in damaged material (``degrade_compaction = false``):

        X(J) = xi(J) - [xi(J_on) + xi'(J_on) (J - J_on) + xi''(J_on) (J - J_on)^2 / 2]
               for J < J_on = (1 + J_cp)/2,  X(J) = 0 otherwise,

    i.e. xi minus its second-order Taylor polynomial at J_on: X is C2 at J_on (no jump of the
    tangent stiffness where it switches on), non-negative (the third derivative of xi is
    negative) and still infinite at J_cp. Switching xi itself on at J = 1 is only C1 there:
    the bulk stiffness of a broken point then jumps by a factor ~150 each time J crosses 1
    (docs/fracture.md)."""
    J_on = 0.5 * (1.0 + J_cp)
    x_on = compaction_xi(J_on, J_cp, m)
    d1, d2 = compaction_xi_derivatives(J_on, J_cp, m)
    dJ = J - J_on
    X = compaction_xi(J, J_cp, m) - (x_on + d1 * dJ + 0.5 * d2 * dJ * dJ)
    return m.where_lt(J, J_on, X, 0.0 * J)


def compaction_lame(lambda_l, J_cp):
    return lambda_l / (1.0 + J_cp * (1.0 + J_cp * J_cp / (1.0 - J_cp)))


def fibrin_volumetric(J, J_cp, lambda_l, m=NUMPY):
    """psi_{eq0,J}: lambda_cp [ (ln^2 J + (J - 1)^2)/4 + xi(J) ]  (MPa, per reference volume)."""
    lnJ = m.ln(J)
    return compaction_lame(lambda_l, J_cp) * (
        0.25 * (lnJ * lnJ + (J - 1.0) * (J - 1.0)) + compaction_xi(J, J_cp, m)
    )


def cell_volumetric(J, J_cp, lambda_l, m=NUMPY):
    """Blood-cell volumetric term lambda_cp^m [ ln^2 J / 2 + xi(J) ] (docs/model.md reading 13)."""
    lnJ = m.ln(J)
    return compaction_lame(lambda_l, J_cp) * (0.5 * lnJ * lnJ + compaction_xi(J, J_cp, m))
