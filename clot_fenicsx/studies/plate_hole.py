r"""Square plate with a central hole: mesh objectivity and the effect of c_d0/beta_d
(paper Sec. 4.1, Figs. 10-12).

Quarter plate (``meshes.plate_hole``: 20 x 20 mm plate, hole radius 2.5 mm, both assumed),
plane strain, thickness 6.5 mm; symmetry u_x = 0 on ``symmetry_x`` and u_y = 0 on
``symmetry_y`` (the ligament), ``top`` moved in y at 1.2 mm/s (u_x free), all faces
impermeable (the paper states no drainage condition: the Abaqus default, zero flux); middle
fibrin content with b^S = 2.5 (Fig. 9 caption). The force is the y reaction of the quarter's
top edge (N, times the thickness).

* mesh ladder at c_d0/beta_d = 0.02 mm^2: smallest elements 0.2, 0.1, 0.05 mm (Fig. 9c-e);
* c_d0/beta_d = 0.0025, 0.02, 0.16 mm^2 on the moderate mesh (Fig. 11b, 12).

``--quick``: the paper's nonlocal length l = sqrt(0.02) = 0.14 mm cannot be resolved by a
CI-sized mesh (h <= l/2 would need h_min = 0.07 mm). The quick ladder therefore uses
h_min = 0.3, 0.2, 0.15 mm with c_d0/beta_d = 0.36 mm^2 (l = 0.6 mm = 2 h_min of the coarsest),
and the c_d0/beta_d study 0.09, 0.36, 1.44 mm^2 (l = 0.3, 0.6, 1.2 mm) on the h_min = 0.15 mm
mesh, so that every quick run has h_min <= l/2; the ratios are a factor 2 in l per step
(the paper's: 2.8).
"""

from __future__ import annotations

import math

import numpy as np

from ..crack import PAPER_DIFFUSIVITY
from ..postprocess import band_profile, band_region
from .common import Case, CaseSetup, Study, length_scale, model_parameters, plot_curves

RATE = 1.2  # mm/s, top edge (Sec. 4.1)
B_S = 2.5  # Fig. 9 caption

FULL = {
    "ladder": (("coarse", 0.2), ("moderate", 0.1), ("fine", 0.05)),
    "cd": 0.02,
    "cd_study": (0.0025, 0.02, 0.16),
    "cd_mesh": "moderate",
    "u_end": 3.0, "du": 0.05, "du_max": 0.1, "stop_drop": None, "every": 10,
    "max_cutbacks": 12, "petsc": None, "damage_increment": 0.1,
    "mesh": {},
}
QUICK = {
    "ladder": (("h0.3", 0.3), ("h0.2", 0.2), ("h0.15", 0.15)),
    "cd": 0.36,
    "cd_study": (0.09, 0.36, 1.44),
    "cd_mesh": "h0.15",
    "u_end": 3.0, "du": 0.15, "du_max": 0.3, "stop_drop": None, "every": 5,
    "max_cutbacks": 12, "petsc": {"snes_max_it": 8}, "damage_increment": 0.1,
    # the quick resolution's coarse far field (h_max 1.5, h_hole 0.4) with the band refined
    "mesh": {"resolution": "quick", "refine_height": 2.5},
}


def settings(quick: bool) -> dict:
    return dict(QUICK if quick else FULL)


def _specimen(resolution_or_h, cfg):
    import meshes

    def build(comm):
        kw = dict(cfg["mesh"])
        res = kw.pop("resolution", None)
        if isinstance(resolution_or_h, str):
            return meshes.build("plate_hole", comm, resolution=resolution_or_h, **kw)
        return meshes.build("plate_hole", comm, resolution=res, h_min=resolution_or_h, **kw)
    return build


def _setup(specimen, model):
    from ..boundary import Displacement, Symmetry

    d = specimen.dimensions
    tol = 1e-6 * d.quarter_width

    def hole_edge(p):  # crack origin: the hole (centre at the origin of the quarter)
        return np.hypot(p[:, 0], p[:, 1]) <= d.radius + tol

    def outer_edge(p):  # the free edge the ligament crack runs to
        return p[:, 0] >= d.quarter_width - tol

    def near_hole(p):  # initiation site: within 1 mm of the hole edge
        return np.hypot(p[:, 0], p[:, 1]) <= d.radius + 1.0

    return CaseSetup(
        conditions=[Symmetry("symmetry_x", 0), Symmetry("symmetry_y", 1),
                    Displacement("top", 1, rate=RATE)],
        window=(0.0, d.quarter_width, 0.0, d.quarter_height),
        separation=(hole_edge, outer_edge),
        # crack measures: the ligament crack starts at the hole edge on y = 0, the symmetry
        # line of the quarter (the wake profile sees half the band)
        origin=(d.radius, 0.0), sites={"hole": near_hole}, diffusivity=PAPER_DIFFUSIVITY,
        mirror=True,
    )


