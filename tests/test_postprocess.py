"""Post-processing of curves and damage fields (``clot_fenicsx.postprocess``) on synthetic
data with known answers, and the gathering of fields to rank 0
(``clot_fenicsx.field_plots.SnapshotProbe``) on 1 and 2 ranks.

* peak force / critical displacement of a curve with an interior maximum, of a monotonic
  curve (maximum not passed), of a negative (compressive or shear) force; the maximum
  between the load steps: exact on a parabola sampled unevenly, within 5 % of the step on
  u exp(-u/4), the discrete maximum at an end;
* band width of a Gaussian damage band exp(-(y/s)^2) on a structured mesh: the profile across
  the band and the region d > 0.5 d_max (area / length) give the full width at half maximum
  2 s sqrt(ln 2) to within a cell;
* crack angle of an inclined band ahead of a tip: the principal-axis angle is the band's
  inclination for +30, 0 and -20 degrees, for a crack running in +x and in -x;
* a FieldSnapshot survives save/load; ``locate`` finds the containing triangle;
* SnapshotProbe gathers a P1 and a DG0 field and the mesh to rank 0: the same vertex count,
  cell count, total area and field values on any number of ranks (run under mpirun -n 2 too).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from helpers import structured_snapshot
from mpi4py import MPI

from clot_fenicsx.postprocess import (
    FieldSnapshot,
    band_connects,
    band_profile,
    band_region,
    crack_angle,
    peak,
    refined_peak,
)


def structured(nx=80, ny=80, x=(0.0, 10.0), y=(-5.0, 5.0)) -> FieldSnapshot:
    return structured_snapshot(nx, ny, x, y)


# --------------------------------------------------------------------------- curves

def test_peak_interior_maximum():
    u = np.linspace(0.0, 10.0, 101)
    f = u * np.exp(-u / 4.0)  # maximum at u = 4
    pk = peak(u, f)
    assert pk.displacement == pytest.approx(4.0)
    assert pk.force == pytest.approx(4.0 * math.exp(-1.0))
    assert pk.passed and pk.drop > 0.1
    assert pk.last_displacement == 10.0


def test_peak_not_passed_on_a_rising_curve():
    u = np.linspace(0.0, 2.0, 11)
    pk = peak(u, 3.0 * u)
    assert not pk.passed and pk.index == 10 and pk.drop == 0.0


def test_peak_of_a_negative_force_and_nan():
    u = np.linspace(0.0, 4.0, 9)
    f = -np.sin(u * math.pi / 4.0)  # minimum -1 at u = 2
    f[-1] = np.nan
    pk = peak(u, f)
    assert pk.force == pytest.approx(-1.0) and pk.displacement == pytest.approx(2.0)
    assert pk.passed


def test_refined_peak_between_the_steps():
    u = np.array([0.0, 0.5, 1.1, 1.4, 2.0, 2.75, 3.0])  # uneven steps
    f = 0.2 - 0.03 * (u - 1.23) ** 2
    uc, fmax = refined_peak(u, f)
    assert uc == pytest.approx(1.23, abs=1e-12) and fmax == pytest.approx(0.2, abs=1e-14)
    uc, fmax = refined_peak(u, -f)  # a negative force: the magnitude
    assert uc == pytest.approx(1.23, abs=1e-12) and fmax == pytest.approx(0.2, abs=1e-14)
    u = np.arange(0.0, 10.0, 0.5) + 0.1  # steps of 0.5 missing the maximum at u = 4
    uc, fmax = refined_peak(u, u * np.exp(-u / 4.0))
    assert abs(uc - 4.0) < 0.025 and fmax == pytest.approx(4.0 * math.exp(-1.0), rel=2e-4)
    assert fmax >= abs(peak(u, u * np.exp(-u / 4.0)).force)
    assert abs(peak(u, u * np.exp(-u / 4.0)).displacement - 4.0) == pytest.approx(0.1)
    # the maximum at the last point (not passed): no parabola
    u = np.linspace(0.0, 2.0, 11)
    assert refined_peak(u, 3.0 * u) == (2.0, 6.0)


def test_peak_rejects_bad_input():
    with pytest.raises(ValueError):
        peak([], [])
    with pytest.raises(ValueError):
        peak([0.0, 1.0], [1.0])


# --------------------------------------------------------------------------- band width

@pytest.mark.parametrize("s", [0.6, 1.2])
def test_band_width_of_a_gaussian_band(s):
    snap = structured()
    c = snap.centroids()
    snap.cell_data["damage"] = 0.8 * np.exp(-(c[:, 1] / s) ** 2)
    fwhm = 2.0 * s * math.sqrt(math.log(2.0))
    h = 10.0 / 80
    prof = band_profile(snap, "damage", (5.0, -5.0), (5.0, 5.0), threshold=0.5)
    assert prof.width == pytest.approx(fwhm, abs=1.5 * h)
    assert prof.maximum == pytest.approx(0.8, rel=0.01)
    reg = band_region(snap, "damage", threshold=0.5)
    assert reg.width == pytest.approx(fwhm, abs=1.5 * h)
    assert abs(reg.angle) < 1.0  # the band runs along x
    assert reg.length == pytest.approx(10.0, abs=2 * h)
    # a window restricts the region (here to half the band's length)
    half = band_region(snap, "damage", threshold=0.5, window=(0.0, 5.0, -5.0, 5.0))
    assert half.area == pytest.approx(0.5 * reg.area, rel=0.05)


def test_band_width_grows_with_the_band():
    snap = structured(40, 40)
    c = snap.centroids()
    widths = []
    for s in (0.5, 1.0, 2.0):
        snap.cell_data["damage"] = np.exp(-(c[:, 1] / s) ** 2)
        widths.append(band_region(snap, "damage").width)
    assert widths[0] < widths[1] < widths[2]


def test_band_profile_of_zero_field():
    snap = structured(10, 10)
    snap.cell_data["damage"] = np.zeros(snap.num_cells)
    assert band_profile(snap, "damage", (5, -5), (5, 5)).width == 0.0
    assert band_region(snap, "damage").num_cells == 0


# --------------------------------------------------------------------------- crack angle

@pytest.mark.parametrize("angle", [30.0, 0.0, -20.0])
@pytest.mark.parametrize("direction", [+1, -1])
def test_crack_angle_of_an_inclined_band(angle, direction):
    snap = structured(100, 100, x=(0.0, 10.0), y=(-5.0, 5.0))
    tip = np.array([2.0 if direction > 0 else 8.0, 0.0])
    e = np.array([float(direction), 0.0])
    t = math.radians(angle)
    # band direction: the crack direction rotated by +angle (counter-clockwise)
    axis = np.array([e[0] * math.cos(t) - e[1] * math.sin(t),
                     e[0] * math.sin(t) + e[1] * math.cos(t)])
    normal = np.array([-axis[1], axis[0]])
    d = snap.centroids() - tip
    along = d @ axis
    across = d @ normal
    damage = np.exp(-(across / 0.3) ** 2) * np.exp(-np.clip(along - 4.0, 0, None) ** 2)
    damage[along < 0] = 0.0
    snap.cell_data["damage"] = damage
    c = crack_angle(snap, tip, e, threshold=0.5)
    assert c.angle == pytest.approx(angle, abs=1.5)
    assert c.centroid_angle == pytest.approx(angle, abs=3.0)
    # damage > 0.5 reaches along = 4 + sqrt(ln 2) on the band axis; extent is along e
    assert c.extent == pytest.approx((4.0 + math.sqrt(math.log(2.0))) * math.cos(t), abs=0.2)


def test_crack_angle_without_damage_is_nan():
    snap = structured(10, 10)
    snap.cell_data["damage"] = np.zeros(snap.num_cells)
    assert math.isnan(crack_angle(snap, (2.0, 0.0)).angle)


# --------------------------------------------------------------------------- snapshot

def test_snapshot_save_load_and_locate(tmp_path):
    snap = structured(8, 4)
    snap.point_data["p"] = snap.points[:, 0].copy()
    snap.point_data["u"] = np.zeros((len(snap.points), 2))
    snap.cell_data["damage"] = np.arange(snap.num_cells, dtype=float)
    snap.label, snap.time, snap.displacement = "u = 1 mm", 2.0, 1.0
    snap.save(tmp_path / "s.npz")
    back = FieldSnapshot.load(tmp_path / "s.npz")
    assert back.label == "u = 1 mm" and back.time == 2.0 and back.displacement == 1.0
    assert np.array_equal(back.cells, snap.cells)
    assert np.allclose(back.point_data["u"], 0.0)
    assert back.areas().sum() == pytest.approx(100.0)
    cells = back.locate([[1.0, 1.0], [20.0, 0.0]])
    assert cells[1] == -1
    p = back.points[back.cells[cells[0]]]
    assert p[:, 0].min() <= 1.0 <= p[:, 0].max() and p[:, 1].min() <= 1.0 <= p[:, 1].max()
    with pytest.raises(ValueError):
        FieldSnapshot(snap.points, snap.cells, cell_data={"d": np.zeros(3)})


def test_snapshot_probe_gathers_to_rank0():
    """The gathered snapshot is the same on 1 and on N ranks (owned cells only)."""
    from helpers import tagged_rectangle

    from clot_fenicsx.boundary import Displacement
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.field_plots import SnapshotProbe
    from clot_fenicsx.parameters import preset
    from clot_fenicsx.simulation import CoupledProblem

    comm = MPI.COMM_WORLD
    msh, tags, groups = tagged_rectangle(comm, 2.0, 1.0, 6, 3)
    pb = CoupledProblem(msh, tags, groups, ClotModel(preset("middle")),
                        [Displacement("left", 0), Displacement("bottom", 1),
                         Displacement("right", 0, rate=0.1)], prefix="probe_")
    # a known state: u = (0.1 x, 0), p = x + y, Ybar = 0
    W0, dofs_u = pb.W.sub(0).collapse()
    from dolfinx import fem
    fu = fem.Function(W0)
    fu.interpolate(lambda x: np.vstack([0.1 * x[0], 0.0 * x[1]]))
    W1, dofs_p = pb.W.sub(1).collapse()
    fp = fem.Function(W1)
    fp.interpolate(lambda x: x[0] + x[1])
    pb.w.x.array[np.asarray(dofs_u)] = fu.x.array
    pb.w.x.array[np.asarray(dofs_p)] = fp.x.array
    pb.w.x.scatter_forward()
    s = SnapshotProbe(pb).take(1.0, 0.2, "test")
    pb.solver.destroy()
    ok = True
    if comm.rank == 0:
        ok &= s.num_cells == 6 * 3 * 2 and len(s.points) == 7 * 4
        ok &= math.isclose(s.areas().sum(), 2.0, rel_tol=1e-12)
        ok &= np.allclose(s.point_data["p"], s.points[:, 0] + s.points[:, 1])
        ok &= np.allclose(s.point_data["u"][:, 0], 0.1 * s.points[:, 0])
        # J = 1.1 in every cell; void ratio J / n_0S - 1
        ok &= np.allclose(s.cell_data["J"], 1.1)
        ok &= np.allclose(s.cell_data["void_ratio"], 1.1 / 0.526 - 1.0)
        ok &= np.allclose(s.cell_data["damage"], 0.0)
    else:
        ok &= s is None
    assert comm.allreduce(bool(ok), op=MPI.LAND)


# --------------------------------------------------------------------------- separation

@pytest.mark.parametrize("length, gap, connected", [(10.0, None, True), (6.0, None, False),
                                                     (10.0, (4.0, 4.5), False)])
def test_band_connects_edge_to_edge(length, gap, connected):
    """A horizontal band of d = 1 from x = 0 towards x = 10 across a 10 x 10 mm field connects
    the left edge to the right edge only if it reaches it and has no gap; a band below the
    threshold never connects."""
    s = structured()
    c = s.centroids()
    d = np.where((np.abs(c[:, 1]) < 0.3) & (c[:, 0] < length), 1.0, 0.2)
    if gap is not None:
        d[(c[:, 0] > gap[0]) & (c[:, 0] < gap[1])] = 0.2
    s.cell_data["damage"] = d

    def left(p):
        return p[:, 0] < 1e-9

    def right(p):
        return p[:, 0] > 10.0 - 1e-9

    assert band_connects(s, left, right) is connected
    assert band_connects(s, left, right, threshold=1.5) is False
