r"""Double-edge cracked specimen under combined tension and shear (paper Sec. 4.4,
Figs. 24-27) and constant vs evolving regularization (Fig. 28).

Specimen ``meshes.double_edge_crack`` (20 x 20 mm, two collinear 5 mm U-notches at mid height
from the left and right edges; assumed, the figure is missing), plane strain, thickness
6.5 mm, low fibrin content (n^fib = 0.15). ``bottom`` fixed (u_x = u_y = 0); ``top`` moved
with u_x = t/6 mm (shear rate 1/6 mm/s) and u_y = (u_y/u_x) u_x; all faces impermeable (no
drainage condition is stated). Two reactions on ``top`` (N, times 6.5 mm): the shear force
F_x (the time loop's reaction) and the tensile force F_y (``CoupledProblem.reaction_of``).

* ``mixed-mode``: u_y/u_x = 0.5, 0.75, 1.0; tensile force vs u_y and shear force vs u_x
  (Fig. 24); and pure tension (u_x = 0, u_y = t/6 mm), whose crack runs along x (Fig. 25);
  damage (Figs. 25, 26) and void ratio (Fig. 27) contours, crack deflection angle from the
  damage field ahead of each notch tip (``postprocess.crack_angle``: least-squares line
  through the tip of the cells with d > 0.5 d_max, counter-clockwise from the notch
  direction; by the point symmetry of the specimen both cracks deflect alike);
* ``regularization``: u_y/u_x = 0.5 with c_d = c_d0 t(d~) (evolving, the paper's model) and
  c_d = c_d0 (constant, "conventional"); width and area of the damage band ahead of the left
  notch at the same displacement (Fig. 28).

``--quick``: the quick mesh (h_min = 0.35 mm) cannot resolve l = sqrt(0.0289) = 0.17 mm;
quick runs use c_d0/beta_d = 0.49 mm^2 (l = 0.7 mm = 2 h_min), larger increments, and stop
shortly after the maximum force.
"""

from __future__ import annotations

import math

import numpy as np

from ..postprocess import band_profile, band_region, crack_angle, peak
from .common import (
    Case,
    CaseSetup,
    Study,
    crack_mesh,
    length_scale,
    model_parameters,
    plot_curves,
)

SHEAR_RATE = 1.0 / 6.0  # mm/s (Sec. 4.4)
RATIOS = (0.5, 0.75, 1.0)
#: the ratio of Fig. 25's pure-tension case: u_x = 0, u_y = t/6 mm (its crack runs along x)
TENSION = math.inf
#: the softening control of this specimen (docs/fracture.md, "The double-edge specimen" and
#: "The nonlocal equation in broken elements"): points start to break at f = 2 f_res = 0.06
#: (d >= 0.94 d_cri) instead of 0.006, into a residual solid of r_res f_res = 0.0009 of the
#: intact moduli. With the default f_res = 0.003 the Newton solve stalls at the notch roots
#: at 87 % of the peak, in almost broken points (d up to 0.996 d_cri, J < 1 but sheared past
#: I1 = 3, under pore suction) that are degraded but not yet handed over; with r_res = 0.1 the
#: residual solid of the opened band carries 6-9 % of the peak in shear. With f_res = r_res =
#: 0.03 the quick case separates at u_y/u_x = 0.5, 0.75 and 1.0; the peak is 0.23 % higher and
#: u_c 0.07 % earlier than with the default f_res (r_res acts only on broken points).
F_RES = 0.03
RESIDUAL_RATIO = 0.03
#: this specimen's tau_d, relative to SOFTENING_CONTROL's (docs/fracture.md, "A small tau_d
#: by default"): 8, i.e. 0.3 s at 1/6 mm/s, the value of all demos before 2026-12-25. With
#: the default or twice it the quick case at u_y/u_x = 0.5 stalls on the Ybar rows of the
#: band after the peak (at 11 % of the peak with twice it); with 4 times it the cases at 0.5,
#: 0.75 and 1.0 separate, the pure-tension case is untried. Halving 8 to 4 moves the quick
#: peak at u_y/u_x = 0.5 by -0.74 % and u_c by -0.76 % (the 1 % rule of docs/parameters.md
#: holds on the quick mesh; at the paper's resolution it is not measured)
TAU_D_FACTOR = 8.0

FULL = {"resolution": "paper", "mesh": {}, "cd": None, "u_end": 12.0, "du": 0.1,
        "du_max": 0.25, "stop_drop": 0.5, "every": 10, "max_cutbacks": 6, "petsc": None}
