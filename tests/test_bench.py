"""Smoke tests of the benchmark machinery (``clot_fenicsx.bench``, ``clot-fenicsx bench``) and
of what it relies on: the fieldsplit index sets of the iterative solver and the inexact
staggered passes.  Tiny meshes; structure and consistency only, never timings.
"""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from mpi4py import MPI

from clot_fenicsx import bench
from clot_fenicsx.commands import bench as bench_command

WORLD = MPI.COMM_WORLD


def strip_dofs(cells: int) -> int:
    """P2 vector + P1 + P1 on cells x cells squares of 2 triangles."""
    return 2 * (2 * cells + 1) ** 2 + 2 * (cells + 1) ** 2


@pytest.fixture(scope="module")
def full_case():
    return bench.run_bench_case(WORLD, 4, "full", "mumps", steps=2, newton_check=True)


def test_case_structure(full_case):
    r = full_case
    assert r.dofs == strip_dofs(4) and r.ranks == WORLD.size
    assert r.quadrature_points == 2 * 4 * 4 * 3
    assert [s.step for s in r.steps] == [1, 2] and r.cutbacks == 0
    for s in r.steps:
        assert set(s.parts) == set(bench.PARTS)
        assert all(v >= 0.0 for v in s.parts.values())
        assert sum(s.parts.values()) == pytest.approx(s.wall, rel=1e-9, abs=1e-9)
        # every SNES iteration of the step is in exactly one recorded solve
        assert sum(s.solve_iterations) == s.snes_iterations
        assert len(s.solve_iterations) >= s.stagger_passes >= 1
        assert len(s.linear_iterations) == len(s.solve_iterations)
    assert r.steps[-1].force > r.steps[0].force > 0.0  # the grip pulls
    assert r.newton_iterations == sum(s.snes_iterations for s in r.steps)
    assert r.time_per_newton > 0 and r.step_time_per_newton >= r.time_per_newton
    assert sum(r.fractions.values()) == pytest.approx(1.0)
    assert len(r.peak_rss_mb) == len(r.rss_before_mb) == WORLD.size
    assert all(p >= b > 0 for p, b in zip(r.peak_rss_mb, r.rss_before_mb))
    assert r.mumps_mb is not None and r.mumps_mb[1] >= r.mumps_mb[0] >= 0  # MB, rounded down
    d = r.to_dict()
    json.dumps(d)
    assert d["derived"]["newton_iterations"] == r.newton_iterations


def test_newton_check_is_quadratic(full_case):
    """The tight solve of the next load step converges quadratically (AD tangent)."""
    nc = full_case.newton_check
    norms = nc["residual_norms"]
    assert nc["iterations"] == len(norms) - 1 >= 2
    assert norms[-1] < 1e-9 * norms[0] or norms[-1] < 1e-11
    assert nc["orders"] and max(nc["orders"]) > 1.8, nc
    assert len(nc["quadratic_constants"]) == len(norms) - 2


def test_baseline_same_spaces_trivial_ybar():
    r = bench.run_bench_case(WORLD, 4, "baseline", "mumps", steps=1)
    assert r.dofs == strip_dofs(4)
    assert r.steps[0].stagger_passes == 1 and r.total("return_map") == 0.0


def test_iterative_solver_case():
    """The fieldsplit configuration solves the full model's steps with Krylov iterations."""
    r = bench.run_bench_case(WORLD, 4, "full", "fieldsplit_gamg", steps=1)
    lin = [li for s in r.steps for li in s.linear_iterations]
    assert sum(lin) > sum(s.snes_iterations for s in r.steps) > 0
    assert r.mumps_mb is None


def test_superlu_dist_gives_the_mumps_steps():
    """The second direct solver (linear_solver="superlu_dist") solves the same steps as
    MUMPS: the same forces up to the Newton tolerance."""
    ref = bench.run_bench_case(WORLD, 4, "full", "mumps", steps=2)
    r = bench.run_bench_case(WORLD, 4, "full", "superlu_dist", steps=2)
    f_ref = [s.force for s in ref.steps]
    assert len(f_ref) == 2 and min(abs(f) for f in f_ref) > 0
    np.testing.assert_allclose([s.force for s in r.steps], f_ref, rtol=1e-8)
    assert r.mumps_mb is None


def test_fieldsplit_index_sets():
    """The splits partition the owned dofs; u has block size 2 and rigid-body modes."""
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.simulation import CoupledProblem
    from clot_fenicsx.solver import FIELDSPLITS, fieldsplit_index_sets

    msh, tags, groups = bench.notched_strip(WORLD, 3)
    pb = CoupledProblem(msh, tags, groups, bench.baseline_model(ClotModel(_params())),
                        bench.strip_conditions(), prefix="fs_test_")
    W = pb.W
    sets = dict(fieldsplit_index_sets(W, FIELDSPLITS["fieldsplit_gamg"]))
    imap = W.dofmap.index_map
    lo, hi = imap.local_range
    everything = np.sort(np.concatenate([s.getIndices() for s in sets.values()]))
    assert np.array_equal(everything, np.arange(lo, hi))
    assert sets["u"].getBlockSize() == 2
    assert sets["u"].getSizes()[1] == 2 * (2 * 3 + 1) ** 2
    nullspace = sets["u"].query("nearnullspace")
    assert nullspace is not None and len(nullspace.getVecs()) == 3
    for s in sets.values():
        s.destroy()
    pb.solver.destroy()


