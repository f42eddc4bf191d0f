r"""Single-edge cracked specimen loaded by rigid pins: fibrin content (paper Sec. 4.2,
Figs. 14-18) and loading rate (Sec. 4.3, Figs. 19-22).

Specimen ``meshes.single_edge_crack`` (20 x 50 mm, 5 mm U-notch at mid height, two pin holes
of radius 2.5 mm 35 mm apart; all assumed, the figure is missing), plane strain, thickness
6.5 mm. The specimen is held only by two rigid frictionless pins that fill the holes
(``clot_fenicsx.contact.RigidPin``, penalty contact): the fixture pin is fixed, the load pin
moves in +y at the loading rate. No Dirichlet condition; all faces impermeable (no drainage
condition is stated: the Abaqus default, zero flux). The force is the y force of the load pin
on the specimen (N, times 6.5 mm); the displacement is the load-pin travel u_y.

* ``sent-fibrin``: n^fib = 0.643, 0.35, 0.15 (presets high, middle, low) at 10 mm/min =
  1/6 mm/s, up to u_y = 24 mm; fields of the low-fibrin specimen at u_y = 3.33, 10, 15, 20,
  24 mm (damage, pore pressure, fluid fraction, fluid velocity: Figs. 15-18). The low-fibrin
  specimen, whose crack Fig. 15 follows, is loaded to complete separation (damage-increment
  limit 0.1 per step, twelve cut-backs; docs/fracture.md); the other two stop 2 % after
  their maximum force (``stop_drop``).
* ``sent-rates``: middle fibrin at 1/3, 1/6, 1/20, 1/40, 1/80, 1/200 mm/s; maximum force and
  critical displacement u_c (displacement at the maximum force) against the rate (Fig. 19);
  pore pressure, fluid fraction and velocity at u_c (Figs. 20-22). Each rate stops once the
  force has fallen 2 % below its maximum: Fig. 19 needs the maximum, and the post-peak steps
  at 50 um resolution are the most expensive ones (small increments, many passes).

``--quick``: a CI-sized mesh (h_min = 0.4 mm, h_max = 3 mm, 1.6k cells) cannot resolve the
table's nonlocal length l = sqrt(0.0289) = 0.17 mm; quick runs use c_d0/beta_d = 0.64 mm^2
(l = 0.8 mm = 2 h_min)
and stop shortly after the maximum force (larger increments, fewer steps); ``sent-rates``
runs three of the six rates (1/3, 1/40, 1/200 mm/s: the two ends and the paper's switch
point). Peak forces are therefore higher than with the table value, and a notch blunted by
l = 0.8 mm competes with the pin-bearing zones; only the trends between cases are compared.
"""

from __future__ import annotations

import math

import numpy as np

from ..crack import PAPER_DIFFUSIVITY
from ..postprocess import crack_angle
from .common import (
    Case,
    CaseSetup,
    Study,
    length_scale,
    model_parameters,
    plot_curves,
    to_separation,
)

RATE_10_MM_PER_MIN = 10.0 / 60.0  # mm/s
FIBRIN = (("high", 0.643), ("middle", 0.35), ("low", 0.15))
RATES = ((1 / 3, "1/3"), (1 / 6, "1/6"), (1 / 20, "1/20"), (1 / 40, "1/40"), (1 / 80, "1/80"),
         (1 / 200, "1/200"))
LEVELS = (3.33, 10.0, 15.0, 20.0, 24.0)  # mm, Figs. 15, 16, 18
#: the softening control's residual solid, relative to f_res (``residual_ratio``): the crack
#: of this specimen opens its broken cells to J = 2-130 (measured), where the residual
#: solid of ratio 1 still bridges 7 % of the peak force (docs/fracture.md, "Drainage of
#: broken points"); 0.1 lets it separate. The plate keeps 1 (with 0.1 its finest quick mesh
#: stalls after the peak).
RESIDUAL_RATIO = 0.1

FULL = {"resolution": "paper", "mesh": {}, "cd": None, "u_end": 40.0, "du": 0.25, "growth": 1.5,
        "stagger_tol": 1e-7,
        "du_max": 0.5, "stop_drop": None, "every": 10, "levels": LEVELS,
        "rates_u_end": 40.0, "rates_stop_drop": 0.02, "max_cutbacks": 6, "petsc": None}