def _case(name, label, mesh_key, h, cd, cfg):
    from ..parameters import preset

    params = preset("middle").replace(b_S=B_S, cd0_over_beta=cd)
    params = model_parameters(params, cfg.get("softening_control", True), RATE)
    spec = _specimen(mesh_key if not cfg["mesh"] else h, cfg)
    return Case(name=name, label=label, specimen=spec, params=params, setup=_setup,
                rate=RATE, u_end=cfg["u_end"], du=cfg["du"], du_max=cfg["du_max"],
                stop_drop=cfg["stop_drop"], stop_at_separation=True, snapshots=(),
                every=cfg["every"], max_cutbacks=cfg["max_cutbacks"], petsc_options=cfg["petsc"],
                damage_increment=cfg["damage_increment"],
                meta={"cd0_over_beta_mm2": cd, "l_mm": length_scale(cd),
                      "h_min_over_l": h / length_scale(cd)})


def ladder_case(key: str, quick: bool = True):
    """The mesh-ladder case ``mesh_<key>`` of the demo (``key``: "h0.3", "h0.2", "h0.15"
    quick; "coarse", "moderate", "fine" at the paper's resolution), at the ladder's
    c_d0/beta_d, with the demo's softening control; used by the damage-regime bench."""
    cfg = settings(quick)
    ladder = dict(cfg["ladder"])
    if key not in ladder:
        raise ValueError(f"plate-hole mesh {key!r} is not one of the "
                         f"{'quick' if quick else 'paper'} ladder's: {sorted(ladder)}")
    h = ladder[key]
    return _case(f"mesh_{key}", f"h_min = {h:g} mm", key, h, cfg["cd"], cfg)


def measure_band(result, threshold: float = 0.5) -> dict:
    """Full damage-band width across the ligament (mirror of the quarter about y = 0) at the
    peak (or last) snapshot: from the region d > threshold d_max (2 area / length along x)
    and along the vertical line through the region's centroid (2 x width of the half
    profile)."""
    s = result.peak_snapshot if result.peak_snapshot is not None else result.last_snapshot
    if s is None:
        return {}
    d = result.specimen.dimensions
    reg = band_region(s, "damage", threshold,
                      window=(0.0, d.quarter_width, 0.0, d.quarter_height))
    out = {"snapshot": s.label, "d_max": reg.maximum,
           "band_width_region_mm": 2.0 * reg.width, "band_area_quarter_mm2": reg.area,
           "band_length_mm": reg.length, "band_centroid_mm": reg.centroid}
    if reg.num_cells:
        x = reg.centroid[0]
        prof = band_profile(s, "damage", (x, 0.0), (x, d.refine_height), threshold,
                            reference="global")
        out["band_width_profile_mm"] = 2.0 * prof.width
        out["profile_x_mm"] = x
    return out


def run(quick: bool = False, out="results/plate-hole", comm=None, plots: bool = True,
        softening_control: bool = True) -> dict:
    """Run the plate-with-hole demo; returns the summary dict (every rank)."""
    cfg = settings(quick)
    cfg["softening_control"] = softening_control
    study = Study("plate-hole", "Plate with a central hole: mesh objectivity and c_d0/beta_d",
                  out, quick, comm, figures_paper="Figs. 10-12 (Sec. 4.1)",
                  softening_control=softening_control)
    study.section("Model and set-up", __doc__.split("\n\n", 1)[1])
    ladder, cd_results = _run_cases(study, cfg)
    bands = {r.name: measure_band(r) for r in ladder + cd_results}
    _mesh_claims(study, cfg, ladder, cd_results, bands)
    ls = np.array([length_scale(c) for c in cfg["cd_study"]])
    wc = _cd_claims(study, cfg, cd_results, bands, ls)
    _separation_claims(study, ladder, cd_results, ls)
    if plots and study.rank0:
        _figures(study, cfg, ladder, cd_results, bands, ls, wc)
    return study.write()