def _params():
    from clot_fenicsx.parameters import preset

    return preset("middle")


def test_inexact_passes_match_exact_passes():
    """stagger_forcing (inexact intermediate passes) gives the same step as solving every
    pass to the SNES tolerances, in fewer Newton iterations, and meets the step's tolerance."""
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

    out = {}
    for forcing in (None, 0.1):
        msh, tags, groups = bench.notched_strip(WORLD, 4)
        pb = CoupledProblem(msh, tags, groups, ClotModel(_params()), bench.strip_conditions(),
                            thickness=6.5, stagger_forcing=forcing, prefix=f"forcing_{forcing}_")
        recs = Simulation(pb, TimeStepping(t_end=1.0, dt=0.5)).run()
        out[forcing] = (np.array([r.force for r in recs]), sum(r.snes_iterations for r in recs))
        pb.solver.destroy()
    (f_exact, its_exact), (f_inexact, its_inexact) = out[None], out[0.1]
    assert np.allclose(f_inexact, f_exact, rtol=1e-6)
    assert its_inexact < its_exact


def test_passes_on_the_last_factors_match_fresh_passes():
    """stale_iterations (staggered passes after the first starting on the LU factors of the
    last Jacobian) gives the same steps as a fresh Jacobian for every Newton iteration, to
    the solver tolerances, with fewer Jacobian assemblies (= factorizations)."""
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

    out = {}
    for stale in (0, 2):
        msh, tags, groups = bench.notched_strip(WORLD, 4)
        pb = CoupledProblem(msh, tags, groups, ClotModel(_params()), bench.strip_conditions(),
                            thickness=6.5, stale_iterations=stale, prefix=f"stale_{stale}_")
        recs = Simulation(pb, TimeStepping(t_end=1.0, dt=0.25)).run()
        out[stale] = (np.array([r.force for r in recs]), pb.solver.timings.jacobian_calls,
                      [r.stagger_passes for r in recs])
        pb.solver.destroy()
    (f_fresh, jac_fresh, passes_fresh), (f_stale, jac_stale, passes_stale) = out[0], out[2]
    assert np.allclose(f_stale, f_fresh, rtol=1e-6)
    assert passes_stale == passes_fresh
    print("Jacobians fresh", jac_fresh, "stale", jac_stale, "passes", passes_fresh)
    assert jac_stale < 0.75 * jac_fresh


@pytest.mark.ci_lane("host")
def test_summary_targets_and_plot(mpi_tmp_path):
    """summarize/targets/summary_lines on a bench run with two tiny meshes."""
    opts = bench.QUICK.replace(cells=(3, 4), steps=1, solver_steps=1, parallel=False,
                               compile_check=False, output_every=1, damage=None)
    data = bench.run_bench(opts, mpi_tmp_path, WORLD)
    s = data["summary"]
    assert [r["dofs"] for r in s["sizes"]] == [strip_dofs(3), strip_dofs(4)]
    for r in s["sizes"]:
        assert r["ratio_time_per_newton"] == pytest.approx(
            r["time_per_newton"] / r["baseline_time_per_newton"])
        assert r["ratio_step_time"] == pytest.approx(
            r["median_step_time"] / r["baseline_median_step_time"])
        assert set(r["solvers"]) == {"fieldsplit_gamg", "mumps_ooc"}
        assert r["solvers"]["fieldsplit_gamg"]["linear_iterations_per_newton"] > 1
        assert r["solvers"]["mumps_ooc"]["mumps_mb"] is not None
        assert sum(r["fractions"].values()) == pytest.approx(1.0)
    assert "growth_exponent_step_time" in s
    names = [t["target"] for t in s["targets"]]
    assert "median fresh-Jacobian Newton iterations per step" in names
    assert "full / baseline time per step, pre-damage" in names
    assert "full / baseline time per Newton iteration" in names
    # 4 cases per mesh (full, baseline, fieldsplit, out-of-core), JSON-able
    assert len(data["cases"]) == 8 and data["ranks"] == WORLD.size
    lines = bench.summary_lines(data)
    assert any("targets:" in line for line in lines)
    WORLD.Barrier()
    saved = json.loads((mpi_tmp_path / "bench.json").read_text())
    assert saved["summary"]["sizes"][0]["dofs"] == strip_dofs(3)
    pytest.importorskip("matplotlib")
    assert (mpi_tmp_path / "bench.png").stat().st_size > 0


def test_orders():
    assert bench._orders([1.0, 1e-2]) == []
    assert bench._orders([1.0, 1e-2, 1e-4]) == pytest.approx([1.0])
    q = bench._orders([1.0, 1e-1, 1e-2, 1e-4, 1e-8])
    assert q == pytest.approx([1.0, 2.0, 2.0])


