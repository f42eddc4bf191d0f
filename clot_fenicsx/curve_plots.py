"""Curves of material-point results (matplotlib, Agg back-end: no display needed); the fields
of a problem are plotted by :mod:`clot_fenicsx.field_plots`.

:func:`plot_uniaxial` draws the Cauchy stress T11, the monomer stretch lambda_fm and the damage
d against the stretch lambda for one or several results of
:func:`clot_fenicsx.material_point.run_uniaxial`, and marks the peak of T11 (with its value
when there is a single curve).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence

import numpy as np

__all__ = ["plot_uniaxial"]

#: Stress unit of the plots: results are in MPa, plotted in kPa (values are ~1e-2 MPa).
_KPA_PER_MPA = 1e3


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_uniaxial(results: Mapping | Sequence[tuple[str, Mapping]], path: str | os.PathLike,
                  *, title: str | None = None, dpi: int = 150) -> None:
    """Write a 3-panel figure (T11, lambda_fm, d against lambda) to ``path`` (PNG, PDF, ...).

    ``results`` is one result dict or a sequence of ``(label, result)`` pairs.
    """
    plt = _pyplot()
    curves = [("", results)] if isinstance(results, Mapping) else list(results)
    fig, axes = plt.subplots(1, 3, figsize=(13.0, 4.2), constrained_layout=True)
    ax_t, ax_l, ax_d = axes
    for label, r in curves:
        lam = np.asarray(r["lam"])
        T11 = np.asarray(r["T11"]) * _KPA_PER_MPA
        (line,) = ax_t.plot(lam, T11, label=label or None)
        i = int(np.argmax(T11))
        if 0 < i < lam.size - 1:  # an interior maximum: the peak has passed
            ax_t.plot(lam[i], T11[i], "o", color=line.get_color(), ms=5)
        if 0 < i < lam.size - 1 and len(curves) == 1:  # labels would overlap for several
            ax_t.annotate(f"{T11[i]:.2f} kPa\nλ = {lam[i]:.2f}", (lam[i], T11[i]),
                          textcoords="offset points", xytext=(6, -24), fontsize=8,
                          color=line.get_color())
        ax_l.plot(lam, np.asarray(r["lambda_fm"]), color=line.get_color(), label=label or None)
        ax_d.plot(lam, np.asarray(r["d"]), color=line.get_color(), label=label or None)
    ax_t.set_ylabel("Cauchy stress $T_{11}$ (kPa)")
    ax_t.set_title("stress (lateral total stress = 0)")
    ax_l.set_ylabel(r"monomer stretch $\lambda_{fm}$ (-)")
    ax_l.set_title("protein unfolding")
    ax_d.set_ylabel("damage $d$ (-)")
    ax_d.set_title("damage")
    for ax in axes:
        ax.set_xlabel(r"stretch $\lambda = F_{11}$ (-)")
        ax.grid(True, alpha=0.3)
    ax_l.ticklabel_format(axis="y", useOffset=False)
    if any(label for label, _ in curves):
        ax_t.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