def _run_cases(study, cfg):
    """Run the mesh ladder and the c_d0/β_d series (reusing the ladder's case at the series'
    mesh and c_d0/β_d); returns (ladder results, series results in cfg["cd_study"] order)."""
    ladder = []
    for key, h in cfg["ladder"]:
        ladder.append(study.run(_case(f"mesh_{key}", f"h_min = {h:g} mm", key, h, cfg["cd"], cfg)))
    by_cd = {}
    h_cd = dict(cfg["ladder"])[cfg["cd_mesh"]]
    for cd in cfg["cd_study"]:
        if math.isclose(cd, cfg["cd"]):
            by_cd[cd] = ladder[[k for k, _ in cfg["ladder"]].index(cfg["cd_mesh"])]
            continue
        by_cd[cd] = study.run(_case(f"cd_{cd:g}", f"c_d0/β_d = {cd:g} mm²", cfg["cd_mesh"], h_cd,
                                    cd, cfg))
    return ladder, [by_cd[cd] for cd in cfg["cd_study"]]


def _mesh_claims(study, cfg, ladder, cd_results, bands):
    """The numbers of both series, and the claims on the mesh ladder (Figs. 10, 11a)."""
    peaks = [r.peak.force for r in ladder]
    spread = (max(peaks) - min(peaks)) / np.mean(peaks)
    study.numbers.update({
        "ladder_peak_forces_N": peaks,
        "ladder_critical_displacements_mm": [r.peak.displacement for r in ladder],
        "ladder_peak_spread": spread,
        "ladder_band_widths_mm": [bands[r.name].get("band_width_region_mm") for r in ladder],
        "cd_values_mm2": list(cfg["cd_study"]),
        "cd_peak_forces_N": [r.peak.force for r in cd_results],
        "cd_critical_displacements_mm": [r.peak.displacement for r in cd_results],
        "cd_band_widths_mm": [bands[r.name].get("band_width_region_mm") for r in cd_results],
        "cd_band_widths_profile_mm": [bands[r.name].get("band_width_profile_mm")
                                      for r in cd_results],
        "bands": bands,
    })
    all_passed = all(r.peak.passed for r in ladder)
    note = "" if all_passed else "the maximum is the last converged point for some meshes"
    study.claim("Fig. 11a", "the difference of the reaction force between the three mesh "
                "densities is insignificant",
                f"peak forces {', '.join(f'{f:.4g}' for f in peaks)} N: spread "
                f"{100 * spread:.1f} % of the mean", spread < 0.05, note)
    wl = [bands[r.name].get("band_width_region_mm", math.nan) for r in ladder]
    wspread = ((np.nanmax(wl) - np.nanmin(wl)) / np.nanmean(wl) if np.isfinite(wl).any()
               else math.nan)
    study.claim("Fig. 10", "damage at nearly the same region with a nearly constant bandwidth, "
                "independent of the mesh density",
                "band widths (2 x area/length of d > 0.5 d_max) "
                + ", ".join(f"{w:.3g}" for w in wl) + f" mm (spread {100 * wspread:.0f} %); "
                "centroids " + ", ".join(
                    f"({bands[r.name]['band_centroid_mm'][0]:.2f}, "
                    f"{bands[r.name]['band_centroid_mm'][1]:.2f})" for r in ladder
                    if "band_centroid_mm" in bands[r.name]) + " mm; measured at d_max = "
                + ", ".join(f"{bands[r.name].get('d_max', 0):.2g}" for r in ladder),
                bool(wspread < 0.25) if math.isfinite(wspread) else None,
                "criterion used here: spread < 25 %")