QUICK = {"resolution": "quick", "mesh": {}, "cd": 0.49, "u_end": 10.0, "du": 0.75,
         "du_max": 1.0, "stop_drop": 0.02, "every": 4, "max_cutbacks": 4,
         "petsc": {"snes_max_it": 15}}


def settings(quick: bool) -> dict:
    """The demo's settings (``QUICK`` or ``FULL``), with the demo command's crack-path mesh
    size (``--crack-h-min``, :func:`~clot_fenicsx.studies.common.crack_mesh`) if given."""
    return crack_mesh(dict(QUICK if quick else FULL))


def _specimen(cfg):
    import meshes

    def build(comm):
        return meshes.build("double_edge_crack", comm, resolution=cfg["resolution"],
                            **cfg["mesh"])
    return build


def _setup_for(ratio: float):
    """Bottom fixed; top: u_x = t/6 mm and u_y = ratio u_x, or (``TENSION``) u_x = 0 and
    u_y = t/6 mm, then the tensile force is the time loop's reaction."""
    tension = math.isinf(ratio)

    def setup(specimen, model):
        from ..boundary import Displacement

        def u_y(problem, t):
            return (1.0 if tension else ratio) * SHEAR_RATE * t

        d = specimen.dimensions

        def near(tip):  # within two notch-tip diameters (4 rho) of a notch tip
            def inside(p):
                return np.hypot(p[:, 0] - tip[0], p[:, 1] - tip[1]) <= 4.0 * d.notch_tip_radius
            return inside

        return CaseSetup(
            conditions=[Displacement("bottom", 0), Displacement("bottom", 1),
                        Displacement("top", 0, rate=0.0 if tension else SHEAR_RATE),
                        Displacement("top", 1, rate=SHEAR_RATE * (1.0 if tension else ratio))],
            reaction=("top", 1) if tension else ("top", 0),
            probes={"F_y": ("top", 1), "u_y": u_y},
            # separated: the shear force below 5 % of its maximum and a broken band from
            # one notch tip to the other (docs/fracture.md "Measures")
            separation=(near(d.left_tip), near(d.right_tip)),
        )
    return setup


def _case(name, label, ratio, cfg, evolving=True, levels=(), initial=False):
    from ..parameters import preset

    params = preset("low").replace(evolving_regularization=evolving)
    if cfg["cd"] is not None:
        params = params.replace(cd0_over_beta=cfg["cd"])
    softening_control = cfg.get("softening_control", True)
    params = model_parameters(params, softening_control, SHEAR_RATE)
    if softening_control:
        params = params.replace(f_res=F_RES, residual_ratio=RESIDUAL_RATIO,
                                tau_d=TAU_D_FACTOR * params.tau_d)
    return Case(name=name, label=label, specimen=_specimen(cfg), params=params,
                setup=_setup_for(ratio), rate=SHEAR_RATE, u_end=cfg["u_end"], du=cfg["du"],
                du_max=cfg["du_max"], stop_drop=cfg["stop_drop"], snapshots=tuple(levels),
                snapshot_initial=initial,
                every=cfg["every"], max_cutbacks=cfg["max_cutbacks"],
                petsc_options=cfg["petsc"],
                meta={"ratio_uy_ux": None if math.isinf(ratio) else ratio,
                      "pure_tension": math.isinf(ratio), "evolving_regularization": evolving,
                      "cd0_over_beta_mm2": params.cd0_over_beta,
                      "l_mm": length_scale(params.cd0_over_beta)})


def crack_angles(result, snapshot) -> dict:
    """Deflection of both cracks (degrees) from the damage of ``snapshot``."""
    d = result.specimen.dimensions
    half = 0.5 * d.ligament
    left = crack_angle(snapshot, d.left_tip, (1.0, 0.0), threshold=0.5, max_distance=half)
    right = crack_angle(snapshot, d.right_tip, (-1.0, 0.0), threshold=0.5, max_distance=half)
    angles = [a for a in (left.angle, right.angle) if math.isfinite(a)]
    return {"snapshot": snapshot.label, "left_deg": left.angle, "right_deg": right.angle,
            "mean_deg": float(np.mean(angles)) if angles else math.nan,
            "left_centroid_deg": left.centroid_angle, "right_centroid_deg": right.centroid_angle,
            "left_extent_mm": left.extent, "right_extent_mm": right.extent}