QUICK = {"resolution": "quick", "mesh": {"h_min": 0.4, "h_max": 3.0, "h_hole": 1.0},
         "cd": 0.64, "u_end": 35.0, "du": 0.25, "growth": 1.5, "stagger_tol": 1e-5,
         "du_max": 1.5, "stop_drop": 0.02, "every": 4, "levels": (3.33, 10.0),
         "rates_u_end": 35.0, "rates_stop_drop": 0.02, "max_cutbacks": 4,
         # 8 Newton iterations before a cut-back: on the low-fibrin run to separation the
         # post-peak solves that need more rarely converge, and with 15 the failed
         # attempts cost 47 % more Newton iterations (1288 against 873; docs/performance.md,
         # "The single-edge specimen")
         "petsc": {"snes_max_it": 8}, "rates": (0, 3, 5)}
FULL["rates"] = tuple(range(len(RATES)))
#: the sent-fibrin case run to complete separation by the quick demo (Fig. 15 follows its
#: crack); the paper-resolution demo runs all three fibrin contents to separation (the quick
#: high and middle cases separate too, docs/fracture.md, but cost 6 min more than CI allows)
SEPARATED_CASE = "low"
QUICK["separated"] = (SEPARATED_CASE,)
FULL["separated"] = tuple(name for name, _ in FIBRIN)


def settings(quick: bool) -> dict:
    return dict(QUICK if quick else FULL)


def select_rates(names) -> list[tuple[float, str]]:
    """The entries of :data:`RATES` named by ``names`` ("1/3", "1/40", ... or a string
    "1/3,1/40"), fastest first (the order the rate claims assume); an unknown name raises
    ``ValueError`` listing the known ones."""
    if isinstance(names, str):
        names = [n for n in names.replace(" ", "").split(",") if n]
    known = {text: (rate, text) for rate, text in RATES}
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise ValueError(f"unknown loading rate(s) {', '.join(bad) or '(none given)'} for "
                         f"sent-rates; known (mm/s): {', '.join(known)}")
    if len(set(names)) != len(names):
        raise ValueError(f"loading rates given twice: {', '.join(names)}")
    return sorted((known[n] for n in names), reverse=True)


def _specimen(cfg):
    import meshes

    def build(comm):
        return meshes.build("single_edge_crack", comm, resolution=cfg["resolution"],
                            **cfg["mesh"])
    return build


def _setup_for(rate: float, u_end: float):
    def setup(specimen, model):
        from ..contact import RigidPin

        d = specimen.dimensions
        load = RigidPin("load_hole", d.load_hole_centre, d.pin_radius, velocity=(0.0, rate),
                        target=u_end)
        fixture = RigidPin("fixture_hole", d.fixture_hole_centre, d.pin_radius)
        a = d.crack_length
        tip = d.crack_tip

        def near_notch(p):  # within 3 mm of the notch tip (as damage_location)
            return np.hypot(p[:, 0] - tip[0], p[:, 1] - tip[1]) < 3.0

        def near_grips(p):  # within one pin diameter of a hole edge (as damage_location)
            out = np.zeros(len(p), dtype=bool)
            for c in (d.load_hole_centre, d.fixture_hole_centre):
                out |= np.hypot(p[:, 0] - c[0], p[:, 1] - c[1]) < 3.0 * d.pin_radius
            return out

        def right_edge(p):  # the free edge opposite the notch, where the crack arrives
            return p[:, 0] >= d.width * (1.0 - 1e-6)

        return CaseSetup(conditions=[], extra_terms=[load, fixture], reaction=load,
                         separation=(near_notch, right_edge),
                         window=(max(a - 3.0, 0.0), min(a + 9.0, d.width), -5.0, 5.0),
                         origin=tip, sites={"notch": near_notch, "grip": near_grips},
                         crack_zone=lambda p: ~near_grips(p),  # the tip: not a bearing zone
                         diffusivity=PAPER_DIFFUSIVITY)
    return setup


def _case(name, label, preset_name, rate, cfg, u_end, stop_drop, levels):
    from ..parameters import preset

    params = preset(preset_name)
    if cfg["cd"] is not None:
        params = params.replace(cd0_over_beta=cfg["cd"])
    softening_control = cfg.get("softening_control", True)
    params = model_parameters(params, softening_control, rate)
    if softening_control:
        params = params.replace(residual_ratio=RESIDUAL_RATIO)
    return Case(name=name, label=label, specimen=_specimen(cfg), params=params,
                setup=_setup_for(rate, u_end), rate=rate, u_end=u_end, du=cfg["du"],
                du_max=cfg["du_max"], stop_drop=stop_drop, snapshots=levels,
                every=cfg["every"], max_cutbacks=cfg["max_cutbacks"], growth=cfg["growth"],
                petsc_options=cfg["petsc"], problem_options={"stagger_tol": cfg["stagger_tol"]},
                meta={"n_fib": params.n_fib, "rate_mm_per_s": rate,
                      "cd0_over_beta_mm2": params.cd0_over_beta,
                      "l_mm": length_scale(params.cd0_over_beta)})