def _cd_claims(study, cfg, cd_results, bands, ls):
    """The claims on the c_d0/β_d series (Figs. 11b, 12); returns its band widths (mm)."""
    wc = [bands[r.name].get("band_width_region_mm", math.nan) for r in cd_results]
    study.claim("Fig. 12", "the damage zone bandwidth broadens with the increase of c_d/β_d",
                "band widths " + ", ".join(f"{w:.3g}" for w in wc) + " mm for c_d0/β_d = "
                + ", ".join(f"{c:g}" for c in cfg["cd_study"]) + " mm² (at d_max = "
                + ", ".join(f"{bands[r.name].get('d_max', 0):.2g}" for r in cd_results) + ")",
                bool(np.all(np.diff(wc) > 0)) if np.isfinite(wc).all() else None)
    if np.isfinite(wc).all() and min(wc) > 0:
        slope, err = log_log_slope(ls, wc)
        study.numbers["band_width_exponent_vs_l"] = slope
        study.numbers["band_width_exponent_vs_l_std_error"] = err
        study.claim("Fig. 12", "proportional relationship between the damage bandwidth and the "
                    "regularization parameter",
                    f"at the force maximum, log-log slope of width vs l = sqrt(c_d0/β_d): "
                    f"{slope:.2f} ± {err:.2f} "
                    "(1 = proportional to l, 2 = proportional to c_d0/β_d)",
                    bool(0.5 < slope < 2.5), "criterion: slope between 0.5 and 2.5")
    fc = [r.peak.force for r in cd_results]
    uc = [r.peak.displacement for r in cd_results]
    passed = all(r.peak.passed for r in cd_results)
    study.claim("Fig. 11b", "the maximum force increases with increasing sqrt(c_d/β_d)",
                "peak forces " + ", ".join(f"{f:.4g}" for f in fc) + " N",
                bool(np.all(np.diff(fc) > 0)),
                "" if passed else "not every run passed its maximum")
    study.claim("Fig. 11b", "the critical displacement increases with increasing sqrt(c_d/β_d)",
                "u_c " + ", ".join(f"{u:.3g}" for u in uc) + " mm",
                bool(np.all(np.diff(uc) > 0)),
                "" if passed else "not every run passed its maximum")
    return wc


def _separation_claims(study, ladder, cd_results, ls):
    """Fracture to separation (docs/fracture.md): where the crack starts, whether the plate
    separates, the band in the crack's wake."""
    everyone = ladder + [r for r in cd_results if r not in ladder]
    sep = {r.name: r.summary() for r in everyone}
    study.numbers.update({
        "separated": {k: v.get("separated") for k, v in sep.items()},
        "separation_displacements_mm": {k: v["last_displacement_mm"] for k, v in sep.items()},
        "initiation_sites": {k: v.get("initiation_site") for k, v in sep.items()},
        "crack_speeds_mm_s": {k: v.get("crack_speed_mm_s") for k, v in sep.items()},
        "dissipated_energies_mJ": {k: v.get("dissipated_energy_mJ") for k, v in sep.items()},
        "cd_wake_band_widths_mm": [sep[r.name].get("wake_band_width_mm") for r in cd_results],
    })
    study.claim("Sec. 4.1", "the crack runs from the hole edge through the ligament",
                ", ".join(f"{r.name}: {sep[r.name].get('initiation_site')}, "
                          f"{'separated' if sep[r.name].get('separated') else 'not separated'} "
                          f"at u = {sep[r.name]['last_displacement_mm']:.3f} mm" for r in everyone),
                all(sep[r.name].get("separated") and sep[r.name].get("initiation_site") == "hole"
                    for r in everyone),
                "separated: force < 5 % of the peak and a d >= 0.95 d_cri band from the hole "
                "to the outer edge")
    wl = [sep[r.name].get("wake_band_width_mm") for r in ladder]
    study.numbers["ladder_wake_band_widths_mm"] = wl
    if all(w is not None and w > 0 for w in wl):
        spread = (max(wl) - min(wl)) / float(np.mean(wl))
        study.claim("Fig. 10", "behind the crack the damage band has nearly the same width on "
                    "the three meshes",
                    "wake band widths " + ", ".join(f"{w:.3g}" for w in wl) + " mm on h_min = "
                    + ", ".join(r.name.removeprefix("mesh_") for r in ladder)
                    + f" (spread {100 * spread:.0f} %)", bool(spread < 0.25),
                    "measured across the crack halfway along it in the last state; "
                    "criterion: spread < 25 %")
    ww = [sep[r.name].get("wake_band_width_mm") for r in cd_results]
    if all(w is not None and w > 0 for w in ww):
        slope_w, err_w = log_log_slope(ls, ww)
        study.numbers["wake_band_width_exponent_vs_l"] = slope_w
        study.numbers["wake_band_width_exponent_vs_l_std_error"] = err_w
        study.claim("Fig. 12", "the damage band behind the crack tip broadens with c_d/β_d",
                    "wake band widths " + ", ".join(f"{w:.3g}" for w in ww) + " mm, log-log "
                    f"slope vs l {slope_w:.2f} ± {err_w:.2f}", bool(np.all(np.diff(ww) > 0)),
                    "measured across the crack halfway along it in the last state; ± the "
                    "slope's standard error from the scatter about the fitted line")
        study.claim("Fig. 12", "behind the crack tip the bandwidth is proportional to the "
                    "regularization length l = sqrt(c_d0/β_d)",
                    f"log-log slope of the wake band width vs l: {slope_w:.2f} ± {err_w:.2f}",
                    bool(abs(slope_w - 1.0) <= max(0.25, 2.0 * err_w)),
                    "criterion: slope within max(0.25, 2 standard errors) of 1")