def band_ahead_of_tip(result, snapshot, threshold=0.5) -> dict:
    """Damage band ahead of the left notch: region d > threshold max (in the half ligament,
    |y| <= 4 mm) and the profile along x = tip + 1 mm."""
    d = result.specimen.dimensions
    tx, ty = d.left_tip
    window = (tx - 0.5, 0.5 * d.width, ty - 4.0, ty + 4.0)
    reg = band_region(snapshot, "damage", threshold, window=window)
    prof = band_profile(snapshot, "damage", (tx + 1.0, ty - 4.0), (tx + 1.0, ty + 4.0),
                        threshold, reference="line")
    d01 = float(np.sum(snapshot.areas()[snapshot.cell_values("damage") > 0.1]))
    return {"snapshot": snapshot.label, "u_x_mm": snapshot.displacement,
            "band_width_region_mm": reg.width, "band_area_mm2": reg.area,
            "band_length_mm": reg.length, "band_width_profile_mm": prof.width,
            "d_max": reg.maximum, "area_d_above_0.1_mm2": d01}


def _tensile_peak(r):
    return peak(r.curve["u_y"], r.curve["F_y"])


# --------------------------------------------------------------------------- mixed mode

def run_mixed_mode(quick: bool = False, out="results/mixed-mode", comm=None,
                   plots: bool = True, softening_control: bool = True) -> dict:
    """u_y/u_x = 0.5, 0.75, 1.0 (Figs. 24-27); returns the summary (every rank)."""
    cfg = settings(quick)
    cfg["softening_control"] = softening_control
    study = Study("mixed-mode", "Double-edge cracked specimen under tension and shear", out,
                  quick, comm, figures_paper="Figs. 24-27 (Sec. 4.4)",
                  softening_control=softening_control)
    study.section("Model and set-up", __doc__.split("\n\n", 1)[1])
    levels = tuple(np.round(np.linspace(0.0, cfg["u_end"], 6)[1:], 3))
    results = []
    for ratio in RATIOS:
        results.append(study.run(_case(f"ratio_{ratio:g}", f"u_y/u_x = {ratio:g}", ratio, cfg,
                                       levels=levels if ratio == 0.75 else (),
                                       initial=ratio == 0.75)))
    tension = study.run(_case("tension", "pure tension (u_x = 0)", TENSION, cfg))
    tens = [_tensile_peak(r) for r in results]
    shear = [r.peak for r in results]
    angles = [crack_angles(r, r.peak_snapshot or r.last_snapshot) for r in results]
    last_angles = [crack_angles(r, r.last_snapshot) for r in results]
    tension_angle = crack_angles(tension, tension.peak_snapshot or tension.last_snapshot)
    study.numbers.update({
        "ratios": list(RATIOS),
        "tension_peak_force_N": tension.peak.force,
        "tension_critical_displacement_mm": tension.peak.displacement,
        "tension_crack_angle_at_peak": tension_angle,
        "tensile_peak_force_N": [p.force for p in tens],
        "tensile_critical_displacement_mm": [p.displacement for p in tens],
        "shear_peak_force_N": [p.force for p in shear],
        "shear_critical_displacement_mm": [p.displacement for p in shear],
        "crack_angle_at_peak": angles,
        "crack_angle_last": last_angles,
    })
    note = "" if all(p.passed for p in shear) else "some maxima not passed (last converged point)"
    fy = np.array([p.force for p in tens])
    fx = np.array([abs(p.force) for p in shear])
    per_ratio = fy / np.array(RATIOS)
    spread = 100 * np.ptp(per_ratio) / per_ratio.mean()
    study.claim("Fig. 24a", "the tensile strength increases with u_y/u_x ...",
                "max F_y " + ", ".join(f"{f:.4g}" for f in fy) + " N for u_y/u_x = 0.5, 0.75, 1",
                bool(np.all(np.diff(fy) > 0)), note)
    study.claim("Fig. 24a", "... roughly in proportion to u_y/u_x",
                "F_y,max/(u_y/u_x) = " + ", ".join(f"{f:.4g}" for f in per_ratio)
                + f" N (spread {spread:.0f} % of the mean; proportional: equal values)",
                bool(spread < 25.0), "criterion: spread < 25 %")
    study.claim("Fig. 24b", "the shear strength shows the opposite trend (decreases with "
                "u_y/u_x)", "max |F_x| " + ", ".join(f"{f:.4g}" for f in fx) + " N",
                bool(np.all(np.diff(fx) < 0)), note)
    mean = [a["mean_deg"] for a in angles] + [tension_angle["mean_deg"]]
    ok = all(math.isfinite(a) for a in mean)
    study.claim("Fig. 25", "the crack deviates from the x axis; most for u_y/u_x = 0.5, the "
                "deviation angle reduces as u_y/u_x increases; in pure tension the crack runs "
                "along x", "deflection (mean of both cracks, at the maximum force) " + ", ".join(
                    f"{a:.1f}°" for a in mean) + " for u_y/u_x = 0.5, 0.75, 1 and pure tension",
                bool(np.all(np.diff(np.abs(mean)) < 0) and abs(mean[-1]) < 5.0) if ok else None,
                "angle of the damage zone ahead of the tip; pre-peak this is the process "
                "zone, not yet a propagated crack" if not all(p.passed for p in shear) else "")
    r75 = results[1]
    _evolution_claims(study, r75)
    if plots and study.rank0:
        _mixed_figures(study, results, r75, tension)
    return study.write()


