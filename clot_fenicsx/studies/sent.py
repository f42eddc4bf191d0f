r"""Single-edge cracked specimen loaded by rigid pins: fibrin content (paper Sec. 4.2,
Figs. 14-18) and loading rate (Sec. 4.3, Figs. 19-22).

Specimen ``meshes.single_edge_crack`` (20 x 60 mm, a = 12 mm U-notch at mid height, two pin
holes of radius 4.5 mm at y = +-20 mm; all assumed, the figure is missing: meshes/README.md),
plane strain, thickness 6.5 mm. The specimen is held only by two rigid frictionless pins that
fill the holes (``clot_fenicsx.contact.RigidPin``, penalty contact): the fixture pin is fixed,
the load pin moves in +y at the loading rate. No Dirichlet condition; all faces impermeable
(no drainage condition is stated: the Abaqus default, zero flux). The force is the y force of
the load pin on the specimen (N, times 6.5 mm); the displacement is the load-pin travel u_y.

* ``sent-fibrin``: n^fib = 0.643, 0.35, 0.15 (presets high, middle, low) at 10 mm/min =
  1/6 mm/s; fields of the low-fibrin specimen at u_y = 3.33, 10, 15, 20, 24 mm (damage, pore
  pressure, fluid fraction, fluid velocity: Figs. 15-18; ``--quick``: 3.33, 10, 15, 20 mm).
  The low-fibrin specimen, whose crack Fig. 15 follows, is loaded to complete separation
  (damage-increment limit 0.1 per step, twelve cut-backs; docs/fracture.md), and at the
  paper's resolution the two others too; with ``--quick`` they stop 2 % after their maximum
  force (``stop_drop``). The statements measured are those of
  :mod:`clot_fenicsx.studies.sent_claims`.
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
from ..postprocess import refined_peak
from .common import (
    Case,
    CaseSetup,
    Study,
    crack_mesh,
    length_scale,
    model_parameters,
    plot_curves,
    to_separation,
)
from .sent_claims import fibrin_claims
from .sent_measures import crack_measures, pin_window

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
        "rates_u_end": 40.0, "rates_stop_drop": 0.02, "max_cutbacks": 6,
        # 8 Newton iterations before a cut-back, as --quick: after the crack has started
        # (high fibrin, u_y = 8.4-8.9 mm) every other step fails after the solver's default
        # 25 iterations and costs 37-46 s, three accepted steps (48 % of the time of steps
        # 26-37); docs/performance.md
        "petsc": {"snes_max_it": 8},
        # nearly broken points drain from f = 6 f_res (drain_onset, docs/parameters.md): at
        # this resolution the notch root meets the suction of the opening crack while its
        # points are degraded but not broken, and the Jacobian is singular there (the run
        # stalls at u_y = 8.94 mm without it); docs/fracture.md
        "drain_onset": 3.0}
QUICK = {"resolution": "quick", "mesh": {"h_min": 0.4, "h_max": 3.0, "h_hole": 1.0},
         "cd": 0.64, "u_end": 35.0, "du": 0.25, "growth": 1.5, "stagger_tol": 1e-5,
         "du_max": 1.5, "stop_drop": 0.02, "every": 4, "levels": (3.33, 10.0, 15.0, 20.0),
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
    """The demo's settings (``QUICK`` or ``FULL``), with the demo command's crack-path mesh
    size (``--crack-h-min``, :func:`~clot_fenicsx.studies.common.crack_mesh`) if given."""
    return crack_mesh(dict(QUICK if quick else FULL))


def _named(names, known, what: str, plural: str, demo: str, unit: str = "") -> list[str]:
    """``names`` (a list, or a comma-separated string) checked against ``known``: an unknown,
    missing or repeated name raises ``ValueError`` listing the known ones."""
    if isinstance(names, str):
        names = [n for n in names.replace(" ", "").split(",") if n]
    bad = [n for n in names if n not in known]
    if bad or not names:
        raise ValueError(f"unknown {what}(s) {', '.join(bad) or '(none given)'} for {demo}; "
                         f"known{unit}: {', '.join(known)}")
    if len(set(names)) != len(names):
        raise ValueError(f"{plural} given twice: {', '.join(names)}")
    return list(names)


def select_rates(names) -> list[tuple[float, str]]:
    """The entries of :data:`RATES` named by ``names`` ("1/3", "1/40", ... or a string
    "1/3,1/40"), fastest first (the order the rate claims assume); an unknown name raises
    ``ValueError`` listing the known ones."""
    known = {text: (rate, text) for rate, text in RATES}
    names = _named(names, known, "loading rate", "loading rates", "sent-rates", " (mm/s)")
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
        params = params.replace(residual_ratio=RESIDUAL_RATIO,
                                drain_onset=cfg.get("drain_onset", 1.0))
    return Case(name=name, label=label, specimen=_specimen(cfg), params=params,
                setup=_setup_for(rate, u_end), rate=rate, u_end=u_end, du=cfg["du"],
                du_max=cfg["du_max"], stop_drop=stop_drop, snapshots=levels,
                every=cfg["every"], max_cutbacks=cfg["max_cutbacks"], growth=cfg["growth"],
                petsc_options=cfg["petsc"], problem_options={"stagger_tol": cfg["stagger_tol"]},
                meta={"n_fib": params.n_fib, "rate_mm_per_s": rate,
                      "cd0_over_beta_mm2": params.cd0_over_beta,
                      "l_mm": length_scale(params.cd0_over_beta)})


# --------------------------------------------------------------------------- fibrin

def select_fibrin(names) -> list[str]:
    """The fibrin contents of :data:`FIBRIN` named by ``names`` ("high", "middle", "low" or a
    string "high,low"), in the demo's order; an unknown or repeated name raises
    ``ValueError`` listing the known ones."""
    known = [name for name, _ in FIBRIN]
    names = _named(names, known, "fibrin content", "fibrin contents", "sent-fibrin")
    return [n for n in known if n in names]


def fibrin_case(name: str, cfg: dict) -> Case:
    """The case of fibrin content ``name`` (a name of :data:`FIBRIN`) under the settings
    ``cfg`` (:func:`settings`, with ``softening_control``), as :func:`run_fibrin` runs it."""
    n_fib = dict(FIBRIN)[name]
    levels = cfg["levels"] if name == "low" else ()
    case = _case(f"fibrin_{name}", f"n_fib = {n_fib:g} ({name})", name, RATE_10_MM_PER_MIN,
                 cfg, cfg["u_end"], cfg["stop_drop"], levels)
    return to_separation(case) if name in cfg["separated"] else case


def run_fibrin(quick: bool = False, out="results/sent-fibrin", comm=None,
               plots: bool = True, softening_control: bool = True, fibrin=None,
               combine=None) -> dict:
    """Three fibrin contents at 10 mm/min (Figs. 14-18); returns the summary (every rank).

    ``fibrin``: run only these cases (see :func:`select_fibrin`; e.g. one job per case); the
    statements comparing the contents need all three. ``combine``: output folders of such
    runs; every case is read back from the one folder that finished it (its record's
    fingerprint must be the case's as built here) instead of being run."""
    cfg = settings(quick)
    cfg["softening_control"] = softening_control
    if combine and fibrin is not None:
        raise ValueError("give either fibrin (to run) or combine (finished runs), not both")
    names = select_fibrin(fibrin) if fibrin is not None else [n for n, _ in FIBRIN]
    study = Study("sent-fibrin", "Single-edge cracked specimens with three fibrin contents",
                  out, quick, comm, figures_paper="Figs. 14-18 (Sec. 4.2)",
                  softening_control=softening_control)
    study.section("Model and set-up", __doc__.split("\n\n", 1)[1])
    results = {}
    for name in names:
        case = fibrin_case(name, cfg)
        results[name] = study.take_finished(case, combine) if combine else study.run(case)
    order = [results[n] for n in names]  # high, middle, low (those run)
    study.numbers.update({
        "cases_run": names,
        "n_fib": [n for name, n in FIBRIN if name in names],
        "peak_force_N": [r.peak.force for r in order],
        "critical_displacement_mm": [r.peak.displacement for r in order],
        "peak_passed": [r.peak.passed for r in order],
        "crack": {r.name: crack_measures(r) for r in order},
    })
    if len(names) < len(FIBRIN):
        study.section("Cases run", f"Only {', '.join(names)} (``--fibrin``): the statements "
                      "that compare the three contents need all of them; analyse separate "
                      "jobs together with ``--combine``.")
    fibrin_claims(study, cfg, results)
    if plots and study.rank0:
        _fibrin_figures(study, order, results.get("low"))
    return study.write()


def _fibrin_figures(study, order, low):
    from ..field_plots import plot_field, plot_vectors

    plot_curves(order, study.figure("fig14_force_displacement.png",
                                    "Fig. 14: force-displacement, three fibrin contents"),
                xlabel="load-pin displacement u_y (mm)", ylabel="force (N, 6.5 mm thick)",
                title="single-edge cracked specimen, 10 mm/min")
    if low is None:  # the fields of Figs. 15-18 are those of the low-fibrin case
        return
    snaps = list(low.snapshots) + [low.peak_snapshot, low.last_snapshot]
    snaps = [s for s in snaps if s is not None]
    titles = [s.label for s in snaps]
    for name, fig, what in (("damage", "fig15", "damage"), ("p", "fig16", "pore pressure"),
                            ("fluid_fraction", "fig18", "fluid volume fraction")):
        plot_field(snaps, name, study.figure(f"{fig}_{name}_low.png",
                                             f"{fig.replace('fig', 'Fig. ')}: {what}, low fibrin"),
                   titles=titles, deformed=True)
        w = pin_window(snaps[-1], low)
        plot_field(snaps, name, study.figure(f"{fig}_{name}_low_tip.png",
                                             f"{what} near the notch tip (undeformed)"),
                   titles=titles, deformed=False,
                   window=(w[0], w[1], -6.0, 6.0))
    s = snaps[-1]
    plot_field(s, "darcy_velocity", study.figure("fig17a_velocity_low.png",
                                                 f"Fig. 17a: fluid velocity, {s.label}"))
    plot_vectors(s, study.figure("fig17b_velocity_tip_low.png",
                                 f"Fig. 17b: fluid velocity at the notch tip, {s.label}"),
                 window=pin_window(s, low, 3.0), title=s.label)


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
    # the maximum resolved finer than the load increment: the parabola through the discrete
    # maximum and its neighbours (the claims use it; the discrete values are kept beside)
    fitted = np.array([refined_peak(r.curve["u"], r.curve["F"]) for r in results])
    uc, fmax = fitted[:, 0], fitted[:, 1]
    study.numbers.update({
        "rates_mm_per_s": rr.tolist(), "peak_force_N": fmax.tolist(),
        "critical_displacement_mm": uc.tolist(),
        "peak_force_step_N": [r.peak.force for r in results],
        "critical_displacement_step_mm": [r.peak.displacement for r in results],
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
                "u_c " + ", ".join(f"{u:.4g}" for u in uc) + f" mm for rates {names} mm/s "
                "(parabola through the largest force and its neighbours); "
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