def _crack(result, snapshot=None):
    s = snapshot or result.peak_snapshot or result.last_snapshot
    d = result.specimen.dimensions
    if s is None:
        return {}
    # cells within 10 mm of the tip: the ligament ahead of it, not the pin-bearing zones
    c = crack_angle(s, d.crack_tip, (1.0, 0.0), threshold=0.5, max_distance=10.0)
    return {"snapshot": s.label, "crack_angle_deg": c.angle, "damage_extent_mm": c.extent,
            "damaged_area_mm2": c.area}


def damage_location(result, snapshot) -> dict:
    """Where the damage is largest: overall, near the notch tip (3 mm) and near the pin holes
    (within one pin diameter of a hole centre)."""
    d = result.specimen.dimensions
    c = snapshot.centroids()
    v = snapshot.cell_values("damage")
    near_tip = np.hypot(c[:, 0] - d.crack_tip[0], c[:, 1] - d.crack_tip[1]) < 3.0
    near_pins = np.zeros(len(c), dtype=bool)
    for centre in (d.load_hole_centre, d.fixture_hole_centre):
        near_pins |= np.hypot(c[:, 0] - centre[0], c[:, 1] - centre[1]) < 3.0 * d.pin_radius
    i = int(np.argmax(v))
    return {"snapshot": snapshot.label, "d_max": float(v[i]), "x": float(c[i, 0]),
            "y": float(c[i, 1]), "d_notch": float(v[near_tip].max(initial=0.0)),
            "d_grips": float(v[near_pins].max(initial=0.0))}


def fluid_at_tip(result, snapshot, radius: float = 1.0) -> dict:
    """Largest fluid fraction within ``radius`` of the notch tip, and its excess over the
    specimen's median (the uniform initial value is 1 - n_0S)."""
    d = result.specimen.dimensions
    c = snapshot.centroids()
    n_f = snapshot.cell_values("fluid_fraction")
    near = np.hypot(c[:, 0] - d.crack_tip[0], c[:, 1] - d.crack_tip[1]) < radius
    top = float(n_f[near].max()) if near.any() else float("nan")
    return {"snapshot": snapshot.label, "tip_max": top, "median": float(np.median(n_f)),
            "excess": top - float(np.median(n_f))}


def _pin_window(snapshot, result, half=6.0):
    """A window around the (deformed) notch tip of a snapshot."""
    d = result.specimen.dimensions
    tip = np.asarray(d.crack_tip)
    if "u" in snapshot.point_data:
        i = int(np.argmin(np.linalg.norm(snapshot.points - tip, axis=1)))
        tip = tip + snapshot.point_data["u"][i]
    return (tip[0] - 4.0, tip[0] + 2 * half - 4.0, tip[1] - half, tip[1] + half)


# --------------------------------------------------------------------------- fibrin

