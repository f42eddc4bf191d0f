"""The ``--quick`` paper demos (``clot_fenicsx.studies``) and the paper's qualitative findings
on them.

Each quick demo runs once per session (module fixtures), serially: under ``mpirun -n 2`` the
whole set would double the CI time, so these tests are ``skip_in_parallel`` (every demo is
also run with ``mpirun -n 2 .venv/bin/clot-fenicsx demo NAME --quick``, see README "Demos").
``CLOT_FENICSX_QUICK_DEMOS`` selects the demos whose tests run (default all); CI gives each
of its two lanes half of them.
Asserted, as in the paper:

* plate with a hole (Figs. 10-12): the peak forces of the three meshes lie within 5 % of each
  other; the damage-band width and the peak force grow with c_d0/beta_d;
* single-edge cracked specimens (Fig. 14): higher fibrin content, higher peak force and larger
  critical displacement;
* constant vs evolving regularization (Fig. 28): the evolving parameter gives the narrower
  damage band;
* every demo writes its curves, fields, figures, summary.json and report.md; the mixed-mode
  and rate demos run to a force maximum for every case (sent-rates only with
  ``CLOT_FENICSX_ALL_DEMOS=1``: its three quick rates take ~1.5 CPU minutes).

The quick meshes resolve the nonlocal length (h_min <= l/2) with enlarged c_d0/beta_d (see the
study modules): the findings are those of the model, not of the paper's exact numbers.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np
import pytest

from clot_fenicsx.studies import DEMOS, run_demo

#: a test that runs (or uses) a whole quick demo: serial only
demo = pytest.mark.skip_in_parallel


#: the quick demos whose tests run here: ``CLOT_FENICSX_QUICK_DEMOS`` (comma-separated demo
#: names), unset or empty = all. CI (``.ci/run``) splits them between its two lanes, so that
#: each demo runs once per CI run and neither lane carries all of them.
QUICK_DEMOS_VARIABLE = "CLOT_FENICSX_QUICK_DEMOS"


def selected_demos(value: str | None) -> set[str]:
    """The demo names a ``CLOT_FENICSX_QUICK_DEMOS`` value selects (all for None or empty)."""
    if not value or not value.strip():
        return set(DEMOS)
    names = {v.strip() for v in value.split(",") if v.strip()}
    unknown = sorted(names - set(DEMOS))
    if unknown:
        raise ValueError(f"{QUICK_DEMOS_VARIABLE}={value!r}: unknown demo(s) {unknown}; "
                         f"allowed: comma-separated names of {sorted(DEMOS)}, or unset for all")
    return names


def _run(name, tmp_path_factory, plots=True):
    if name not in selected_demos(os.environ.get(QUICK_DEMOS_VARIABLE)):
        pytest.skip(f"quick demo {name!r} not in {QUICK_DEMOS_VARIABLE}="
                    f"{os.environ[QUICK_DEMOS_VARIABLE]!r} (CI runs it in its other lane)")
    out = tmp_path_factory.mktemp(name.replace("-", "_"))
    summary = run_demo(name, quick=True, out=out, plots=plots)
    return summary, out


@pytest.fixture(scope="module")
def plate(tmp_path_factory):
    return _run("plate-hole", tmp_path_factory)


@pytest.fixture(scope="module")
def fibrin(tmp_path_factory):
    return _run("sent-fibrin", tmp_path_factory)


@pytest.fixture(scope="module")
def regularization(tmp_path_factory):
    return _run("regularization", tmp_path_factory)


def _check_outputs(summary, out, figures=True):
    assert (out / "summary.json").is_file() and (out / "report.md").is_file()
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["demo"] == summary["demo"] and on_disk["quick"] is True
    report = (out / "report.md").read_text()
    assert "## Paper vs this run" in report
    for name, case in summary["cases"].items():
        assert (out / "curves" / f"{name}.csv").is_file()
        assert (out / "cases" / name / "history.csv").is_file()
        assert (out / "cases" / name / "fields.xdmf").is_file()
        assert case["steps"] > 0 and case["cells"] > 0 and case["wall_time_s"] > 0
        assert "parameters" in case and "h_min_mm" in case
    if figures:
        pngs = sorted((out / "figures").glob("*.png"))
        assert pngs, "no figures written"
        for png in pngs:
            assert png.stat().st_size > 5000, png
            assert f"figures/{png.name}" in report
    assert summary["claims"], "no paper statements compared"


# --------------------------------------------------------------------------- plate

@demo
def test_plate_outputs(plate):
    _check_outputs(*plate)


@demo
def test_plate_mesh_objectivity(plate):
    """Fig. 11a: the three meshes give the same peak force (within 5 %)."""
    res = plate[0]["results"]
    f = np.array(res["ladder_peak_forces_N"])
    print("plate peak forces per mesh (N):", f, "spread", res["ladder_peak_spread"])
    assert np.all(f > 0)
    assert (f.max() - f.min()) / f.mean() < 0.05


@demo
def test_plate_band_width_and_peak_grow_with_cd(plate):
    """Figs. 11b, 12: the band broadens and the peak force grows with c_d0/beta_d."""
    res = plate[0]["results"]
    w = res["cd_band_widths_mm"]
    f = res["cd_peak_forces_N"]
    print("c_d0/beta_d", res["cd_values_mm2"], "band widths", w, "peak forces", f)
    assert all(v is not None and v > 0 for v in w)
    assert w[0] < w[1] < w[2]
    assert f[0] < f[1] < f[2]


@demo
def test_plate_cracks_run_to_separation(plate):
    """The crack starts at the hole and separates the plate (force < 5 % of the peak and a
    broken band to the outer edge) in every case, the mesh ladder at the same load-point
    displacement within 2 % (measured 1.379-1.380 mm with dolfinx 0.5), and a wider band
    (larger c_d0/beta_d) separates later (measured 1.220 / 1.379 / 1.624 mm for 0.09 / 0.36 /
    1.44 mm^2; with tau_d = 0.1 s before 2026-12-25: 1.877-1.893 mm and 1.810 / 1.893 /
    2.033 mm). Before the cap of the nonlocal source was raised to twice the breaking excess
    (docs/fracture.md, "The cap of the nonlocal source") 0.09 and 1.44 mm^2 stalled."""
    res = plate[0]["results"]
    print("separated", res["separated"], "at", res["separation_displacements_mm"])
    for name in ["mesh_h0.3", "mesh_h0.2", "mesh_h0.15", "cd_0.09", "cd_1.44"]:
        assert res["separated"][name] is True, name
        assert res["initiation_sites"][name] == "hole", name
        assert res["dissipated_energies_mJ"][name] > 0, name
    sep = res["separation_displacements_mm"]
    u = np.array([sep[k] for k in ["mesh_h0.3", "mesh_h0.2", "mesh_h0.15"]])
    assert (u.max() - u.min()) / u.mean() < 0.02
    assert sep["cd_0.09"] < sep["mesh_h0.15"] < sep["cd_1.44"]


@demo
def test_plate_meshes_resolve_the_length_scale(plate):
    """Every quick case has h_min <= l / 2 (else the results would be mesh artefacts)."""
    for name, case in plate[0]["cases"].items():
        assert case["h_min_mm"] <= 0.5 * case["l_mm"] + 1e-12, (name, case["h_min_mm"])


# --------------------------------------------------------------------------- single edge

@demo
def test_sent_fibrin_outputs(fibrin):
    _check_outputs(*fibrin)


@demo
def test_sent_fibrin_strength_grows_with_fibrin(fibrin):
    """Fig. 14: more fibrin, larger peak force and critical displacement."""
    res = fibrin[0]["results"]
    f, u = res["peak_force_N"], res["critical_displacement_mm"]  # n_fib 0.643, 0.35, 0.15
    print("F_max", f, "u_c", u, "passed", res["peak_passed"])
    assert f[0] > f[1] > f[2]
    assert u[0] > u[1] > u[2]


@demo
def test_sent_low_fibrin_separates_from_the_notch(fibrin):
    """Figs. 15c-e: the low-fibrin specimen (default grips of meshes/README.md: a = 12 mm,
    R_pin = 4.5 mm) is loaded to complete separation: the crack starts at the notch tip
    (12, 0), crosses the 8 mm ligament to the free edge and the force falls below 5 % of its
    maximum, while the pin-bearing zones stay below 25 % of the notch's damage
    (docs/fracture.md, "Drainage of broken points"). Measured with dolfinx 0.5: separated at
    u_y = 18.77 mm, peak 0.1018 N at 18.58 mm, crack 8.05 mm, d_grips 0.101 against d_notch
    0.800 (with tau_d = 0.1 s before 2026-12-25: 20.26 mm, 0.1029 N at 18.97 mm)."""
    summary = fibrin[0]
    case = summary["cases"]["fibrin_low"]
    crack = summary["results"]["low_crack"]
    where = summary["results"]["low_damage_location_end"]
    print(crack, where)
    assert case["status"] == "separated", case["failure"]
    assert crack["separated"] and case["crack_band_connected"]
    assert crack["force_end_over_max"] < 0.05
    assert 0.095 < case["peak_force_N"] < 0.11  # measured 0.1018 N
    assert crack["initiation_site"] == "notch"
    x, y = crack["initiation_point"]
    assert math.hypot(x - 12.0, y) < 0.5
    assert crack["initiation_displacement"] <= case["critical_displacement_mm"]
    assert 7.5 < crack["crack_length_mm"] < 8.5  # the 8 mm ligament
    d_cri = case["parameters"]["d_cri"]
    assert where["d_notch"] > 0.99 * d_cri
    assert where["d_grips"] < 0.25 * where["d_notch"]
    claim = [c for c in summary["claims"] if c["figure"] == "Figs. 15c-e"
             and c["paper"].startswith("the crack propagates from the notch tip")]
    assert len(claim) == 1 and claim[0]["holds"] is True


# --------------------------------------------------------------------------- regularization

@demo
def test_regularization_outputs(regularization):
    _check_outputs(*regularization)


@demo
def test_evolving_regularization_narrows_the_band(regularization):
    """Fig. 28: the evolving c_d confines the damage to a narrower band."""
    res = regularization[0]["results"]
    wc = res["constant"]["band_width_region_mm"]
    we = res["evolving"]["band_width_region_mm"]
    print("band width constant", wc, "evolving", we, "at", res["constant"]["snapshot"])
    assert math.isfinite(wc) and math.isfinite(we) and we > 0
    assert we < wc


# --------------------------------------------------------------------------- the others

#: sent-rates --quick (three rates, ~1.5 CPU minutes, no qualitative assertion of its own) runs
#: only with CLOT_FENICSX_ALL_DEMOS=1, to keep the default suite's demos at ~6 CPU minutes
ALL_DEMOS = os.environ.get("CLOT_FENICSX_ALL_DEMOS", "") not in ("", "0")


@demo
@pytest.mark.parametrize("name", [
    "mixed-mode",
    pytest.param("sent-rates", marks=pytest.mark.skipif(
        not ALL_DEMOS, reason="slow (~2.5 CPU min): set CLOT_FENICSX_ALL_DEMOS=1")),
])
def test_demo_runs_to_a_maximum(name, tmp_path_factory):
    summary, out = _run(name, tmp_path_factory, plots=False)
    _check_outputs(summary, out, figures=False)
    for case in summary["cases"].values():
        assert case["peak_force_N"] != 0.0 and case["critical_displacement_mm"] > 0.0


def test_demo_command_lists_every_demo(capsys):
    from clot_fenicsx.cli import main

    with pytest.raises(SystemExit):
        main(["demo", "--help"])
    text = capsys.readouterr().out
    for name in DEMOS:
        assert name in text


def test_rate_selection_names_and_orders_the_rates():
    from clot_fenicsx.studies.sent import RATES, select_rates

    assert select_rates("1/200, 1/3,1/40") == [RATES[0], RATES[3], RATES[5]]
    with pytest.raises(ValueError, match="unknown loading rate.*1/7.*known.*1/3, 1/6"):
        select_rates("1/3,1/7")
    with pytest.raises(ValueError, match="twice"):
        select_rates(["1/3", "1/3"])


@pytest.mark.parametrize("argv, message", [
    (["demo", "sent-rates", "--rates", "1/5"], "unknown loading rate"),
    (["demo", "plate-hole", "--rates", "1/3"], "sent-rates only"),
    (["demo", "sent-rates", "--combine", "no/such/folder"], "no summary.json in no/such/folder"),
    (["demo", "plate-hole", "--combine", "x"], "sent-rates and sent-fibrin only"),
    (["demo", "sent-fibrin", "--fibrin", "hihg"], "unknown fibrin content(s) hihg for "
     "sent-fibrin; known: high, middle, low"),
    (["demo", "sent-rates", "--fibrin", "low"], "--fibrin applies to sent-fibrin only"),
    (["demo", "sent-fibrin", "--fibrin", "low,low"], "given twice"),
    (["demo", "sent-fibrin", "--fibrin", "low", "--combine", "x"], "without --rates / --fibrin"),
    (["demo", "sent-fibrin", "--combine", "no/such"], "finished sent-fibrin runs"),
    (["demo", "plate-hole", "--linear-solver", "lu"], "--linear-solver 'lu' is unknown"),
    (["demo", "plate-hole", "--resume", "--out", "no/such/folder"], "nothing to continue"),
    (["demo", "plate-hole", "--checkpoint-minutes", "-1"], "must be >= 0"),
    (["demo", "sent-rates", "--combine", "x", "--resume"], "--resume does not apply"),
])
def test_demo_command_rejects_bad_rates(argv, message, capsys):
    """Exit code 2 on every rank; the message on rank 0, the other ranks silent."""
    from mpi4py import MPI

    from clot_fenicsx.cli import main

    assert main(argv) == 2
    err = capsys.readouterr().err
    if MPI.COMM_WORLD.rank == 0:
        assert message in err
    else:
        assert err == ""


def test_claims_store_python_booleans(mpi_tmp_path):
    """A claim's verdict from numpy (``spread < 0.05``) is a Python bool, so the command's
    count of reproduced statements (``holds is True``) and summary.json agree."""
    from clot_fenicsx.studies.common import Study

    study = Study("t", "t", mpi_tmp_path / "study", quick=True)
    study.claim("Fig. 0", "x", "y", np.float64(0.01) < 0.05)
    study.claim("Fig. 0", "x", "y", np.array([1.0, 2.0]).sum() < 0)
    study.claim("Fig. 0", "x", "y", None)
    assert [c.holds for c in study.claims] == [True, False, None]
    assert study.claims[0].holds is True and study.claims[1].holds is False


def _finished_rate_run(folder, rates_and_peaks, quick=True):
    """A synthetic finished sent-rates folder: one case per (rate, text, u_c, F_max), curves
    rising linearly to F_max at u_c and then falling 3 %, a peak snapshot on two triangles."""
    from clot_fenicsx.cases import CaseResult, write_curve
    from clot_fenicsx.postprocess import FieldSnapshot, peak
    from clot_fenicsx.studies.common import Study

    study = Study("sent-rates", "synthetic", folder, quick=quick)
    for rate, text, uc, fmax in rates_and_peaks:
        u = np.linspace(0.5, uc, 8).tolist() + [uc + 0.25, uc + 0.5]
        f = [fmax * x / uc for x in u[:8]] + [0.985 * fmax, 0.97 * fmax]
        curve = {"t": np.array(u) / rate, "u": np.array(u), "F": np.array(f),
                 "d_max": np.linspace(0, 0.5, len(u))}
        name = f"rate_{text.replace('/', '_')}"
        snap = FieldSnapshot(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]),
                             np.array([[0, 1, 2], [1, 3, 2]]), {"p": np.zeros(4)},
                             {"damage": np.array([0.1, rate])}, uc / rate, uc, f"peak {text}")
        study.results.append(CaseResult(
            name=name, label=f"{text} mm/s", curve=curve, peak=peak(curve["u"], curve["F"]),
            status="stopped after the peak", failure=None, wall_time=10.0, cpu_time=9.0,
            steps=len(u), cells=2, dofs=10, h_min=0.4, h_max=3.0, params={"n_fib": 0.35},
            meta={"rate_mm_per_s": rate, "n_fib": 0.35}, peak_snapshot=snap,
            last_snapshot=snap))
        if study.rank0:
            write_curve(study.out / "curves" / f"{name}.csv", curve)
            snap.save(study.out / "snapshots" / f"{name}_peak.npz")
            snap.save(study.out / "snapshots" / f"{name}_last.npz")
    study.write()
    return folder


def test_combining_finished_rate_runs(mpi_tmp_path):
    """``run_rates(combine=...)``: the cases of two finished runs analysed as one study,
    ordered fastest first, with the two-stage claim evaluated over all of them."""
    from clot_fenicsx.studies import sent
    from clot_fenicsx.studies.common import load_results

    a = _finished_rate_run(mpi_tmp_path / "a", [(1 / 3, "1/3", 10.0, 0.19),
                                                (1 / 200, "1/200", 11.0, 0.17)])
    b = _finished_rate_run(mpi_tmp_path / "b", [(1 / 40, "1/40", 12.0, 0.18)])
    summary, results = load_results(a)
    assert [r.name for r in results] == ["rate_1_3", "rate_1_200"]
    assert results[0].peak.displacement == pytest.approx(10.0)
    assert results[1].peak_snapshot.cell_data["damage"][1] == pytest.approx(1 / 200)

    out = mpi_tmp_path / "combined"
    s = sent.run_rates(quick=True, out=out, combine=[a, b], plots=False)
    res = s["results"]
    assert res["rates_mm_per_s"] == pytest.approx([1 / 3, 1 / 40, 1 / 200])
    assert res["critical_displacement_step_mm"] == pytest.approx([10.0, 12.0, 11.0])
    assert res["peak_force_step_N"] == pytest.approx([0.19, 0.18, 0.17])
    # the maximum between the steps (parabola through the kink: within the steps around it)
    uc, fmax = np.array(res["critical_displacement_mm"]), np.array(res["peak_force_N"])
    for c, step in zip(uc, (10.0, 12.0, 11.0)):  # between the neighbours of the kink
        assert step - (step - 0.5) / 7 < c < step + 0.25
    assert np.all(fmax >= [0.19, 0.18, 0.17]) and np.all(fmax < [0.195, 0.185, 0.175])
    def holds(start):
        (c,) = [c for c in s["claims"] if c["paper"].startswith(start)]
        return c["holds"]

    assert holds("two stages: the critical displacement") is True
    assert holds("the maximum force follows") is False
    src = s["combined_from"]
    assert [x["cases"] for x in src] == [["rate_1_3", "rate_1_200"], ["rate_1_40"]]
    assert s["wall_time_s"] >= sum(x["wall_time_s"] for x in src)
    assert (out / "curves" / "rate_1_40.csv").is_file() and (out / "report.md").is_file()
    with pytest.raises(ValueError, match="already in the study"):
        sent.run_rates(quick=True, out=mpi_tmp_path / "c", combine=[a, a], plots=False)
    with pytest.raises(ValueError, match="quick"):
        sent.run_rates(quick=False, out=mpi_tmp_path / "d", combine=[a], plots=False)
    with pytest.raises(FileNotFoundError, match="summary.json"):
        sent.run_rates(quick=True, out=mpi_tmp_path / "e", combine=[out / "curves"],
                       plots=False)


def test_to_separation_replaces_the_force_drop():
    """``--to-separation`` (``Study.separate``): a demo case stops at separation instead of
    its force drop, with the separation stepping (damage-increment limit 0.1, 12 cut-backs)
    unless the case's own is stricter; nothing else of the case changes."""
    import dataclasses

    from clot_fenicsx.cli import build_parser
    from clot_fenicsx.studies import mixed_mode
    from clot_fenicsx.studies.common import to_separation

    case = mixed_mode._case("c", "c", 0.75, mixed_mode.settings(True))
    assert case.stop_drop == 0.02 and not case.stop_at_separation
    sep = to_separation(case)
    assert sep.stop_drop is None and sep.stop_at_separation
    assert (sep.damage_increment, sep.max_cutbacks) == (0.1, 12)
    assert (sep.params, sep.u_end, sep.du, sep.rate) == (case.params, case.u_end, case.du,
                                                          case.rate)
    strict = to_separation(dataclasses.replace(case, damage_increment=0.05, max_cutbacks=20))
    assert (strict.damage_increment, strict.max_cutbacks) == (0.05, 20)
    args = build_parser().parse_args(["demo", "mixed-mode", "--quick", "--to-separation"])
    assert args.to_separation is True


