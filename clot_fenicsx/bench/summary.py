"""The summary of a bench run: per mesh size the medians over repeats of the headline
numbers (:func:`summarize`), the issue's targets met or not (:func:`targets`), and the lines
printed at the end of ``clot-fenicsx bench`` (:func:`summary_lines`; one line per case while
it runs: ``_case_line``)."""

from __future__ import annotations

import numpy as np

from .cases import PARTS, BenchResult, _median

__all__ = ["summarize", "summary_lines", "targets"]


def _case_line(r: BenchResult) -> str:
    f = r.fractions
    its = [i for s in r.steps for i in s.solve_iterations]
    return (f"  {r.model:8s} {r.linear_solver:15s} {r.dofs:8d} dofs  {len(r.steps)} steps  "
            f"median step {r.median('wall'):7.3f} s  SNES/step {r.median('snes_iterations'):3.0f} "
            f"(per solve {_median(its):.0f})  LU {r.factorizations}  "
            f"passes {r.median('stagger_passes'):.0f}  "
            f"t/Newton {r.time_per_newton:6.3f} s  return map {100 * f['return_map']:4.1f} %  "
            f"peak +{sum(r.peak_rss_mb) - sum(r.rss_before_mb):7.1f} MB (set-up peak "
            f"+{sum(r.peak_rss_setup_mb) - sum(r.rss_before_mb):.1f}, after set-up "
            f"+{sum(r.rss_after_setup_mb) - sum(r.rss_before_mb):.1f})")


def _damage_line(d: dict) -> str:
    post = d["regimes"]["post-peak"]
    return (f"  damage   plate {d['mesh']:>5s}      {d['dofs']:8d} dofs  {len(d['steps'])} steps  "
            f"{d['status']}  wall {d['wall']:.1f} s (accepted {d['accepted_time']:.1f}, "
            f"rejected {d['rejected_time']:.1f})  post-peak: {post['steps']} steps, SNES/step "
            f"{_fmt(post['median_snes_iterations_per_step'], '.0f')}")


def _fmt(value, spec: str) -> str:
    return "-" if value is None else format(value, spec)


def _group(cases: list) -> dict:
    """{(model, solver, cells): [case dicts over repeats]}"""
    groups: dict = {}
    for c in cases:
        groups.setdefault((c["model"], c["linear_solver"], c["cells"]), []).append(c)
    return groups


def _med(cases, path):
    vals = []
    for c in cases:
        v = c
        for key in path:
            v = v[key]
        vals.append(v)
    return float(np.median(vals))


def summarize(data: dict) -> dict:
    """Per mesh size (medians over repeats): the headline numbers and the targets."""
    groups = _group(data["cases"])
    sizes = sorted({c["cells"] for c in data["cases"]})
    rows = []
    for cells in sizes:
        full = groups.get(("full", "mumps", cells), [])
        base = groups.get(("baseline", "mumps", cells), [])
        others = {name: groups.get(("full", name, cells), [])
                  for name in data["options"]["solvers"]}
        if not full:
            continue
        rows.append(_size_row(cells, full, base, others))
    summary = {"sizes": rows}
    if data.get("damage"):
        summary["damage"] = {k: v for k, v in data["damage"].items() if k != "steps"}
    if len(rows) >= 2:
        d = np.log([r["dofs"] for r in rows])
        summary["growth_exponent_step_time"] = float(np.polyfit(
            d, np.log([r["median_step_time"] for r in rows]), 1)[0])
        summary["growth_exponent_memory"] = float(np.polyfit(
            d, np.log([r["memory_per_dof_kb"] * r["dofs"] for r in rows]), 1)[0])
    newton = [c["newton_check"] for c in data["cases"] if c.get("newton_check")]
    if newton:
        summary["newton_check"] = newton[0]
    comp = data.get("compile")
    if comp:
        summary["compile"] = {k: {key: comp[k].get(key) for key in
                                  ("total", "wall", "process_wall", "compiled", "builds",
                                   "error")}
                              for k in ("cold", "warm") if k in comp}
    parallel = _parallel_summary(data.get("parallel"), rows)
    if parallel is not None:
        summary["parallel"] = parallel
    summary["targets"] = targets(summary)
    return summary