def run_fibrin(quick: bool = False, out="results/sent-fibrin", comm=None,
               plots: bool = True, softening_control: bool = True) -> dict:
    """Three fibrin contents at 10 mm/min (Figs. 14-18); returns the summary (every rank)."""
    cfg = settings(quick)
    cfg["softening_control"] = softening_control
    study = Study("sent-fibrin", "Single-edge cracked specimens with three fibrin contents",
                  out, quick, comm, figures_paper="Figs. 14-18 (Sec. 4.2)",
                  softening_control=softening_control)
    study.section("Model and set-up", __doc__.split("\n\n", 1)[1])
    results = {}
    for name, n_fib in FIBRIN:
        levels = cfg["levels"] if name == "low" else ()
        case = _case(f"fibrin_{name}", f"n_fib = {n_fib:g} ({name})", name, RATE_10_MM_PER_MIN,
                     cfg, cfg["u_end"], cfg["stop_drop"], levels)
        if name in cfg["separated"]:
            case = to_separation(case)
        results[name] = study.run(case)
    order = [results[n] for n, _ in FIBRIN]  # high, middle, low
    fmax = [r.peak.force for r in order]
    uc = [r.peak.displacement for r in order]
    study.numbers.update({
        "n_fib": [n for _, n in FIBRIN],
        "peak_force_N": fmax,
        "critical_displacement_mm": uc,
        "peak_passed": [r.peak.passed for r in order],
        "crack": {r.name: _crack(r) for r in order},
    })
    passed = all(r.peak.passed for r in order)
    note = "" if passed else "a maximum that was not passed is the last converged point"
    study.claim("Fig. 14", "a clot with a higher fibrin content has a larger reaction force "
                "(strength) ...", "peak forces " + ", ".join(
                    f"{f:.4g}" for f in fmax) + " N for n_fib = 0.643, 0.35, 0.15",
                bool(fmax[0] > fmax[1] > fmax[2]), note)
    study.claim("Fig. 14", "... and a larger critical stretch",
                "u_c " + ", ".join(f"{u:.3g}" for u in uc) + " mm",
                bool(uc[0] > uc[1] > uc[2]), note)
    if len(cfg["separated"]) > 1:
        _all_separate_claim(study, [results[n] for n in cfg["separated"]])
    low = results["low"]
    _low_fibrin_claims(study, low)
    if plots and study.rank0:
        _fibrin_figures(study, order, low)
    return study.write()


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
        c1 = _crack(low, s1)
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
    series = list(low.snapshots) + [low.peak_snapshot or low.last_snapshot]
    tip_excess = [fluid_at_tip(low, s) for s in series]
    study.numbers["low_fluid_fraction_at_tip"] = tip_excess
    study.claim("Fig. 18", "fluid flows to the crack tip: the fluid fraction there becomes higher "
                "than in the rest of the specimen, more so with further stretch",
                "max n^F within 1 mm of the notch tip minus the median n^F: " + ", ".join(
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


def _fibrin_figures(study, order, low):
    from ..field_plots import plot_field, plot_vectors

    plot_curves(order, study.figure("fig14_force_displacement.png",
                                    "Fig. 14: force-displacement, three fibrin contents"),
                xlabel="load-pin displacement u_y (mm)", ylabel="force (N, 6.5 mm thick)",
                title="single-edge cracked specimen, 10 mm/min")
    snaps = list(low.snapshots) + [low.peak_snapshot, low.last_snapshot]
    snaps = [s for s in snaps if s is not None]
    titles = [s.label for s in snaps]
    for name, fig, what in (("damage", "fig15", "damage"), ("p", "fig16", "pore pressure"),
                            ("fluid_fraction", "fig18", "fluid volume fraction")):
        plot_field(snaps, name, study.figure(f"{fig}_{name}_low.png",
                                             f"{fig.replace('fig', 'Fig. ')}: {what}, low fibrin"),
                   titles=titles, deformed=True)
        w = _pin_window(snaps[-1], low)
        plot_field(snaps, name, study.figure(f"{fig}_{name}_low_tip.png",
                                             f"{what} near the notch tip (undeformed)"),
                   titles=titles, deformed=False,
                   window=(w[0], w[1], -6.0, 6.0))
    s = snaps[-1]
    plot_field(s, "darcy_velocity", study.figure("fig17a_velocity_low.png",
                                                 f"Fig. 17a: fluid velocity, {s.label}"))
    plot_vectors(s, study.figure("fig17b_velocity_tip_low.png",
                                 f"Fig. 17b: fluid velocity at the notch tip, {s.label}"),
                 window=_pin_window(s, low, 3.0), title=s.label)


# --------------------------------------------------------------------------- rates

def run_rates(quick: bool = False, out="results/sent-rates", comm=None, plots: bool = True,
              softening_control: bool = True, rates=None, combine=None) -> dict:
    """Middle fibrin at six loading rates (Fig. 19); returns the summary (every rank).

    ``rates``: a subset (see :func:`select_rates`). ``combine``: output folders of finished
    ``sent-rates`` runs (e.g. of subsets run as separate jobs) whose cases are analysed
    together instead of running any case (``quick`` and ``softening_control`` must match them)."""
    cfg = settings(quick)
    cfg["softening_control"] = softening_control
    study = Study("sent-rates", "Single-edge cracked specimen at six loading rates", out, quick,
                  comm, figures_paper="Fig. 19 (and 20-22)", softening_control=softening_control)
    study.section("Model and set-up", __doc__.split("\n\n", 1)[1])
    if combine:
        if rates is not None:
            raise ValueError("give either rates (to run) or combine (finished runs), not both")
        for folder in combine:
            study.add_finished(folder)
        by_rate = {r.meta["rate_mm_per_s"]: r for r in study.results}
        known = {rate: text for rate, text in RATES}
        rates = sorted(((r, known.get(r, f"{r:.4g}")) for r in by_rate), reverse=True)
        results = [by_rate[r] for r, _ in rates]
        study.results[:] = results
    else:
        rates = [RATES[i] for i in cfg["rates"]] if rates is None else select_rates(rates)
        results = []
        for rate, text in rates:
            results.append(study.run(_case(f"rate_{text.replace('/', '_')}", f"{text} mm/s",
                                           "middle", rate, cfg, cfg["rates_u_end"],
                                           cfg["rates_stop_drop"], ())))
    rr = np.array([r for r, _ in rates])
    fmax = np.array([r.peak.force for r in results])
    uc = np.array([r.peak.displacement for r in results])
    study.numbers.update({
        "rates_mm_per_s": rr.tolist(), "peak_force_N": fmax.tolist(),
        "critical_displacement_mm": uc.tolist(),
        "peak_passed": [r.peak.passed for r in results],
    })
    # the paper's two stages: as the rate falls from 1/3 to 1/40 mm/s, u_c and F_max rise
    # (stage I); below 1/40 mm/s they fall (stage II)
    k = int(np.argmax(uc))
    # testable with 1/40 mm/s and a faster and a slower rate
    testable = bool(np.any(np.isclose(rr, 1 / 40)) and rr.max() > 1 / 40 and rr.min() < 1 / 40)
    study.numbers["rate_of_largest_u_c"] = float(rr[k])
    passed = all(r.peak.passed for r in results)
    note = "" if passed else "some maxima were not passed (last converged point)"
    kf = int(np.argmax(fmax))
    study.numbers["rate_of_largest_force"] = float(rr[kf])
    names = ", ".join(t for _, t in rates)
    study.claim("Fig. 19b", "two stages: the critical displacement u_c increases as the rate "
                "falls from 1/3 to 1/40 mm/s (stage I) and decreases below 1/40 mm/s (stage II)",
                "u_c " + ", ".join(f"{u:.3g}" for u in uc) + f" mm for rates {names} mm/s; "
                f"largest at {rates[k][1]} mm/s",
                bool(0 < k < len(rr) - 1 and math.isclose(rr[k], 1 / 40)) if testable
                else None, note)
    study.claim("Fig. 19b", "the maximum force follows the same two stages (largest at "
                "~1/40 mm/s)", "F_max " + ", ".join(f"{f:.4g}" for f in fmax)
                + f" N for rates {names} mm/s; largest at {rates[kf][1]} mm/s",
                bool(0 < kf < len(rr) - 1 and math.isclose(rr[kf], 1 / 40)) if testable
                else None, note)
    stiff = [float(np.interp(min(2.0, r.curve["u"][-1]), np.r_[0, r.curve["u"]],
                             np.r_[0, r.curve["F"]])) for r in results]
    study.numbers["force_at_2mm_N"] = stiff
    study.claim("Fig. 19a", "the force-displacement curve is stiffer at a higher loading rate",
                "force at u_y = 2 mm: " + ", ".join(f"{f:.4g}" for f in stiff) + " N",
                bool(np.all(np.diff(stiff) < 0)))
    if plots and study.rank0:
        _rates_figures(study, results, rr, fmax, uc, rates)
    return study.write()


def _rates_figures(study, results, rr, fmax, uc, rates):
    from ..field_plots import plot_field
    from .common import _pyplot

    plot_curves(results, study.figure("fig19a_force_displacement.png",
                                      "Fig. 19a: force-displacement at six loading rates"),
                xlabel="load-pin displacement u_y (mm)", ylabel="force (N, 6.5 mm thick)",
                title="middle fibrin content")
    plt = _pyplot()
    fig, ax1 = plt.subplots(figsize=(5.6, 4.0), constrained_layout=True)
    ax1.semilogx(rr, uc, "o-", color="C0", label="u_c")
    ax1.set_xlabel("loading rate (mm/s)")
    ax1.set_ylabel("critical displacement u_c (mm)", color="C0")
    ax2 = ax1.twinx()
    ax2.semilogx(rr, fmax, "s--", color="C3", label="F_max")
    ax2.set_ylabel("maximum force (N)", color="C3")
    ax1.axvline(1 / 40, color="grey", lw=0.8, ls=":")
    ax1.grid(True, alpha=0.3)
    fig.savefig(study.figure("fig19b_uc_fmax_vs_rate.png",
                             "Fig. 19b: critical displacement and maximum force vs rate"), dpi=150)
    plt.close(fig)
    snaps = [r.peak_snapshot or r.last_snapshot for r in results]
    titles = [f"{t} mm/s\n{s.label}" for (_, t), s in zip(rates, snaps)]
    for name, fig_no in (("p", 20), ("fluid_fraction", 21), ("darcy_velocity", 22)):
        plot_field(snaps, name, study.figure(f"fig{fig_no}_{name}_rates.png",
                                             f"Fig. {fig_no}: {name} at the maximum force"),
                   titles=titles, deformed=False,
                   window=(1.0, 13.0, -6.0, 6.0), panel_width=2.6)
