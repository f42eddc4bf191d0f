"""The paper's statements about the single-edge cracked specimens of three fibrin contents
(Figs. 14-18, Sec. 4.2), measured on a ``sent-fibrin`` run (:mod:`clot_fenicsx.studies.sent`)
with the measures of :mod:`clot_fenicsx.studies.sent_measures`."""

from __future__ import annotations

import numpy as np

from .sent_measures import (
    crack_at_levels,
    crack_measures,
    damage_location,
    flow_towards_tip,
    fluid_at_tip,
    force_at,
    tip_pressure,
)

__all__ = ["fibrin_claims"]

#: the load levels of Figs. 15c-e (mm): the crack has crossed part of the ligament at the
#: first two, all of it at the last
CRACK_LEVELS = (15.0, 20.0, 24.0)
#: the load level after which the crack-tip pore pressure falls (Fig. 16, mm), and that of
#: the velocity field of Fig. 17 (mm)
PRESSURE_TURN, FLOW_LEVEL = 15.0, 20.0


def fibrin_claims(study, cfg, results: dict) -> None:
    """Every statement of Figs. 14-18 on the three cases (``results``: name -> CaseResult):
    those comparing the contents when all three are there, those of the low-fibrin
    specimen's fields when it is."""
    if all(n in results for n in ("high", "middle", "low")):
        _comparison_claims(study, cfg, results)
    if "low" in results:
        _low_fibrin_claims(study, results["low"])
        _tip_claims(study, results["low"])


def _comparison_claims(study, cfg, results: dict) -> None:
    """Fig. 14: strength, critical stretch and force at equal stretch against the fibrin
    content; that every case run to separation separates from the notch."""
    order = [results[n] for n in ("high", "middle", "low")]
    fmax = [r.peak.force for r in order]
    uc = [r.peak.displacement for r in order]
    passed = all(r.peak.passed for r in order)
    note = "" if passed else "a maximum that was not passed is the last converged point"
    study.claim("Fig. 14", "a clot with a higher fibrin content has a larger reaction force "
                "(strength) ...", "peak forces " + ", ".join(
                    f"{f:.4g}" for f in fmax) + " N for n_fib = 0.643, 0.35, 0.15",
                bool(fmax[0] > fmax[1] > fmax[2]), note)
    study.claim("Fig. 14", "... and a larger critical stretch",
                "u_c " + ", ".join(f"{u:.3g}" for u in uc) + " mm",
                bool(uc[0] > uc[1] > uc[2]), note)
    _equal_stretch_claim(study, order)
    if len(cfg["separated"]) > 1:
        _all_separate_claim(study, [results[n] for n in cfg["separated"]])


