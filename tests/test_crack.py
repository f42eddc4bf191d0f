"""Crack measures (``clot_fenicsx.crack``) on synthetic point clouds and fields with known
answers, and on a homogeneous block against the material-point driver.

* crack tip: the damaged point furthest from the origin (ties to the smallest x, y), the
  tip zone, no tip below the level;
* initiation site labels (first matching site, "other", None);
* crack speed: the slope 0.5 mm/s of a linear history with an initiation delay and an
  arrest, None without propagation or for a jump in one step;
* path point and wake band width of a straight band (full and mirrored half) and of an
  L-shaped path;
* a tracked synthetic crack running at 0.5 mm/s: initiation, tip, length, speed, transport
  length, dissipation with a constant force; the same numbers when the points are split
  over the ranks (run under ``mpirun -n 2`` too) as on one rank;
* dissipation of the undrained homogeneous block (2 x 2 cells) in uniaxial tension to
  lambda = 2.5 (d = 0.52) from ``CrackMonitor`` inside ``Simulation``: >= 0, non-decreasing,
  and equal to the material-point driver's sum of (Y^fib + Y^m) Delta d times the block's
  area (J = 1) at every step; the initiation step and (tie-broken) point on 1 and 2 ranks;
* the monitor's quadrature points on 1 and 2 ranks: total volume = area x thickness and the
  same tip and dissipation of a synthetic damage field on COMM_WORLD as on COMM_SELF;
* the quick plate through ``run_case`` to a 50 % force drop (serial only, ~15 s): initiation
  at the hole before the peak, a crack along the ligament, its speed, dissipation and wake
  band, and the new curve columns in curves/<case>.csv.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import grid_points, structured_snapshot, tagged_rectangle
from mpi4py import MPI

from clot_fenicsx.crack import (
    PAPER_DIFFUSIVITY,
    CrackMonitor,
    CrackTracker,
    crack_speed,
    crack_tip,
    path_point,
    site_label,
    wake_band_width,
)
from clot_fenicsx.postprocess import FieldSnapshot

WORLD = MPI.COMM_WORLD
D_CRI = 0.8


def grid(nx=50, ny=20, x=(0.0, 10.0), y=(-2.0, 2.0)):
    return grid_points(nx, ny, x, y)


def structured(nx, ny, x, y) -> FieldSnapshot:
    return structured_snapshot(nx, ny, x, y)


# --------------------------------------------------------------------------- helpers

def test_crack_tip_is_the_furthest_damaged_point():
    pts = grid()  # spacing 0.2 mm
    d = np.where((np.abs(pts[:, 1]) <= 0.2 + 1e-9) & (pts[:, 0] <= 3.3), D_CRI, 0.1)
    tip, length = crack_tip(pts, d, (0.0, 0.0), 0.9 * D_CRI)
    # x = 3.2 on y = -0.2, 0, 0.2: the furthest are y = +-0.2; the tie goes to y = -0.2
    assert tip == pytest.approx([3.2, -0.2])
    assert length == pytest.approx(math.hypot(3.2, 0.2))
    # a far damaged spot outside the zone does not count, inside it does
    d[(pts[:, 0] > 9.5) & (pts[:, 1] > 1.5)] = D_CRI
    zone = lambda p: p[:, 0] < 9.0  # noqa: E731
    tip, _ = crack_tip(pts, d, (0.0, 0.0), 0.9 * D_CRI, zone=zone)
    assert tip == pytest.approx([3.2, -0.2])
    tip, length = crack_tip(pts, d, (0.0, 0.0), 0.9 * D_CRI)
    assert tip == pytest.approx([10.0, 2.0]) and length == pytest.approx(math.hypot(10, 2))
    # below the level: no tip
    assert crack_tip(pts, 0.5 * d, (0.0, 0.0), 0.9 * D_CRI) == (None, 0.0)


def test_initiation_site_labels():
    sites = {"hole": lambda p: np.hypot(p[:, 0], p[:, 1]) <= 3.5,
             "notch": lambda p: np.hypot(p[:, 0] - 5.0, p[:, 1]) < 3.0}
    assert site_label((2.6, 0.1), sites) == "hole"
    assert site_label((5.0, 0.5), sites) == "notch"
    assert site_label((3.0, 0.0), sites) == "hole"  # in both: the first one
    assert site_label((9.0, 9.0), sites) == "other"
    assert site_label((9.0, 9.0), None) == "other"
    assert site_label(None, sites) is None


def test_crack_speed_of_a_linear_history():
    t = np.linspace(0.0, 20.0, 81)
    L = np.clip(0.5 * (t - 4.0), 0.0, 6.0)  # starts at t = 4, arrested at 6 mm (t = 16)
    assert crack_speed(t, L) == pytest.approx(0.5, rel=1e-12)
    assert crack_speed(t, 3.0 * L) == pytest.approx(1.5, rel=1e-12)
    assert crack_speed(t, np.zeros_like(t)) is None  # no crack
    jump = np.where(t >= 10.0, 6.0, 0.0)  # the whole length in one step
    assert crack_speed(t, jump) is None


def test_path_point_and_wake_band_width():
    # by the distance r from the origin, linear in r between the points: on the L-shaped
    # path r = 4 at (4, 0) and 4 sqrt(2) at (4, 4); 0.75 x 4 sqrt(2) lies between them
    point, _ = path_point([(0.0, 0.0), (4.0, 0.0), (4.0, 4.0)], 0.75)
    r1, r2 = 4.0, 4.0 * math.sqrt(2.0)
    assert point == pytest.approx([4.0, 4.0 * (0.75 * r2 - r1) / (r2 - r1)])
    point, tangent = path_point([(1.0, 1.0), (1.0, 1.0), (4.0, 5.0)], 0.5)
    assert point == pytest.approx([2.5, 3.0]) and tangent == pytest.approx([0.6, 0.8])
    assert path_point([(1.0, 1.0)], 0.5) is None
    # a tip history jittering +-0.2 mm across a band along x: the chord over half the path
    # keeps the direction (the segments alone are tilted by up to 22 degrees)
    zigzag = [(0.0, 0.0), (1.0, 0.2), (2.0, -0.2), (3.0, 0.2), (4.0, -0.2), (5.0, 0.0)]
    point, tangent = path_point(zigzag, 0.5)
    assert point == pytest.approx([2.49, 0.0], abs=0.01)
    assert abs(math.degrees(math.atan2(tangent[1], tangent[0]))) < 5.0

    full = structured(50, 50, (0.0, 10.0), (-5.0, 5.0))  # 0.2 mm cells
    c = full.centroids()
    full.cell_data["damage"] = np.where((np.abs(c[:, 1]) < 0.6) & (c[:, 0] < 6.0), 0.8, 0.05)
    path = [(0.0, 0.0), (2.0, 0.0), (6.0, 0.0)]
    w = wake_band_width(full, path, across=3.0)
    assert w == pytest.approx(1.2, abs=0.02)
    jitter = [(0.5 * k, 0.2 * (-1) ** k) for k in range(1, 12)] + [(6.0, 0.0)]
    assert wake_band_width(full, [(0.0, 0.0)] + jitter, 3.0) == pytest.approx(1.2, abs=0.03)
    # a wider band ahead of x = 3 would change the width at the wake point (x = 3)
    full.cell_data["damage"][(np.abs(c[:, 1]) < 1.0) & (c[:, 0] > 3.2)] = 0.8
    assert wake_band_width(full, path, across=3.0) == pytest.approx(1.2, abs=0.02)
    assert wake_band_width(full, path, across=3.0, fraction=0.9) == pytest.approx(2.0, abs=0.02)

    half = structured(50, 25, (0.0, 10.0), (0.0, 5.0))  # the upper half (symmetry y = 0)
    c = half.centroids()
    half.cell_data["damage"] = np.where((c[:, 1] < 0.6) & (c[:, 0] < 6.0), 0.8, 0.05)
    assert wake_band_width(half, path, 3.0, mirror=True) == pytest.approx(1.2, abs=0.02)
    assert wake_band_width(half, [(0.0, 0.0)], 3.0) is None


# --------------------------------------------------------------------------- tracker

SPEED = 0.5  # mm/s


def _synthetic_damage(pts, t):
    """A crack along y = 0 from x = 1 whose tip (d = d_cri) is at x = 1 + SPEED (t - 2)
    from t = 2, with a process zone d = 0.6 d_cri 0.4 mm ahead; d = 0 before t = 1."""
    front = 1.0 + SPEED * (t - 2.0)
    on = (np.abs(pts[:, 1]) < 0.25) & (pts[:, 0] >= 1.0)
    d = np.where(on & (pts[:, 0] <= front + 0.4) & (t >= 1.0), 0.6 * D_CRI, 0.0)
    return np.where(on & (pts[:, 0] <= front), D_CRI, d)


def _run_tracker(pts, comm, times):
    vol = np.full(len(pts), 0.04 * 2.0)  # 0.2 x 0.2 mm cells, 2 mm thick
    sites = {"notch": lambda p: np.hypot(p[:, 0] - 1.0, p[:, 1]) < 1.0}
    tr = CrackTracker(pts, vol, D_CRI, comm, origin=(1.0, 0.0), sites=sites,
                      diffusivity=PAPER_DIFFUSIVITY)
    for k, t in enumerate(times):
        tr.update(t, 0.1 * t, _synthetic_damage(pts, t), np.full(len(pts), 3.0))
    return tr


def test_tracker_on_a_synthetic_crack_and_on_split_points():
    pts = grid()
    times = np.linspace(0.0, 22.0, 45)  # the tip reaches the edge x = 10 at t = 20
    tr = _run_tracker(pts, MPI.COMM_SELF, times)
    s = tr.summary()
    # initiation: the process zone (0.6 d_cri) reaches x = 1 at t = 1.2, i.e. at the step
    # t = 1.5 (u = 0.15), at x = 1, y = -0.2 (the lowest x, then y, of the tie)
    assert s["initiation_site"] == "notch"
    assert s["initiation_point"] == pytest.approx([1.0, -0.2])
    assert s["initiation_displacement"] == pytest.approx(0.15)
    L = np.asarray(tr.curve["crack_length"])
    # tip = the last grid column x <= front, on y = -0.2 (the tie of +-0.2)
    front = np.floor((1.0 + SPEED * (times - 2.0)) / 0.2 + 1e-9) * 0.2
    expected = np.where(times >= 2.0, np.hypot(np.minimum(front, 10.0) - 1.0, 0.2), 0.0)
    assert L == pytest.approx(expected, abs=1e-12)
    assert np.isnan(tr.curve["tip_x"][0]) and tr.curve["tip_x"][-1] == pytest.approx(10.0)
    assert s["crack_length_mm"] == pytest.approx(math.hypot(9.0, 0.2))
    assert s["crack_speed_mm_s"] == pytest.approx(SPEED, rel=0.03)
    assert s["transport_length_mm"] == pytest.approx(PAPER_DIFFUSIVITY / SPEED, rel=0.03)
    # dissipation: 3 MPa x final damage x volume, growing
    d_end = _synthetic_damage(pts, times[-1])
    assert s["dissipated_energy_mJ"] == pytest.approx(3.0 * 0.08 * d_end.sum(), rel=1e-12)
    assert np.all(np.diff(tr.curve["dissipation"]) >= 0)
    assert s["dissipated_energy_mJ"] > 0
    # the path: origin first, then tips in order
    path = tr.path()
    assert path[0] == pytest.approx([1.0, 0.0]) and path[-1] == pytest.approx([10.0, -0.2])

    # the same points dealt out over the ranks (every rank holds some, interleaved)
    mine = np.arange(len(pts)) % WORLD.size == WORLD.rank
    split = _run_tracker(pts[mine], WORLD, times)
    for key in ("tip_x", "tip_y", "crack_length"):
        assert np.array_equal(np.asarray(split.curve[key]), np.asarray(tr.curve[key]),
                              equal_nan=True), key
    assert split.curve["dissipation"] == pytest.approx(tr.curve["dissipation"], rel=1e-13)
    s2 = split.summary()
    for key in ("initiation_site", "initiation_point", "crack_speed_mm_s", "crack_length_mm"):
        assert s2[key] == s[key], key


def test_tracker_without_a_crack():
    pts = grid(10, 4)
    tr = CrackTracker(pts, np.ones(len(pts)), D_CRI, MPI.COMM_SELF, diffusivity=0.2)
    for t in (1.0, 2.0):
        row = tr.update(t, t, np.full(len(pts), 0.3 * D_CRI))
    assert math.isnan(row["tip_x"]) and row["crack_length"] == 0.0 and row["dissipation"] == 0
    s = tr.summary(structured(10, 4, (0.0, 10.0), (-2.0, 2.0)))
    assert s["initiation_site"] is None and s["initiation_point"] is None
    assert s["crack_speed_mm_s"] is None and s["transport_length_mm"] is None
    assert s["wake_band_width_mm"] is None and s["crack_origin"] is None


# --------------------------------------------------------------------------- finite elements

RATE, STRETCH, STEPS = 0.01, 2.5, 30  # test_coupled's undrained block, stretched to d > 0.5


def _block(comm):
    from clot_fenicsx.boundary import Displacement
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.parameters import preset
    from clot_fenicsx.simulation import CoupledProblem

    msh, tags, groups = tagged_rectangle(comm, 1.0, 1.0, 2, 2)
    conditions = [Displacement("left", 0), Displacement("bottom", 1),
                  Displacement("right", 0, rate=RATE)]
    return CoupledProblem(msh, tags, groups, ClotModel(preset("middle")), conditions,
                          prefix="block2d_", thickness=1.0)


def test_block_dissipation_matches_material_point():
    from clot_fenicsx.material_point import run_uniaxial
    from clot_fenicsx.parameters import preset
    from clot_fenicsx.simulation import Simulation, TimeStepping

    pb = _block(WORLD)
    monitor = CrackMonitor(pb, D_CRI, sites={"right half": lambda p: p[:, 0] > 0.5})
    t_end = (STRETCH - 1.0) / RATE
    Simulation(pb, TimeStepping(t_end=t_end, dt=t_end / STEPS),
               on_step=lambda sim, rec: monitor(rec.t, rec.displacement)).run()
    D = np.asarray(monitor.tracker.curve["dissipation"])
    ref = run_uniaxial(preset("middle"), "undrained", RATE, STRETCH, steps=STEPS)
    D_ref = np.cumsum(ref["D_dam"][1:]) * 1.0  # x area (1 mm^2) x thickness (1 mm)
    print(f"dissipation: FE {D[-1]:.10e} mJ, material point {D_ref[-1]:.10e} mJ, "
          f"final d {ref['d'][-1]:.4f}")
    assert len(D) == STEPS and ref["d"][-1] > 0.5 and D_ref[-1] > 1e-3  # damage did grow
    assert np.all(D >= 0) and np.all(np.diff(D) >= 0) and D[-1] > 2.0 * D[STEPS // 2]
    assert D == pytest.approx(D_ref, rel=1e-6, abs=1e-9 * D_ref[-1])
    s = monitor.summary()
    assert s["dissipated_energy_mJ"] == pytest.approx(D_ref[-1], rel=1e-6)
    # initiation: the first step with d >= 0.5 d_cri; d is uniform (up to round-off), so the
    # point is the tie's smallest x, then y, on any number of ranks: in the left half
    k = int(np.argmax(ref["d"] >= 0.5 * D_CRI))
    assert k > 0 and abs(ref["d"][k] - 0.5 * D_CRI) > 1e-3  # not a close call
    assert s["initiation_displacement"] == pytest.approx(ref["lam"][k] - 1.0, rel=1e-9)
    pts = np.vstack(WORLD.allgather(monitor.tracker.points))
    first = pts[np.lexsort((pts[:, 1], pts[:, 0]))[0]]
    assert s["initiation_point"] == pytest.approx(first, abs=1e-14)
    assert s["initiation_site"] == "other"
    # no point reaches 0.9 d_cri: no crack
    assert s["crack_length_mm"] == 0.0 and s["crack_speed_mm_s"] is None
    pb.solver.destroy()


def test_monitor_points_on_one_and_two_ranks():
    monitors = [CrackMonitor(_block(c), D_CRI, origin=(0.0, 0.5)) for c in (WORLD,
                                                                            MPI.COMM_SELF)]
    volumes = [WORLD.allreduce(float(m.tracker.volume.sum())) if i == 0
               else float(m.tracker.volume.sum()) for i, m in enumerate(monitors)]
    assert volumes == pytest.approx([1.0, 1.0], rel=1e-13)
    rows = []
    for m in monitors:
        tr = m.tracker
        for t in (1.0, 2.0):  # a band along y = 0.5 growing from x = 0 at 0.3 mm/s
            p = tr.points
            d = np.where((np.abs(p[:, 1] - 0.5) < 0.2) & (p[:, 0] < 0.3 * t), D_CRI, 0.0)
            row = tr.update(t, t, d, 1.0 + p[:, 0])
        rows.append((row, tr.summary()))
    (row_w, s_w), (row_s, s_s) = rows
    assert row_w["crack_length"] > 0.2 and row_w["dissipation"] > 0
    assert row_w["tip_x"] == row_s["tip_x"] and row_w["tip_y"] == row_s["tip_y"]
    assert row_w["dissipation"] == pytest.approx(row_s["dissipation"], rel=1e-13)
    assert s_w["initiation_point"] == s_s["initiation_point"]


# The whole-case measures on the quick plate run to separation are checked in
# tests/test_fracture.py (test_quick_plate_separates), which runs that case once.