def _size_row(cells: int, full: list, base: list, others: dict) -> dict:
    """One mesh size of the summary: the full model's medians (MUMPS), the baseline's and the
    ratios to it (if ``base``), the other linear solvers' (``others``: name -> cases)."""
    row = {"cells": cells, "dofs": full[0]["dofs"], "ranks": full[0]["ranks"]}
    for key in ("median_step_time", "median_snes_iterations_per_step",
                "median_snes_iterations_per_solve", "median_stagger_passes",
                "median_factorizations_per_step",
                "time_per_newton", "step_time_per_newton", "memory_per_dof_kb",
                "total_memory_per_dof_kb"):
        row[key] = _med(full, ("derived", key))
    row["fractions"] = {p: _med(full, ("derived", "fractions", p)) for p in PARTS}
    row["setup"] = _med(full, ("setup",))
    row["cpu_time"] = float(np.median([sum(c["cpu_time"]) for c in full]))
    row["cpu_time_max_rank"] = float(np.median([max(c["cpu_time"]) for c in full]))
    row["loadavg"] = [c["loadavg"] for c in full]
    row["mumps_mb"] = full[0]["mumps_mb"]
    if base:
        row.update(_baseline_columns(row, base))
    row["solvers"] = {}
    for name, cases in others.items():
        if cases:
            row["solvers"][name] = _solver_columns(cases)
    return row


def _baseline_columns(row: dict, base: list) -> dict:
    """The baseline's medians and the full model's ratios to them (``row``: its medians)."""
    cols = {}
    cols["baseline_time_per_newton"] = _med(base, ("derived", "time_per_newton"))
    cols["baseline_step_time_per_newton"] = _med(base, ("derived", "step_time_per_newton"))
    cols["baseline_median_step_time"] = _med(base, ("derived", "median_step_time"))
    cols["baseline_snes_iterations_per_step"] = _med(
        base, ("derived", "median_snes_iterations_per_step"))
    cols["baseline_memory_per_dof_kb"] = _med(base, ("derived", "memory_per_dof_kb"))
    cols["ratio_time_per_newton"] = (row["time_per_newton"]
                                     / cols["baseline_time_per_newton"])
    cols["ratio_step_time_per_newton"] = (row["step_time_per_newton"]
                                          / cols["baseline_step_time_per_newton"])
    cols["ratio_step_time"] = row["median_step_time"] / cols["baseline_median_step_time"]
    return cols


def _solver_columns(cases: list) -> dict:
    """Medians of the full model with another linear solver."""
    return {
        "time_per_newton": _med(cases, ("derived", "time_per_newton")),
        "median_step_time": _med(cases, ("derived", "median_step_time")),
        "linear_iterations_per_newton": _med(
            cases, ("derived", "median_linear_iterations_per_newton")),
        "snes_iterations_per_step": _med(
            cases, ("derived", "median_snes_iterations_per_step")),
        "memory_per_dof_kb": _med(cases, ("derived", "memory_per_dof_kb")),
        "mumps_mb": cases[0]["mumps_mb"],
    }


def _parallel_summary(par: dict | None, rows: list) -> dict | None:
    """The 2-rank run (``data["parallel"]``) against the largest serial mesh (``rows[-1]``):
    the speed-ups; its error; None if there is none or it lacks that mesh."""
    if par and "summary" in par and rows:
        prow = {r["cells"]: r for r in par["summary"]["sizes"]}
        big = rows[-1]
        if big["cells"] not in prow:
            return None
        p = prow[big["cells"]]
        return {
            "ranks": par["ranks"], "cells": big["cells"], "dofs": big["dofs"],
            "serial_median_step_time": big["median_step_time"],
            "parallel_median_step_time": p["median_step_time"],
            "speedup_step_time": big["median_step_time"] / p["median_step_time"],
            "speedup_time_per_newton": big["time_per_newton"] / p["time_per_newton"],
            # CPU time of the time loop, serial / the busiest rank: what the speed-up
            # would be on otherwise idle cores if waiting cost nothing
            "cpu_time_ratio": big["cpu_time"] / p["cpu_time_max_rank"],
            "parallel_memory_per_dof_kb": p["memory_per_dof_kb"],
            "parallel_snes_iterations_per_step": p["median_snes_iterations_per_step"],
            "machine": par.get("machine_start"),
        }
    if par and "error" in par:
        return {"error": par["error"]}
    return None