def _evolution_claims(study, r75):
    """Figs. 26-27 on u_y/u_x = 0.75: damage, then a crack, at the tips; the void ratio
    grows there."""
    series = [s for s in r75.snapshots]
    if series:
        dm = [float(s.cell_data["damage"].max()) for s in series]
        study.claim("Fig. 26", "no damage at first; damage initiates and accumulates at the crack "
                    "tips, then the crack extends",
                    "max d at u_x = " + ", ".join(f"{s.displacement:.3g}" for s in series)
                    + " mm: " + ", ".join(f"{v:.3g}" for v in dm),
                    bool(dm[0] < 0.05 and np.all(np.diff(dm) >= 0)))
        vr = []
        for s in series:
            v = s.cell_values("void_ratio")
            c = s.centroids()[int(np.argmax(v))]
            tip = np.asarray(r75.specimen.dimensions.left_tip)
            tip2 = np.asarray(r75.specimen.dimensions.right_tip)
            vr.append((float(v.max()), float(np.ptp(v)),
                       float(min(np.linalg.norm(c - tip), np.linalg.norm(c - tip2)))))
        study.numbers["void_ratio_series"] = [
            {"u_x_mm": s.displacement, "max": a, "range": b, "argmax_distance_to_tip_mm": c}
            for s, (a, b, c) in zip(series, vr)]
        study.claim("Fig. 27", "the void ratio is uniform initially and grows at the crack tips "
                    "as fluid flows there", "void-ratio range " + ", ".join(
                        f"{b:.3g}" for _, b, _ in vr) + "; its maximum lies " + ", ".join(
                        f"{c:.2g}" for _, _, c in vr) + " mm from a notch tip",
                    bool(vr[-1][1] > vr[0][1] and vr[-1][2] < 2.0))


def _mixed_figures(study, results, r75, tension):
    from ..field_plots import plot_field
    from .common import _pyplot

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.3), constrained_layout=True)
    plot_curves(results, None, x="u_y", y="F_y", xlabel="tensile displacement u_y (mm)",
                ylabel="tensile force F_y (N)", title="(a) tension", ax=axes[0])
    plot_curves(results, None, x="u", y="F", xlabel="shear displacement u_x (mm)",
                ylabel="shear force F_x (N)", title="(b) shear", ax=axes[1])
    fig.savefig(study.figure("fig24_force_displacement.png",
                             "Fig. 24: tensile (a) and shear (b) force-displacement"), dpi=150)
    plt.close(fig)
    fig25 = results + [tension]
    snaps = [r.peak_snapshot or r.last_snapshot for r in fig25]
    plot_field(snaps, "damage", study.figure("fig25_damage_ratios.png",
                                             "Fig. 25: damage (undeformed) at the maximum force"),
               titles=[f"{r.label}\n{s.label}" for r, s in zip(fig25, snaps)],
               deformed=False, clim=(0.0, max(float(s.cell_data["damage"].max())
                                              for s in snaps) or 1.0))
    snaps = [r.last_snapshot for r in fig25]
    plot_field(snaps, "damage", study.figure("fig25_damage_ratios_last.png",
                                             "damage (undeformed) at the last step"),
               titles=[f"{r.label}\n{s.label}" for r, s in zip(fig25, snaps)], deformed=False)
    series = list(r75.snapshots)
    if r75.peak_snapshot is not None:
        series.append(r75.peak_snapshot)
    series.sort(key=lambda s: s.displacement)
    if series:
        plot_field(series, "damage", study.figure("fig26_damage_evolution.png",
                                                  "Fig. 26: damage evolution, u_y/u_x = 0.75"),
                   deformed=True, panel_width=2.6)
        plot_field(series, "void_ratio", study.figure(
            "fig27_void_ratio_evolution.png", "Fig. 27: void ratio, u_y/u_x = 0.75"),
                   deformed=True, panel_width=2.6)