def test_command_options():
    args = bench_command.build_parser().parse_args(["--quick", "--cells", "5", "6",
                                                     "--no-parallel", "--repeat", "2"])
    opts = bench_command.options_from_args(args)
    assert opts.cells == (5, 6) and opts.repeat == 2 and not opts.parallel
    assert opts.steps == bench.QUICK.steps and opts.compile_check
    full = bench_command.options_from_args(bench_command.build_parser().parse_args([]))
    assert full == bench.FULL
    assert max(bench.FULL.cells) ** 2 * 10 >= 200_000  # the largest mesh has >= 200k DOFs
    assert strip_dofs(max(bench.FULL.cells)) >= 200_000


@pytest.mark.skip_in_parallel
def test_compile_probe_warm():
    """A second probe finds every form in the cache that the first filled (the first may
    compile: no other test has to run before this one)."""
    bench.compile_probe(cells=2)
    result = bench.compile_probe(cells=2)
    assert result["builds"] > 0 and result["compiled"] == 0, [
        (r["name"], r["kind"]) for r in result["slowest"] if r["cache_hit"] is False]


@pytest.mark.ci_lane("host")
def test_damage_regime_case(mpi_tmp_path):
    """The damage-regime case (the quick plate's h_min 0.3 mm case to a 50 % force drop): the
    demo's case (its peak), every step's record consistent with itself and with history.csv,
    the regimes in order, the damaged share never falling, the wall time split."""
    from clot_fenicsx.bench.damage import REGIMES, run_damage_case
    from clot_fenicsx.bench.summary import summarize
    from clot_fenicsx.io import read_history

    d = run_damage_case(WORLD, "h0.3", mpi_tmp_path, stop_drop=0.5)
    assert d["status"] == "stopped after the peak" and d["dofs"] == 4292
    # the demo's case (docs/fracture.md, "A small tau_d by default": 0.15770 N at u_c =
    # 1.278 mm; 0.16463 N at 1.370 mm with the former tau_d)
    assert d["peak_force"] == pytest.approx(0.15770, rel=2e-3)
    assert d["u_c"] == pytest.approx(1.278, abs=0.02)
    steps = d["steps"]
    # regimes in order, each present: pre-damage, then damaging up to the peak, then after it
    order = [REGIMES.index(s["regime"]) for s in steps]
    assert order == sorted(order) and set(order) == {0, 1, 2}
    assert sum(r["steps"] for r in d["regimes"].values()) == len(steps)
    share = np.array([s["damaged_share"] for s in steps])
    assert np.all(np.diff(share) >= 0.0)  # damage never decreases
    assert all((s["damaged_share"] == 0.0) == (s["regime"] == REGIMES[0]) for s in steps)
    assert 0.0 < share[-1] < 1.0
    forces = np.array([s["force"] for s in steps])
    assert forces[-1] <= 0.5 * forces.max() * (1 + 1e-12)
    for s in steps:
        assert sum(s["solve_iterations"]) == s["snes_iterations"]
        assert len(s["solve_iterations"]) in (s["stagger_passes"], s["stagger_passes"] + 1)
        assert s["return_map_iterations"] >= s["stagger_passes"]  # >= 1 local iteration a pass
        assert (s["rejected_time"] > 0.0) == (s["rejected_attempts"] > 0)
        # Newton iterations are rejected only with an attempt (a failed one may have none:
        # a residual that is NaN at the start)
        assert s["rejected_iterations"] == 0 or s["rejected_attempts"] > 0
        assert sum(s["parts"].values()) <= s["wall"] * (1 + 1e-9)
    post = d["regimes"]["post-peak"]
    assert post["newton_iterations"] == sum(s["snes_iterations"] for s in steps
                                            if s["regime"] == "post-peak")
    assert d["accepted_time"] + d["rejected_time"] + d["driver_time"] <= d["wall"] * (1 + 1e-9)
    assert d["rejected_share"] == pytest.approx(d["rejected_time"] / d["wall"])
    if WORLD.rank == 0:
        hist, _ = read_history(mpi_tmp_path / "damage" / "cases" / "mesh_h0.3" / "history.csv")
        for key in ("rejected_attempts", "rejected_iterations", "return_map_iterations",
                    "snes_iterations"):
            np.testing.assert_array_equal(hist[key], [s[key] for s in steps], err_msg=key)
        np.testing.assert_allclose(hist["damaged_share"], share, rtol=1e-6)
    # the summary: the three damage targets and the regime table
    data = {"ranks": WORLD.size, "machine_start": {}, "machine_end": {}, "bench_wall": 1.0,
            "options": {"solvers": ()}, "cases": [], "damage": d}
    data["summary"] = summarize(data)
    names = [t["target"] for t in data["summary"]["targets"]]
    assert names == ["post-peak median SNES iterations per step",
                     "post-peak / pre-damage time per Newton iteration",
                     "rejected attempts / case wall time"]
    lines = bench.summary_lines(data)
    rows = [line.strip() for line in lines
            if any(re.match(rf"{name} +\d+ ", line.strip()) for name in REGIMES)]
    assert len(rows) == 3 and rows[2].startswith("post-peak")
