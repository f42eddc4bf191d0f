"""Numerical value of a UFL expression without arguments or coefficients (numbers, their
``ufl.variable``\\ s and ``ufl.diff`` of them): used for properties of a model at one state,
e.g. ``ClotModel.initial_moduli``, computed from the same UFL energy as the forms.

UFL's own ``expr(())`` walks the expression as a tree, which repeats shared subexpressions
(seconds for a derivative of the clot's energy); here every node of the DAG is evaluated
once, from literal operands.
"""

from __future__ import annotations

import ufl
from ufl.algorithms import expand_derivatives
from ufl.algorithms.apply_algebra_lowering import apply_algebra_lowering
from ufl.classes import Condition, FormArgument, GeometricQuantity, ScalarValue
from ufl.corealg.map_dag import map_expr_dag
from ufl.corealg.multifunction import MultiFunction

__all__ = ["evaluate_scalar"]


class _ToLiteral(MultiFunction):
    """Each scalar node without free indices rebuilt from literal operands and replaced by
    its value; conditions, tensors and indexed nodes stay nodes of literals."""

    def terminal(self, o):
        if isinstance(o, (FormArgument, GeometricQuantity)):
            raise ValueError(f"cannot evaluate {type(o).__name__} {o!s}: numbers only")
        return o

    def variable(self, o, expression, label):
        return expression

    def expr(self, o, *operands):
        new = o._ufl_expr_reconstruct_(*operands)
        if (isinstance(new, (Condition, ScalarValue)) or new.ufl_shape != ()
                or new.ufl_free_indices):
            return new
        return ufl.classes.FloatValue(float(new(())))


def evaluate_scalar(expr) -> float:
    """The value of the scalar UFL expression ``expr`` built from numbers only (compound
    tensor operations are lowered and derivatives of ``ufl.variable``\\ s expanded first)."""
    expr = expand_derivatives(apply_algebra_lowering(ufl.as_ufl(expr)))
    if expr.ufl_shape != ():
        raise ValueError(f"evaluate_scalar: shape {expr.ufl_shape}, expected a scalar")
    return float(map_expr_dag(_ToLiteral(), expr))