def targets(summary: dict) -> list:
    """(name, measured, limit, met) of the issue's targets; on the largest mesh unless said."""
    rows = summary["sizes"]
    out = []

    def add(name, value, limit, met, where):
        out.append({"target": name, "value": value, "limit": limit,
                    "met": None if value is None or value != value or met is None
                    else bool(met),
                    "where": where})

    dmg = summary.get("damage")
    if dmg:
        post, where = dmg["regimes"]["post-peak"], f"damage case, plate {dmg['mesh']}"
        its = post["median_snes_iterations_per_step"]
        add("post-peak median SNES iterations per step", its, "<= 8",
            its is not None and its <= 8, where)
        ratio = post["time_per_newton_over_pre_damage"]
        add("post-peak / pre-damage time per Newton iteration", ratio, "<= 1.3",
            ratio is not None and ratio <= 1.3, where + " (residual + Jacobian + solve)")
        share = dmg["rejected_share"]
        add("rejected attempts / case wall time", share, "<= 0.15",
            share is not None and share <= 0.15, where)
    if not rows:
        return out
    big = rows[-1]

    # Newton iterations that assemble a Jacobian and factorize it; the iterations on the
    # last factors (CoupledProblem.stale_iterations) cost one residual and one solve each
    worst_lu = max(r["median_factorizations_per_step"] for r in rows)
    add("median fresh-Jacobian Newton iterations per step", worst_lu, "<= 5", worst_lu <= 5,
        "max over meshes of the median over steps (one LU each)")
    worst_its = max(r["median_snes_iterations_per_step"] for r in rows)
    add("median SNES iterations per step, incl. on old factors", worst_its, "n/a", None,
        "max over meshes; no limit: those on old factors cost one residual + solve")
    per_solve = max(r["median_snes_iterations_per_solve"] for r in rows)
    add("median SNES iterations per staggered pass", per_solve, "<= 5", per_solve <= 5,
        "max over meshes")
    ratio = [r.get("ratio_time_per_newton") for r in rows if "ratio_time_per_newton" in r]
    if ratio:
        add("full / baseline time per Newton iteration", max(ratio), "<= 1.5",
            max(ratio) <= 1.5, "max over meshes (residual + Jacobian + linear solve)")
    if "ratio_step_time" in big:
        add("full / baseline time per step, pre-damage", big["ratio_step_time"], "<= 1.6",
            big["ratio_step_time"] <= 1.6, f"{big['dofs']} dofs, median step times")
    rm = max(r["fractions"]["return_map"] for r in rows)
    add("return maps / step time", rm, "<= 0.10", rm <= 0.10, "max over meshes")
    rm_big = big["fractions"]["return_map"]
    add("return maps / step time (largest mesh)", rm_big, "<= 0.10", rm_big <= 0.10,
        f"{big['dofs']} dofs")
    comp = summary.get("compile", {})
    cold = comp.get("cold", {}).get("total")
    if cold is not None:
        add("cold compile of all forms and Expressions (s)", cold, "<= 30", cold <= 30,
            "fresh process, empty cache")
    warm = comp.get("warm", {}).get("compiled")
    if warm is not None:
        add("forms compiled on a warm start", warm, "== 0", warm == 0, "fresh process")
    par = summary.get("parallel", {})
    if "speedup_step_time" in par:
        add("2-rank speed-up (median step time)", par["speedup_step_time"], ">= 1.8",
            par["speedup_step_time"] >= 1.8, f"{par['dofs']} dofs")
    mem = big["memory_per_dof_kb"]
    add("peak memory added per DOF, MUMPS (KB)", mem, "<= 2", mem <= 2, f"{big['dofs']} dofs")
    ooc = big.get("solvers", {}).get("mumps_ooc")
    if ooc:
        m = ooc["memory_per_dof_kb"]
        add("peak memory added per DOF, MUMPS out-of-core (KB)", m, "<= 2", m <= 2,
            f"{big['dofs']} dofs, factors on disk")
    return out