def test_demo_linear_solver_reaches_every_case(mpi_tmp_path):
    """``--linear-solver NAME`` (``Study.linear_solver``) replaces the linear solver of a
    case and nothing else of it."""
    from clot_fenicsx.cli import build_parser
    from clot_fenicsx.studies import mixed_mode
    from clot_fenicsx.studies.common import Study

    case = mixed_mode._case("c", "c", 0.75, mixed_mode.settings(True))
    study = Study("t", "t", mpi_tmp_path, quick=True)
    study.separate, study.linear_solver = False, None
    assert study.prepare(case) == case
    study.linear_solver = "mumps_reuse"
    reused = study.prepare(case)
    assert reused.problem_options == {**case.problem_options, "linear_solver": "mumps_reuse"}
    assert (reused.params, reused.u_end, reused.stop_drop) == (case.params, case.u_end,
                                                               case.stop_drop)
    args = build_parser().parse_args(["demo", "sent-rates", "--linear-solver", "mumps_reuse"])
    assert args.linear_solver == "mumps_reuse"


def test_log_log_slope_and_its_standard_error():
    """The band-width exponent of the plate study and its uncertainty: exact on a power law,
    the textbook standard error sqrt(SSR / (n - 2) / Sxx) on scattered points."""
    from clot_fenicsx.studies.plate_hole import log_log_slope

    slope, err = log_log_slope([0.05, 0.1, 0.2, 0.4], [0.3 * x**1.5 for x in (0.05, 0.1, 0.2, 0.4)])
    assert slope == pytest.approx(1.5, rel=1e-12) and err == pytest.approx(0.0, abs=1e-12)
    x, y = np.log([1.0, 2.0, 4.0]), np.log([2.0, 4.4, 7.5])
    b, a = np.polyfit(x, y, 1)
    ssr = np.sum((y - b * x - a) ** 2)
    slope, err = log_log_slope(np.exp(x), np.exp(y))
    assert slope == pytest.approx(b)
    assert err == pytest.approx(np.sqrt(ssr / 1 / np.sum((x - x.mean()) ** 2)))
    assert 0.05 < err < 0.2
    assert np.isnan(log_log_slope([1.0, 2.0], [1.0, 3.0])[1])


def test_quick_demo_selection_names_what_is_wrong():
    assert selected_demos(None) == set(DEMOS) == selected_demos(" ")
    assert selected_demos("plate-hole, mixed-mode") == {"plate-hole", "mixed-mode"}
    with pytest.raises(ValueError, match=r"unknown demo\(s\) \['plate'\].*allowed"):
        selected_demos("plate,mixed-mode")


def test_ci_lanes_split_the_quick_demos_without_gap_or_overlap():
    """.ci/run gives each lane a share of the quick demos: together every demo, none twice."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / ".ci" / "run").read_text()
    shares = {}
    for lane in ("HOST", "CHROOT"):
        values = [line.split("=", 1)[1].strip().strip("\"'") for line in text.splitlines()
                  if line.startswith(f"{lane}_QUICK_DEMOS=")]
        assert len(values) == 1, f"{lane}_QUICK_DEMOS= not set once in .ci/run"
        shares[lane] = selected_demos(values[0])
        assert shares[lane] != set(DEMOS), f"{lane} lane runs every demo"
    assert shares["HOST"] | shares["CHROOT"] == set(DEMOS)
    assert not shares["HOST"] & shares["CHROOT"]
