"""The plot of a bench run (``bench.png``)."""

from __future__ import annotations

import numpy as np

from .cases import PARTS

__all__ = ["plot"]


def plot(data: dict, path) -> None:
    """Three panels: time per step vs DOFs (full model with its parts, baseline, other
    solvers; log-log), the breakdown of the full model's step time per mesh (%), memory per
    DOF vs DOFs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = data["summary"]["sizes"]
    if not rows:
        return
    dofs = np.array([r["dofs"] for r in rows], dtype=float)
    step = np.array([r["median_step_time"] for r in rows])
    fig, (ax, axb, axm) = plt.subplots(1, 3, figsize=(16, 4.8))
    colors = {p: f"C{k}" for k, p in enumerate(PARTS)}
    ax.plot(dofs, step, "ko-", lw=2, label="full model, MUMPS: step")
    for p in PARTS:
        part = step * np.array([r["fractions"][p] for r in rows])
        if np.any(part > 0):
            ax.plot(dofs, part, ".--", lw=1, color=colors[p], label=f"  {p.replace('_', ' ')}")
    if all("baseline_median_step_time" in r for r in rows):
        ax.plot(dofs, [r["baseline_median_step_time"] for r in rows], "s-", color="0.5",
                label="baseline neo-Hookean, MUMPS: step")
    names = sorted({n for r in rows for n in r.get("solvers", {})})
    styles = [("^-", "crimson"), ("v-", "darkviolet"), ("D-", "teal"), ("x-", "olive")]
    for k, name in enumerate(names):
        sel = [r for r in rows if name in r.get("solvers", {})]
        marker, color = styles[k % 4]
        ax.plot([r["dofs"] for r in sel], [r["solvers"][name]["median_step_time"] for r in sel],
                marker, color=color, label=f"full model, {name}: step")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("DOFs")
    ax.set_ylabel("median wall time per step (s)")
    ax.set_title(f"notched strip, {data['ranks']} rank(s)")
    ax.legend(fontsize=7)
    x = np.arange(len(rows))
    bottom = np.zeros(len(rows))
    for p in PARTS:
        h = 100.0 * np.array([r["fractions"][p] for r in rows])
        axb.bar(x, h, bottom=bottom, color=colors[p], label=p.replace("_", " "))
        bottom += h
    axb.set_xticks(x, [f"{int(d)}" for d in dofs])
    axb.set_xlabel("DOFs")
    axb.set_ylabel("% of the full model's step time")
    axb.axhline(10.0, color="k", lw=0.6, ls=":")
    axb.set_ylim(0, 130)
    axb.legend(fontsize=7, loc="upper center", ncol=4)
    axm.plot(dofs, [r["memory_per_dof_kb"] for r in rows], "ko-", label="full model, MUMPS")
    if all("baseline_memory_per_dof_kb" in r for r in rows):
        axm.plot(dofs, [r["baseline_memory_per_dof_kb"] for r in rows], "s-", color="0.5",
                 label="baseline, MUMPS")
    for k, name in enumerate(names):
        sel = [r for r in rows if name in r.get("solvers", {})]
        marker, color = styles[k % 4]
        axm.plot([r["dofs"] for r in sel], [r["solvers"][name]["memory_per_dof_kb"] for r in sel],
                 marker, color=color, label=f"full model, {name}")
    axm.axhline(2.0, color="tab:green", lw=0.8, label="target 2 KB/DOF")
    axm.set_xscale("log")
    axm.set_ylim(bottom=0)
    axm.set_xlabel("DOFs")
    axm.set_ylabel("peak memory added per DOF (KB, all ranks)")
    axm.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
