"""The benchmark problem: the notched plane-strain strip of ``demos/notched_strip.py`` (upper
half [0, 10] x [0, 10] mm, edge notch of 2 mm on the symmetry line), its boundary conditions
(grip pulled at 0.5 mm/s, drained notch and sides) and the neo-Hookean baseline model."""

from __future__ import annotations

import numpy as np

__all__ = ["GRIP_RATE", "HEIGHT", "NOTCH", "WIDTH", "baseline_model", "notched_strip",
           "strip_conditions"]

WIDTH, HEIGHT, NOTCH = 10.0, 10.0, 2.0  # mm
GRIP_RATE = 0.5  # mm/s


def notched_strip(comm, cells: int):
    """(mesh, facet_tags, groups) of the half strip with ``cells`` x ``cells`` squares
    (2 triangles each); groups ligament, notch, top, left, right."""
    from .. import compat
    from ..boundary import tag_boundary

    msh = compat.rectangle(comm, (0.0, 0.0), (WIDTH, HEIGHT), cells, cells)
    facet_tags, groups = tag_boundary(msh, {
        "ligament": lambda x: np.isclose(x[1], 0.0) & (x[0] >= NOTCH - 1e-9),
        "notch": lambda x: np.isclose(x[1], 0.0) & (x[0] < NOTCH - 1e-9),
        "top": lambda x: np.isclose(x[1], HEIGHT),
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], WIDTH),
    })
    return msh, facet_tags, groups


def strip_conditions():
    from ..boundary import Displacement, Drained, Impermeable

    return [
        Displacement("ligament", 1),  # symmetry plane
        Displacement("top", 0),
        Displacement("top", 1, rate=GRIP_RATE),  # grip
        Drained("notch"), Drained("left"), Drained("right"),
        Impermeable("top"), Impermeable("ligament"),
    ]


def baseline_model(params):
    """Neo-Hookean skeleton with the clot's small-strain moduli (fibrin + cell fractions),
    its reference permeability and nonlocal length: the same spaces and equations, the
    simplest constitutive law."""
    from ..constitutive import NeoHookeanSolid, Permeability

    n_fib, n_0S = params.n_fib, params.n_0S
    return NeoHookeanSolid(
        mu=n_fib * n_0S * params.mu_fib + (1.0 - n_fib) * params.mu_m,
        lmbda=n_fib * n_0S * params.lambda_fib + (1.0 - n_fib) * params.lambda_m,
        k=Permeability.from_parameters(params).reference,
        n_0S=n_0S,
        cd0_over_beta=params.cd0_over_beta,
    )


def _model(kind: str, params):
    from ..constitutive import ClotModel

    if kind == "full":
        return ClotModel(params)
    if kind == "baseline":
        return baseline_model(params)
    raise ValueError(f"model {kind!r}; allowed: 'full', 'baseline'")
