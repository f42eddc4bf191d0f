"""The statements of the single-edge fibrin study (``clot_fenicsx.studies.sent_claims``)
evaluated on three synthetic results with known answers: forces growing with the fibrin
content at equal stretch, a low-fibrin crack starting at the notch at u_y = 14 mm and crossing
the 8 mm ligament by 22 mm (separated), the crack-tip suction growing to u_y = 15 mm and then
falling, the fluid gathering at the tip and flowing towards it. Every statement holds; with
the suction still growing after 15 mm, the fluid flowing away from the tip and the forces of
two contents swapped, those three statements do not, and the others still hold."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from helpers import structured_snapshot

from clot_fenicsx.cases import CaseResult
from clot_fenicsx.postprocess import peak
from clot_fenicsx.studies import sent
from clot_fenicsx.studies.common import Study
from clot_fenicsx.studies.sent_claims import fibrin_claims

DIMENSIONS = SimpleNamespace(crack_tip=(12.0, 0.0), load_hole_centre=(10.0, 20.0),
                             fixture_hole_centre=(10.0, -20.0), pin_radius=4.5, ligament=8.0,
                             width=20.0)


def _crack_length(u):
    return np.clip((u - 14.0) * 1.0, 0.0, 8.0)  # starts at 14 mm, across (8 mm) at 22 mm


def _snapshot(u, suction_kPa, inflow=1.0):
    """Fields at u_y = u: damage along the crack, suction of the given size at the tip, the
    fluid fraction growing there with u, Darcy flow converging on (inflow 1) or leaving
    (-1) the tip."""
    s = structured_snapshot(80, 80, (0.0, 20.0), (-10.0, 10.0))
    s.displacement = u
    length = float(_crack_length(u))
    tip = np.array([12.0 + length, 0.0]) if length > 0 else np.array([12.0, 0.0])
    c = s.centroids()
    on_crack = (c[:, 0] > 12.0) & (c[:, 0] < 12.0 + length) & (np.abs(c[:, 1]) < 0.3)
    damage = np.where(on_crack, 0.8, 0.0)
    if u > 5.0:
        damage = np.maximum(damage, 0.3 * np.exp(-np.hypot(*(c - tip).T)))
    dist = np.hypot(*(s.points - tip).T)
    s.point_data["p"] = -1e-3 * suction_kPa * np.exp(-dist)
    s.point_data["u"] = np.zeros((len(s.points), 2))
    cdist = np.hypot(*(c - tip).T)
    s.cell_data["damage"] = damage
    s.cell_data["fluid_fraction"] = 0.474 + 0.004 * u * np.exp(-cdist)
    s.cell_data["darcy_velocity"] = inflow * 1e-4 * (tip - c)
    s.label = f"u = {u:g} mm"
    return s


def _result(name, slope, uc, levels=(), suctions=(), inflow=1.0):
    u = np.concatenate([np.arange(0.5, uc + 1e-9, 0.5), uc + np.arange(0.25, 8.01, 0.25)])
    fmax = slope * uc
    f = np.where(u <= uc, slope * u, fmax * np.clip(1.0 - (u - uc) / 8.0, 0.03, 1.0))
    low = name == "low"
    length = _crack_length(u) if low else np.where(u > uc, 8.0 * (u - uc) / 8.0, 0.0)
    tip_x = np.where(length > 0, 12.0 + length, np.nan)
    curve = {"u": u, "F": f, "d_max": np.clip((u - 3.0) / 20.0, 0.0, 0.8),
             "crack_length": length, "tip_x": tip_x, "tip_y": np.where(length > 0, 0.0, np.nan)}
    snaps = [_snapshot(level, p, inflow) for level, p in zip(levels, suctions)]
    last = _snapshot(float(u[-1]), 0.2, inflow)
    meta = {"separated": True, "initiation_site": "notch", "initiation_point": [12.0, 0.0],
            "initiation_displacement": 14.0 if low else uc, "crack_length_mm": 8.0,
            "crack_speed_mm_s": 1.0 / 6.0, "transport_length_mm": 1.2}
    return CaseResult(name=f"fibrin_{name}", label=name, curve=curve, peak=peak(u, f),
                      status="separated", failure=None, wall_time=1.0, cpu_time=1.0,
                      steps=len(u), cells=1, dofs=1, h_min=0.05, h_max=1.0, params={},
                      meta=meta, snapshots=snaps, peak_snapshot=snaps[-1] if snaps else last,
                      last_snapshot=last, specimen=SimpleNamespace(dimensions=DIMENSIONS))


def _claims(tmp_path, suctions, inflow=1.0, slopes=(0.02, 0.012, 0.008)):
    levels = sent.LEVELS[:4]  # 3.33, 10, 15, 20: the low case separates at 22 mm
    results = {"high": _result("high", slopes[0], 20.0),
               "middle": _result("middle", slopes[1], 18.0),
               "low": _result("low", slopes[2], 16.0, levels, suctions, inflow)}
    study = Study("sent-fibrin", "synthetic", tmp_path, quick=False)
    fibrin_claims(study, sent.settings(False), results)
    return {(c.figure, c.paper[:40]): c.holds for c in study.claims}, study


def test_every_statement_holds_on_a_matching_result(mpi_tmp_path):
    claims, study = _claims(mpi_tmp_path / "a", suctions=(0.1, 1.0, 2.0, 0.5))
    assert all(v is True for v in claims.values()), claims
    figures = {f for f, _ in claims}
    assert {"Fig. 14", "Fig. 15a", "Figs. 15c-e", "Fig. 16", "Fig. 17", "Fig. 18"} <= figures
    at = study.numbers["low_crack_at_levels"]
    assert [a["crack_length_mm"] for a in at] == pytest.approx([1.0, 6.0, 8.0])
    assert [a["u_mm"] for a in at] == pytest.approx([15.0, 20.0, 24.0])
    tip = study.numbers["low_tip_pressure"]
    assert [t["abs_p_kPa"] for t in tip][:4] == pytest.approx([0.1, 1.0, 2.0, 0.5], rel=0.05)
    assert study.numbers["low_flow_towards_tip"]["share_towards_tip"] == pytest.approx(1.0)
    eq = study.numbers["force_at_equal_stretch"]
    assert eq["u_mm"] == pytest.approx(8.0)
    assert eq["force_N"] == pytest.approx([0.16, 0.096, 0.064])


def test_statements_fail_where_the_result_differs(mpi_tmp_path):
    claims, _ = _claims(mpi_tmp_path / "b", suctions=(0.1, 1.0, 2.0, 3.0), inflow=-1.0,
                        slopes=(0.02, 0.008, 0.012))
    by_figure = {}
    for (figure, text), holds in claims.items():
        by_figure.setdefault(figure, []).append((text, holds))
    assert [h for _, h in by_figure["Fig. 16"]] == [False]  # still rising after 15 mm
    assert [h for _, h in by_figure["Fig. 17"]] == [False]  # flowing away from the tip
    equal = [h for t, h in by_figure["Fig. 14"] if t.startswith("at the same stretch")]
    assert equal == [False]  # middle and low swapped
    assert all(h is True for _, h in by_figure["Figs. 15c-e"])


# --- subsets run as separate jobs (--fibrin) and analysed together (--combine) -----------------

def _matching_results():
    levels = sent.LEVELS[:4]
    return {"high": _result("high", 0.02, 20.0), "middle": _result("middle", 0.012, 18.0),
            "low": _result("low", 0.008, 16.0, levels, (0.1, 1.0, 2.0, 0.5))}


def _quick_cfg():
    cfg = sent.settings(True)
    cfg["softening_control"] = True
    return cfg


def _finished_run(folder, results, names, comm, params=None):
    """A finished quick sent-fibrin folder holding the synthetic cases ``names``, written as a
    run writes them: curve, snapshots, the record with the fingerprint of the case as
    run_fibrin builds it (of the case with ``params``, if given), and summary.json."""
    import dataclasses

    from clot_fenicsx.cases import write_curve
    from clot_fenicsx.driver import case_fingerprint
    from clot_fenicsx.studies import resume

    study = Study("sent-fibrin", "synthetic", folder, quick=True)
    for name in names:
        r = results[name]
        case = study.prepare(sent.fibrin_case(name, _quick_cfg()))
        if params is not None:
            case = dataclasses.replace(case, params=case.params.replace(**params))
        fingerprint = case_fingerprint(case, case.model(), case.specimen(comm),
                                       resume.run_fingerprint("sent-fibrin", True, case))
        if comm.rank == 0:
            write_curve(folder / "curves" / f"{r.name}.csv", r.curve)
            for i, s in enumerate(r.snapshots):
                s.save(folder / "snapshots" / f"{r.name}_{i}_u{s.displacement:g}.npz")
            r.peak_snapshot.save(folder / "snapshots" / f"{r.name}_peak.npz")
            r.last_snapshot.save(folder / "snapshots" / f"{r.name}_last.npz")
            resume.write_record(folder, r, fingerprint)
        study.results.append(r)
    study.write()
    return folder


def _verdicts(claims):
    return [(c["figure"], c["paper"], c["holds"]) for c in claims]


def test_combined_jobs_give_the_statements_of_one_run(mpi_tmp_path, comm):
    """Cases finished in two folders (high and middle in one, low in the other) analysed by
    run_fibrin(combine=...): the same statements and verdicts as the three results analysed
    in memory, the sources and their times recorded, the files copied."""
    results = _matching_results()
    a = _finished_run(mpi_tmp_path / "a", results, ["high", "middle"], comm)
    b = _finished_run(mpi_tmp_path / "b", results, ["low"], comm)
    out = mpi_tmp_path / "combined"
    s = sent.run_fibrin(quick=True, out=out, combine=[a, b], plots=False)
    assert list(s["cases"]) == ["fibrin_high", "fibrin_middle", "fibrin_low"]
    reference = Study("sent-fibrin", "in memory", mpi_tmp_path / "ref", quick=True)
    for r in results.values():  # the real quick specimen, as the combined cases have it
        r.specimen = sent.fibrin_case(r.name[len("fibrin_"):], _quick_cfg()).specimen(comm)
    fibrin_claims(reference, _quick_cfg(), results)
    expected = [(c.figure, c.paper, c.holds) for c in reference.claims]
    assert _verdicts(s["claims"]) == expected
    assert len(expected) >= 8 and all(h is True for _, _, h in expected), expected
    assert s["results"]["peak_force_N"] == pytest.approx([0.4, 0.216, 0.128])
    assert [x["cases"] for x in s["combined_from"]] == [["fibrin_high", "fibrin_middle"],
                                                        ["fibrin_low"]]
    assert s["wall_time_s"] >= 3.0  # the three cases' 1 s each
    assert (out / "curves" / "fibrin_low.csv").is_file()
    assert len(list((out / "snapshots").glob("fibrin_low_*.npz"))) == 6


def test_combine_refuses_missing_repeated_and_foreign_cases(mpi_tmp_path, comm):
    from clot_fenicsx.checkpoint import CheckpointError

    results = _matching_results()
    a = _finished_run(mpi_tmp_path / "a", results, ["high", "middle"], comm)
    b = _finished_run(mpi_tmp_path / "b", results, ["low"], comm)
    with pytest.raises(ValueError, match="case fibrin_low must be finished in exactly one of "
                       "the folders .*; found in none"):
        sent.run_fibrin(quick=True, out=mpi_tmp_path / "c", combine=[a], plots=False)
    with pytest.raises(ValueError, match="fibrin_low must be finished in exactly one"):
        sent.run_fibrin(quick=True, out=mpi_tmp_path / "d", combine=[a, b, b], plots=False)
    # a low-fibrin case finished with another parameter set is not this demo's case
    other = _finished_run(mpi_tmp_path / "e", results, ["low"], comm, params={"n_fib": 0.2})
    with pytest.raises(CheckpointError, match="fibrin_low .* finished with other settings"):
        sent.run_fibrin(quick=True, out=mpi_tmp_path / "f", combine=[a, other], plots=False)
    with pytest.raises(ValueError, match="not both"):
        sent.run_fibrin(quick=True, out=mpi_tmp_path / "g", combine=[a, b], fibrin="low")


def test_a_subset_runs_its_cases_and_only_their_statements(mpi_tmp_path, monkeypatch):
    """run_fibrin(fibrin="low"): only the low-fibrin case runs (Study.run replaced by the
    synthetic result), its statements are evaluated, the comparisons of the three are not."""
    results = _matching_results()
    ran = []

    def run(self, case):
        ran.append(case.name)
        r = results[case.name[len("fibrin_"):]]
        r.specimen = SimpleNamespace(dimensions=DIMENSIONS)
        self.results.append(r)
        return r

    monkeypatch.setattr(Study, "run", run)
    s = sent.run_fibrin(quick=True, out=mpi_tmp_path / "low", fibrin="low", plots=False)
    assert ran == ["fibrin_low"] and list(s["cases"]) == ["fibrin_low"]
    assert s["results"]["cases_run"] == ["low"]
    figures = {c["figure"] for c in s["claims"]}
    assert "Fig. 14" not in figures and {"Fig. 15a", "Fig. 16", "Fig. 18"} <= figures
    assert all(c["holds"] is True for c in s["claims"]), s["claims"]
    ran.clear()
    s = sent.run_fibrin(quick=True, out=mpi_tmp_path / "hm", fibrin="middle,high", plots=False)
    assert ran == ["fibrin_high", "fibrin_middle"] and s["claims"] == []
    with pytest.raises(ValueError, match="unknown fibrin content"):
        sent.run_fibrin(quick=True, out=mpi_tmp_path / "x", fibrin="medium", plots=False)
