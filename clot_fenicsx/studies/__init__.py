"""The paper demos: each a study of several simulations with curves, contour plots,
``summary.json`` and ``report.md`` (see :mod:`clot_fenicsx.studies.common` for the folder
layout). Run them with ``clot-fenicsx demo NAME [--quick] [--out DIR]`` or call the function
of :data:`DEMOS`::

    from clot_fenicsx.studies import run_demo
    summary = run_demo("plate-hole", quick=True, out="results/plate-hole")

Every demo runs serially or under ``mpirun -n N`` (rank 0 writes the files).
"""

from __future__ import annotations

import importlib

__all__ = ["CRACK_MESHES", "DEMOS", "crack_h_min_error", "demo_function", "run_demo"]

#: demo name -> (module, function, paper figures, one-line description)
DEMOS: dict[str, tuple[str, str, str, str]] = {
    "plate-hole": ("plate_hole", "run", "Figs. 10-12",
                   "plate with a hole: three meshes and three c_d0/beta_d"),
    "sent-fibrin": ("sent", "run_fibrin", "Figs. 14-18",
                    "single-edge cracked specimen, three fibrin contents"),
    "sent-rates": ("sent", "run_rates", "Fig. 19 (20-22)",
                   "single-edge cracked specimen, six loading rates"),
    "mixed-mode": ("mixed_mode", "run_mixed_mode", "Figs. 24-27",
                   "double-edge cracked specimen, u_y/u_x = 0.5, 0.75, 1"),
    "regularization": ("mixed_mode", "run_regularization", "Fig. 28",
                       "constant vs evolving regularization, u_y/u_x = 0.5"),
}

#: the demos on a cracked specimen -> its mesh (``meshes``), whose size on the crack path the
#: demo command's ``--crack-h-min`` sets
CRACK_MESHES = {"sent-fibrin": "single_edge_crack", "sent-rates": "single_edge_crack",
                "mixed-mode": "double_edge_crack", "regularization": "double_edge_crack"}


def crack_h_min_error(name: str, quick: bool, h_min: float) -> str | None:
    """What is wrong with ``--crack-h-min h_min`` for demo ``name`` (None: nothing)."""
    import math

    import meshes

    if name not in CRACK_MESHES:
        return (f"--crack-h-min applies to the cracked specimens ({', '.join(CRACK_MESHES)}), "
                f"not {name}")
    if not (math.isfinite(h_min) and h_min > 0):
        return f"--crack-h-min {h_min:g} must be a mesh size > 0 (mm)"
    module, _, _, _ = DEMOS[name]
    cfg = importlib.import_module(f"clot_fenicsx.studies.{module}").settings(quick)
    h_max = cfg["mesh"].get("h_max",
                            meshes.resolutions(CRACK_MESHES[name])[cfg["resolution"]].h_max)
    if h_min > h_max:
        return (f"--crack-h-min {h_min:g} exceeds the mesh size away from the crack path, "
                f"h_max = {h_max:g} mm ({'--quick' if quick else 'paper'} resolution); "
                f"give at most {h_max:g}")
    return None


def demo_function(name: str):
    """The function ``f(quick=False, out=..., comm=None, plots=True, softening_control=True) ->
    summary`` of a demo."""
    try:
        module, func, _, _ = DEMOS[name]
    except KeyError:
        raise KeyError(f"unknown demo {name!r}; known: {', '.join(DEMOS)}") from None
    return getattr(importlib.import_module(f"clot_fenicsx.studies.{module}"), func)


def run_demo(name: str, quick: bool = False, out=None, comm=None, plots: bool = True,
             softening_control: bool = True, **options) -> dict:
    """Run demo ``name`` (default output folder ``results/NAME``); returns its summary.

    ``softening_control``: use the softening control of the package
    (``clot_fenicsx.parameters.SOFTENING_CONTROL``, when it exists) so that the runs can
    continue past the force maximum; False: the paper's rate-independent damage law.
    ``options``: demo-specific keywords (``sent-rates``: ``rates``, see
    :func:`clot_fenicsx.studies.sent.select_rates`)."""
    return demo_function(name)(quick=quick, out=out or f"results/{name}", comm=comm, plots=plots,
                               softening_control=softening_control, **options)
