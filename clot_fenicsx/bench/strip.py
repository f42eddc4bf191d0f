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


def baseline_model(model):
    """The neo-Hookean baseline of a material ``model`` (``constitutive.MaterialModel``):
    a skeleton with the model's ``initial_moduli``, its permeability at the reference state
    and its nonlocal length: the same spaces and equations, the simplest constitutive law."""
    from ..constitutive import NeoHookeanSolid

    mu, lmbda = model.initial_moduli()
    return NeoHookeanSolid(mu=mu, lmbda=lmbda, k=float(model.permeability_of(1.0)),
                           n_0S=model.n_0S, cd0_over_beta=model.nonlocal_length**2)


def _model(kind: str, params):
    from ..constitutive import ClotModel

    if kind == "full":
        return ClotModel(params)
    if kind == "baseline":
        return baseline_model(ClotModel(params))
    raise ValueError(f"model {kind!r}; allowed: 'full', 'baseline'")