def summary_lines(data: dict) -> list[str]:
    s = data["summary"]
    lines = [f"clot-fenicsx bench: {data['ranks']} rank(s), load average "
             f"{data['machine_start'].get('loadavg')} -> {data['machine_end'].get('loadavg')}, "
             f"{data['bench_wall']:.0f} s"]
    hdr = (f"{'dofs':>8} {'step s':>8} {'SNES/step':>9} {'/pass':>5} {'passes':>6} "
           f"{'t/Newton':>8} {'base t/N':>8} {'ratio':>6} {'ratio*':>6} "
           + " ".join(f"{p[:8]:>8}" for p in PARTS) + f" {'KB/DOF':>7}")
    lines += ["full model (MUMPS) per mesh, medians; parts in % of step time; ratio = full/"
              "baseline time per Newton iteration (assembly + solve), ratio* = whole step "
              "per Newton iteration", hdr]
    for r in s["sizes"]:
        lines.append(
            f"{r['dofs']:8d} {r['median_step_time']:8.3f} "
            f"{r['median_snes_iterations_per_step']:9.1f} "
            f"{r['median_snes_iterations_per_solve']:5.1f} {r['median_stagger_passes']:6.1f} "
            f"{r['time_per_newton']:8.3f} {r.get('baseline_time_per_newton', float('nan')):8.3f} "
            f"{r.get('ratio_time_per_newton', float('nan')):6.2f} "
            f"{r.get('ratio_step_time_per_newton', float('nan')):6.2f} "
            + " ".join(f"{100 * r['fractions'][p]:8.1f}" for p in PARTS)
            + f" {r['memory_per_dof_kb']:7.2f}")
    names = sorted({n for r in s["sizes"] for n in r.get("solvers", {})})
    for name in names:
        lines.append(f"{name} vs in-core MUMPS, full model:")
        lines.append(f"{'dofs':>8} {'KSP/Newton':>10} {'t/Newton':>8} {'MUMPS t/N':>9} "
                     f"{'KB/DOF':>7} {'MUMPS KB/DOF':>12}")
        for r in s["sizes"]:
            it = r.get("solvers", {}).get(name)
            if it:
                lines.append(f"{r['dofs']:8d} {it['linear_iterations_per_newton']:10.1f} "
                             f"{it['time_per_newton']:8.3f} {r['time_per_newton']:9.3f} "
                             f"{it['memory_per_dof_kb']:7.2f} {r['memory_per_dof_kb']:12.2f}")
    if "growth_exponent_step_time" in s:
        lines.append(f"growth with DOFs: step time ~ N^{s['growth_exponent_step_time']:.2f}, "
                     f"peak memory ~ N^{s['growth_exponent_memory']:.2f}")
    nc = s.get("newton_check")
    if nc:
        lines.append("tight Newton solve (full model, AD tangent): residual norms "
                     + ", ".join(f"{n:.2e}" for n in nc["residual_norms"])
                     + "; observed orders " + ", ".join(f"{q:.2f}" for q in nc["orders"])
                     + "; r_k+1/r_k^2 (relative) "
                     + ", ".join(f"{c:.3g}" for c in nc["quadratic_constants"]))
    comp = s.get("compile")
    if comp:
        for k, v in comp.items():
            if v.get("error"):
                lines.append(f"compile {k}: ERROR {v['error']}")
            else:
                lines.append(f"compile {k}: {v['total']:.2f} s in {v['builds']} builds, "
                             f"{v['compiled']} compiled (process {v['process_wall']:.1f} s)")
    par = s.get("parallel")
    if par:
        if "error" in par:
            lines.append(f"2 ranks: ERROR {par['error']}")
        else:
            lines.append(f"2 ranks, {par['dofs']} dofs: median step "
                         f"{par['serial_median_step_time']:.2f} s -> "
                         f"{par['parallel_median_step_time']:.2f} s, speed-up "
                         f"{par['speedup_step_time']:.2f} (time per Newton iteration "
                         f"{par['speedup_time_per_newton']:.2f}; CPU time serial / busiest "
                         f"rank {par['cpu_time_ratio']:.2f}; load average at the start "
                         f"{(par.get('machine') or {}).get('loadavg')})")
    lines += _damage_lines(s.get("damage"))
    lines.append("targets:")
    for t in s["targets"]:
        v = t["value"]
        vs = f"{v:.3g}" if isinstance(v, float) else str(v)
        state = {True: "met", False: "NOT met", None: "n/a"}[t["met"]]
        lines.append(f"  {t['target']:48s} {vs:>8} (target {t['limit']}) {state}  [{t['where']}]")
    return lines