# --------------------------------------------------------------------------- regularization

def run_regularization(quick: bool = False, out="results/regularization", comm=None,
                       plots: bool = True, softening_control: bool = True) -> dict:
    """Constant vs evolving c_d at u_y/u_x = 0.5 (Fig. 28); returns the summary."""
    cfg = settings(quick)
    cfg["softening_control"] = softening_control
    study = Study("regularization", "Constant vs evolving regularization parameter", out, quick,
                  comm, figures_paper="Fig. 28 (Sec. 4.4)", softening_control=softening_control)
    study.section("Model and set-up", __doc__.split("\n\n", 1)[1])
    levels = tuple(np.round(np.linspace(0.0, cfg["u_end"], 11)[1:], 3))
    cases = {}
    for evolving, key, label in ((False, "constant", "constant c_d = c_d0"),
                                 (True, "evolving", "evolving c_d = c_d0 t(d~)")):
        cases[key] = study.run(_case(f"cd_{key}", label, 0.5, cfg, evolving=evolving,
                                     levels=levels))
    const, evol = cases["constant"], cases["evolving"]
    # the same displacement: the largest snapshot level reached by both
    common = list(zip(const.snapshots, evol.snapshots))  # the same levels, in order
    if common:
        sc, se = common[-1]
    else:
        sc, se = const.last_snapshot, evol.last_snapshot
    bc = band_ahead_of_tip(const, sc)
    be = band_ahead_of_tip(evol, se)
    study.numbers.update({"constant": bc, "evolving": be,
                          "constant_at_peak": band_ahead_of_tip(
                              const, const.peak_snapshot or const.last_snapshot),
                          "evolving_at_peak": band_ahead_of_tip(
                              evol, evol.peak_snapshot or evol.last_snapshot)})
    study.claim("Fig. 28", "with the evolving regularization the damage is confined to a finite "
                "bandwidth; the constant one spreads it (spurious damage growth)",
                f"at u_x ≈ {sc.displacement:.3g} / {se.displacement:.3g} mm: band width "
                f"(area/length of d > 0.5 d_max ahead of the left notch) "
                f"{bc['band_width_region_mm']:.3g} mm (constant) vs "
                f"{be['band_width_region_mm']:.3g} mm (evolving); profile widths "
                f"{bc['band_width_profile_mm']:.3g} vs {be['band_width_profile_mm']:.3g} mm; "
                f"area with d > 0.1: {bc['area_d_above_0.1_mm2']:.3g} vs "
                f"{be['area_d_above_0.1_mm2']:.3g} mm²",
                bool(be["band_width_region_mm"] < bc["band_width_region_mm"]),
                "" if (const.peak.passed and evol.peak.passed) else
                "compared before or at the maximum force: the difference grows with the damage")
    if plots and study.rank0:
        from ..field_plots import plot_field

        plot_curves([const, evol], study.figure("fig28_force_displacement.png",
                                                "shear force-displacement, constant vs evolving"),
                    xlabel="shear displacement u_x (mm)", ylabel="shear force F_x (N)")
        plot_field([sc, se], "damage", study.figure(
            "fig28_damage.png", "Fig. 28: damage (undeformed), (a) constant, (b) evolving c_d"),
                   titles=[f"(a) {const.label}\n{sc.label}", f"(b) {evol.label}\n{se.label}"],
                   deformed=False, clim=(0.0, max(float(sc.cell_data["damage"].max()),
                                                  float(se.cell_data["damage"].max())) or 1.0))
        d = const.specimen.dimensions
        plot_field([sc, se], "damage", study.figure("fig28_damage_zoom.png",
                                                    "damage near the left notch tip"),
                   titles=["(a) constant", "(b) evolving"], deformed=False,
                   window=(d.left_tip[0] - 1.0, d.left_tip[0] + 5.0, -3.0, 3.0),
                   show_edges=True)
    return study.write()