def _low_fibrin_claims(study, low):
    """Figs. 15-18 on the low-fibrin case: damage onset, where the crack starts and runs,
    separation, fluid at the tip."""
    # the paper: no damage at 3.33 mm, damage at the tip and crack growth from 10 mm on
    if low.snapshots:
        s0 = low.snapshots[0]
        d0 = float(s0.cell_data["damage"].max())
        study.claim("Fig. 15a", "at u_y = 3.33 mm the notch opens but no damage has initiated",
                    f"max d = {d0:.3g} at {s0.label}", bool(d0 < 0.01))
    if len(low.snapshots) > 1:
        s1 = low.snapshots[1]
        c1 = crack_measures(low, s1)
        w1 = damage_location(low, s1)
        study.claim("Fig. 15b", "damage initiates and accumulates at the crack tip by "
                    "u_y = 10 mm, then the crack propagates (Figs. 15b-e)",
                    f"at {s1.label}: max d within 3 mm of the notch tip {w1['d_notch']:.3g} "
                    f"(overall {w1['d_max']:.3g}); the region d > 0.5 d_max within 10 mm of the "
                    f"tip reaches {c1.get('damage_extent_mm', 0):.2g} mm ahead of it",
                    bool(w1["d_notch"] > 0.01),
                    "crack propagation needs post-peak steps" if not low.peak.passed else "")
    where = damage_location(low, low.peak_snapshot or low.last_snapshot)
    study.numbers["low_damage_location"] = where
    study.claim("Figs. 15b-e", "damage initiates at the crack (notch) tip and the crack "
                "propagates from there across the ligament",
                f"at {where['snapshot']}: max d = {where['d_max']:.3g} at ({where['x']:.1f}, "
                f"{where['y']:.1f}) mm; max d within 3 mm of the notch tip "
                f"{where['d_notch']:.3g}, within one pin diameter of a pin hole "
                f"{where['d_grips']:.3g}", bool(where["d_notch"] >= where["d_grips"]),
                "with the assumed grip geometry the pin-bearing zones damage first"
                if where["d_notch"] < where["d_grips"] else "")
    _separation_claim(study, low)
    extra = low.peak_snapshot or low.last_snapshot
    series = sorted(list(low.snapshots) + [extra] * all(
        abs(s.displacement - extra.displacement) > 1e-9 for s in low.snapshots),
        key=lambda s: s.displacement)
    tip_excess = [fluid_at_tip(low, s) for s in series]
    study.numbers["low_fluid_fraction_at_tip"] = tip_excess
    study.claim("Fig. 18", "fluid flows to the crack tip: the fluid fraction there becomes higher "
                "than in the rest of the specimen, more so with further stretch",
                "max n^F within 1 mm of the crack tip minus the median n^F: " + ", ".join(
                    f"{t['excess']:.3g} ({t['snapshot']})" for t in tip_excess),
                bool(tip_excess[-1]["excess"] > 0
                     and all(b["excess"] >= a["excess"] for a, b in zip(tip_excess,
                                                                         tip_excess[1:]))))
    study.numbers["low_levels"] = [s.displacement for s in low.snapshots]
    study.numbers["low_max_pore_pressure_kPa"] = [float(1e3 * s.point_data["p"].max())
                                                  for s in low.snapshots]
    study.numbers["low_max_fluid_fraction"] = [float(s.cell_data["fluid_fraction"].max())
                                               for s in low.snapshots]


def _separation_claim(study, low):
    """Figs. 15c-e on the low-fibrin case run to separation: where the crack started, how
    far it ran, whether the specimen separated, and the grips' damage at the end."""
    end = low.last_snapshot or low.peak_snapshot
    where_end = damage_location(low, end) if end is not None else {}
    study.numbers["low_damage_location_end"] = where_end
    sm = low.summary()
    crack = {k: sm.get(k) for k in ("separated", "initiation_site", "initiation_point",
                                    "initiation_displacement", "crack_length_mm",
                                    "crack_speed_mm_s", "transport_length_mm",
                                    "force_end_over_max")}
    study.numbers["low_crack"] = crack
    ligament = low.specimen.dimensions.ligament
    study.claim("Figs. 15c-e", "the crack propagates from the notch tip across the ligament "
                "until the specimen is separated",
                f"{low.status} at u_y = {low.curve['u'][-1]:.3g} mm (force "
                f"{100 * (crack['force_end_over_max'] or 0):.3f} % of its maximum); crack from "
                f"the {crack['initiation_site']} (initiated at u_y = "
                f"{crack['initiation_displacement'] or float('nan'):.3g} mm), "
                f"{crack['crack_length_mm'] or 0:.3g} mm long (ligament {ligament:g} mm); "
                f"largest damage at the grips {where_end.get('d_grips', float('nan')):.3g} "
                f"against {where_end.get('d_notch', float('nan')):.3g} at the notch",
                bool(crack["separated"] and crack["initiation_site"] == "notch"),
                "" if crack["separated"] else f"stopped: {low.status}")


def _all_separate_claim(study, runs):
    """Fig. 14 compares with fracture tests, which end with the specimen in two: every case
    run to separation must separate with its crack from the notch."""
    rows = [(r, r.summary()) for r in runs]
    study.claim("Fig. 14", "fracture tests of single-edge crack specimens of the three "
                "compositions (the specimens fail completely)",
                "; ".join(f"{r.name}: {r.status} at u_y = {r.curve['u'][-1]:.4g} mm, crack "
                          f"from the {sm.get('initiation_site')}" for r, sm in rows),
                all(bool(sm.get("separated")) and sm.get("initiation_site") == "notch"
                    for _, sm in rows))