def _damage_lines(d: dict | None) -> list[str]:
    """The damage-regime case: one row per regime, the split of the case's wall time."""
    if not d:
        return []
    lines = [f"damage regime: quick plate case {d['case']} ({d['dofs']} dofs, {d['ranks']} "
             f"rank(s), load {d['loadavg']}): {d['status']}, peak {_fmt(d['peak_force'], '.4g')} N "
             f"at u = {_fmt(d['u_c'], '.4g')} mm",
             f"{'regime':>23} {'steps':>5} {'acc. s':>7} {'rej.':>4} {'rej. s':>6} "
             f"{'step s':>6} {'SNES':>5} {'LU':>4} {'passes':>6} {'/solve':>6} {'RM its':>6} "
             f"{'t/Newton':>8} {'ratio':>5} {'ratio*':>6}"]
    for name, r in d["regimes"].items():
        lines.append(
            f"{name:>23} {r['steps']:5d} {r['accepted_time']:7.2f} {r['rejected_attempts']:4d} "
            f"{r['rejected_time']:6.2f} {_fmt(r['median_step_time'], '6.3f')} "
            f"{_fmt(r['median_snes_iterations_per_step'], '5.1f')} "
            f"{_fmt(r.get('median_jacobians_per_step'), '4.1f')} "
            f"{_fmt(r['median_stagger_passes'], '6.1f')} "
            f"{_fmt(r['median_snes_iterations_per_solve'], '6.1f')} "
            f"{_fmt(r['median_return_map_iterations'], '6.1f')} "
            f"{_fmt(r['time_per_newton'], '8.4f')} "
            f"{_fmt(r['time_per_newton_over_pre_damage'], '5.2f')} "
            f"{_fmt(r['step_time_per_newton_over_pre_damage'], '6.2f')}")
    lines.append("  (medians per accepted step; SNES: Newton iterations, LU: those with a "
                 "fresh Jacobian and factorization; ratio = time per Newton iteration, "
                 "assembly + solve, over the pre-damage regime's; ratio* = whole step per "
                 "Newton iteration)")
    lines.append(f"  wall {d['wall']:.1f} s = accepted steps {d['accepted_time']:.1f} + rejected "
                 f"attempts {d['rejected_time']:.1f} ({100 * d['rejected_share']:.1f} %) + driver "
                 f"between steps {d['driver_time']:.1f} + set-up, commit, output, end "
                 f"{d['other_time']:.1f}")
    lines.append(f"  Newton iterations {d['newton_iterations']} accepted + "
                 f"{d['rejected_newton_iterations']} in rejected attempts "
                 f"({100 * d['rejected_iteration_share']:.1f} %)")
    return lines