def log_log_slope(x, y) -> tuple[float, float]:
    """Slope of the least-squares line through (ln x, ln y) and its standard error
    (sqrt(SSR / (n - 2) / Sxx); nan for two points)."""
    lx, ly = np.log(np.asarray(x, float)), np.log(np.asarray(y, float))
    slope, intercept = np.polyfit(lx, ly, 1)
    n = lx.size
    if n <= 2:
        return float(slope), math.nan
    ssr = float(np.sum((ly - (slope * lx + intercept)) ** 2))
    sxx = float(np.sum((lx - lx.mean()) ** 2))
    return float(slope), math.sqrt(ssr / (n - 2) / sxx)


def _figures(study, cfg, ladder, cd_results, bands, ls, wc):
    """Figs. 10-12 and the band widths against l (rank 0)."""
    from ..field_plots import plot_field

    plot_curves(ladder, study.figure("fig11a_mesh_force_displacement.png",
                                     "Fig. 11a: force-displacement, three meshes"),
                xlabel="top displacement u_y (mm)", ylabel="reaction force, quarter (N)",
                title=f"mesh ladder, c_d0/β_d = {cfg['cd']:g} mm²")
    plot_curves(cd_results, study.figure("fig11b_cd_force_displacement.png",
                                         "Fig. 11b: force-displacement, three c_d0/β_d"),
                xlabel="top displacement u_y (mm)", ylabel="reaction force, quarter (N)",
                title=f"moderate mesh ({cfg['cd_mesh']})",
                labels=[f"c_d0/β_d = {c:g} mm²" for c in cfg["cd_study"]])
    snaps = [r.peak_snapshot or r.last_snapshot for r in ladder]
    plot_field(snaps, "damage", study.figure("fig10_damage_meshes.png",
                                             "Fig. 10: damage at the maximum force"),
               titles=[f"{r.label}\n{s.label}" for r, s in zip(ladder, snaps)],
               clim=(0.0, max(float(s.cell_data['damage'].max()) for s in snaps) or 1.0),
               show_edges=True)
    d = ladder[0].specimen.dimensions
    zoom = (d.radius - 0.5, d.radius + 3.5, 0.0, 2.0)
    plot_field(snaps, "damage", study.figure("fig10_damage_meshes_zoom.png",
                                             "damage at the hole (undeformed, zoom)"),
               titles=[r.label for r in ladder], deformed=False, window=zoom,
               show_edges=True)
    snaps = [r.peak_snapshot or r.last_snapshot for r in cd_results]
    titles = [f"c_d0/β_d = {c:g} mm²\n{s.label}" for c, s in zip(cfg["cd_study"], snaps)]
    plot_field(snaps, "damage", study.figure("fig12_damage_cd.png",
                                             "Fig. 12: damage at the maximum force"),
               titles=titles,
               clim=(0.0, max(float(s.cell_data['damage'].max()) for s in snaps) or 1.0))
    plot_field(snaps, "damage", study.figure("fig12_damage_cd_zoom.png",
                                             "damage at the hole (undeformed, zoom)"),
               titles=titles, deformed=False, window=zoom)
    _plot_band_widths(study, cfg, ls, wc,
                      [bands[r.name].get("band_width_profile_mm", math.nan)
                       for r in cd_results])


def _plot_band_widths(study, cfg, ls, w_region, w_profile):
    from .common import _pyplot

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(5.0, 3.8), constrained_layout=True)
    ax.plot(ls, w_region, "o-", label="2 × area / length (d > 0.5 d_max)")
    ax.plot(ls, w_profile, "s--", label="profile across the band")
    ax.plot(ls, 2 * np.asarray(ls), ":", color="grey", label="2 l")
    ax.set_xlabel("l = sqrt(c_d0/β_d) (mm)")
    ax.set_ylabel("damage band width (mm)")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(study.figure("band_width_vs_l.png", "Band width against the nonlocal length"),
                dpi=150)
    plt.close(fig)