def _equal_stretch_claim(study, order):
    """Fig. 14 before damage: at the same load-pin displacement (half the smallest critical
    displacement) the force grows with the fibrin content."""
    u = 0.5 * min(r.peak.displacement for r in order)
    forces = [force_at(r, u) for r in order]
    damage = [float(np.interp(u, r.curve["u"], r.curve["d_max"])) for r in order]
    study.numbers["force_at_equal_stretch"] = {"u_mm": u, "force_N": forces, "d_max": damage}
    study.claim("Fig. 14", "at the same stretch, a clot with more fibrin carries a larger force "
                "(before damage)",
                f"at u_y = {u:.3g} mm (half the smallest u_c): " + ", ".join(
                    f"{f:.4g}" for f in forces) + " N for n_fib = 0.643, 0.35, 0.15 (max d "
                + ", ".join(f"{d:.2g}" for d in damage) + ")",
                bool(forces[0] > forces[1] > forces[2]))


def _tip_claims(study, low):
    """Figs. 15c-e (the crack at 15, 20, 24 mm), 16 (the pore pressure at the crack tip rises,
    then falls after 15 mm) and 17 (the fluid flows towards the tip) on the low fibrin."""
    ligament = low.specimen.dimensions.ligament
    at = crack_at_levels(low, CRACK_LEVELS)
    study.numbers["low_crack_at_levels"] = at
    text = "; ".join(f"{a['crack_length_mm']:.3g} mm at u_y = {a['u_mm']:.4g} mm"
                     + ("" if a["reached"] else " (the run ended there)") for a in at)
    part = [a["crack_length_mm"] for a in at[:-1]]
    # all of it by the last level: the crack's length there, or a run that separated before
    whole = (at[-1]["crack_length_mm"] >= 0.95 * ligament
             or (not at[-1]["reached"] and bool(low.summary().get("separated"))))
    study.claim("Figs. 15c-e", f"the crack has crossed part of the ligament at u_y = "
                f"{CRACK_LEVELS[0]:g} and {CRACK_LEVELS[1]:g} mm and all of it at "
                f"{CRACK_LEVELS[2]:g} mm", f"crack length {text} (ligament {ligament:g} mm)",
                bool(0.0 < part[0] < 0.95 * ligament and part[1] >= part[0] and whole))
    snaps = list(low.snapshots)
    if low.last_snapshot is not None and (not snaps or low.last_snapshot.displacement
                                          > snaps[-1].displacement + 1e-9):
        snaps.append(low.last_snapshot)
    series = [tip_pressure(low, s) for s in snaps]
    study.numbers["low_tip_pressure"] = series
    us = np.array([t["u_mm"] for t in series])
    ps = np.array([t["abs_p_kPa"] for t in series])
    holds = None
    if len(us) >= 3 and us.max() > PRESSURE_TURN * 1.05:
        k = int(np.argmax(ps))
        holds = bool(0 < k < len(ps) - 1 and abs(us[k] - PRESSURE_TURN) <= 2.5
                     and np.all(ps[k + 1:] < ps[k]))
    study.claim("Fig. 16", "the pore pressure at the crack tip region first increases with the "
                f"stretch and decreases after u_y = {PRESSURE_TURN:g} mm",
                "largest |p| within 1 mm of the crack tip: " + ", ".join(
                    f"{t['abs_p_kPa']:.3g} kPa at {t['u_mm']:.4g} mm" for t in series), holds,
                "" if holds is not None else "needs fields beyond 15 mm")
    flow = [s for s in low.snapshots if abs(s.displacement - FLOW_LEVEL) < 1.0]
    if flow:  # the field of Fig. 17, at the 20 mm level
        f = flow_towards_tip(low, flow[0])
        study.numbers["low_flow_towards_tip"] = f
        study.claim("Fig. 17", "the pore pressure gradient drives the fluid towards the crack "
                    "tip", f"at u_y = {f['u_mm']:.4g} mm, of the radial Darcy flux within 2 mm "
                    f"of the crack tip {100 * f['share_towards_tip']:.0f} % points towards it "
                    f"(the radial components are {100 * f['radial_fraction']:.0f} % of the "
                    f"speeds; largest speed {f['max_speed_um_s']:.3g} um/s)",
                    bool(f["share_towards_tip"] > 0.5))
