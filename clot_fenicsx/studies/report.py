"""report.md of a paper demo: the cases, crack measures, solver failures, the paper's
statements next to the measured numbers, the figures and the files of the output folder."""

from __future__ import annotations

import math

import numpy as np

from ..cases import SOFTENING_CONTROL_REFERENCE_RATE

__all__ = ["markdown_report"]


def markdown_report(study, summary: dict) -> str:
    """The text of report.md of ``study`` (a :class:`~.common.Study`) given its ``summary``
    (from :meth:`~.common.Study.write`)."""
    mode = "quick (`--quick`)" if study.quick else "full resolution"
    lines = [f"# {study.title}", "",
             f"Reproduces the paper's {study.figures_paper}. Mode: {mode}; "
             f"{study.comm.size} MPI rank(s); wall time {summary['wall_time_s']:.0f} s "
             f"(CPU time of the busiest rank {summary['cpu_time_s']:.0f} s: the wall time on "
             "an otherwise idle machine).", ""]
    if study.sources:
        lines += ["Combined from finished runs (times above are their sums): " + "; ".join(
            f"`{x['folder']}` ({', '.join(x['cases'])}: {x['ranks']} rank(s), "
            f"{x['wall_time_s']:.0f} s)" for x in study.sources) + ".", ""]
    if study.softening_control:
        tau_ref = study.softening_control.get("tau_d", 0.0)
        ref_rate = SOFTENING_CONTROL_REFERENCE_RATE
        lines += ["Softening control (not in the paper) lets the runs continue past the "
                  f"force maximum: `{study.softening_control}` "
                  "(`clot_fenicsx.parameters.SOFTENING_CONTROL`, see "
                  f"docs/parameters.md), with tau_d scaled to {tau_ref * ref_rate:g} mm of "
                  f"load-point travel (tau_d = {tau_ref:g} s x {ref_rate:g} mm/s / rate) "
                  "and, for the cracked specimens, f_res, residual_ratio (and tau_d) of the "
                  "specimen "
                  "(docs/fracture.md; the values of every case are in summary.json); "
                  "`--paper-law` runs the paper's rate-independent law instead.", ""]
    else:
        lines += ["Damage law: the paper's rate-independent law (no numerical "
                  "softening control).", ""]
    for title, text in study.sections:
        lines += [f"## {title}", "", text.strip(), ""]
    lines += ["## Cases", "",
              "| case | cells | dofs | h_min (mm) | steps | status | peak force (N) "
              "| u_c (mm) | max d | wall (s) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for r in study.results:
        pk = r.peak
        lines.append(
            f"| {r.label} | {r.cells} | {r.dofs} | {r.h_min:g} | {r.steps} | {r.status} | "
            + (f"{pk.force:.4g}{'' if pk.passed else ' (not passed)'} | {pk.displacement:.3g}"
               if pk else "- | -")
            + f" | {float(np.max(r.curve['d_max'], initial=0.0)):.3f} | {r.wall_time:.0f} |")
    lines.append("")
    lines += _crack_table(study.results)
    failed = [r for r in study.results if r.failure]
    if failed:
        lines += ["Solver failures (the curve stops at the last accepted step):", ""]
        for r in failed:
            u_last = r.curve["u"][-1] if len(r.curve["u"]) else 0.0
            lines.append(f"- **{r.label}** at u = {u_last:.4g} mm: `{r.failure[:400]}`")
        lines.append("")
    lines += ["## Paper vs this run", "",
              "| figure | the paper says | measured here | agrees? |", "|---|---|---|---|"]
    for c in study.claims:
        verdict = {True: "yes", False: "**no**", None: "not testable"}[c.holds]
        note = f" ({c.note})" if c.note else ""
        lines.append(f"| {c.figure} | {c.paper} | {c.measured} | {verdict}{note} |")
    lines.append("")
    lines += ["## Figures", ""]
    for path, caption in study.figures:
        lines += [f"![{caption}]({path})", "", f"*{caption}*", ""]
    lines += ["## Files", "",
              "`summary.json` (all numbers), `curves/*.csv`, `cases/*/history.csv` and "
              "`cases/*/fields.xdmf` (open in ParaView), `snapshots/*.npz` "
              "(`clot_fenicsx.postprocess.FieldSnapshot.load`).", ""]
    return "\n".join(lines)


def _crack_table(results) -> list[str]:
    """Markdown lines: the crack measures of each case (docs/fracture.md, "Measures")."""
    rows = [r for r in results if "dissipated_energy_mJ" in r.meta]
    if not rows:
        return []

    def num(v, fmt=".3g"):
        return "-" if v is None or not math.isfinite(v) else format(v, fmt)

    lines = ["Crack measures (docs/fracture.md, \"Measures\"):", "",
             "| case | initiation site | at u (mm) | crack length (mm) | V_c (mm/s) "
             "| D/V_c (mm) | dissipated (mJ) | wake band (mm) |", "|---" * 8 + "|"]
    for r in rows:
        m = r.meta
        lines.append(f"| {r.label} | {m.get('initiation_site') or '-'} "
                     f"| {num(m.get('initiation_displacement'))} "
                     f"| {num(m.get('crack_length_mm'))} "
                     f"| {num(m.get('crack_speed_mm_s'))} | {num(m.get('transport_length_mm'))} "
                     f"| {num(m.get('dissipated_energy_mJ'))} "
                     f"| {num(m.get('wake_band_width_mm'))} |")
    return lines + [""]
