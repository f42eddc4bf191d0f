r"""Loading through the softening branch (docs/fracture.md): the quick plate with a hole
(coarsest quick mesh, h_min = 0.3 mm, 4292 DOFs) with the softening control is loaded
past its force maximum to complete separation, without a solver failure. Before the cures
of docs/fracture.md the same case stopped at 71 % of the peak (the residual jumped each time
a point broke; the compaction barrier of damaged material was only C1 at J = 1; the chains
of breaking points locked; the residual solid's tangent vanished in the opened crack).
The quick double-edge specimen (tension and shear, u_y/u_x = 0.5) is loaded to separation
between its two notch tips too."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from mpi4py import MPI

from clot_fenicsx.driver import run_case
from clot_fenicsx.studies import plate_hole

WORLD = MPI.COMM_WORLD


#: load-point displacement (mm) at which the quick plate separates with the damage-increment
#: limit 0.1, the nonlocal source capped at twice the breaking excess, broken points
#: draining into the crack (tau_drain), the convex residual solid (residual_convex), the
#: staggered passes starting on the last factors (stale_iterations = 2) and tau_d = 0.0125 s
#: x 0.5/1.2 (SOFTENING_CONTROL since 2026-12-25): measured 1.3814 on 1 and 2 ranks with
#: dolfinx 0.5, 79 steps, and 1.3821 with dolfinx 0.9 (78 steps, 2 ranks) (with the earlier
#: tau_d = 0.1 s: 1.8978 on 1 and 2 ranks with dolfinx 0.5, 1.8817 with dolfinx 0.9, 61
#: steps). The force falls below 5 % of the peak within a load
#: increment or two of ~0.005-0.016 mm, hence the tolerance of 0.02 mm (MUMPS on 2 ranks is
#: not bit-reproducible from run to run, and the post-peak path follows round-off there;
#: without the limit one 2-rank run stalled at 61 % of the peak)
U_SEPARATION = 1.381


@pytest.mark.ci_lane("chroot")
def test_quick_plate_separates(mpi_tmp_path):
    """The quick plate is loaded through its softening branch until complete separation
    (force below 5 % of the peak and a band of d >= 0.95 d_cri from the hole to the outer
    edge), at the same load-point displacement on 1 and 2 ranks."""
    cfg = plate_hole.settings(True)
    cfg["softening_control"] = True
    case = plate_hole._case("separation", "h_min = 0.3 mm", None, 0.3, cfg["cd"], cfg)
    case = dataclasses.replace(case, stop_drop=None, stop_at_separation=True, u_end=3.0,
                               max_cutbacks=12, every=0, snapshot_peak=False,
                               damage_increment=0.1, petsc_options={"snes_max_it": 15})
    result = run_case(case, mpi_tmp_path, WORLD, prefix="fracture_")
    F, u, d = result.curve["F"], result.curve["u"], result.curve["d_max"]
    i = int(np.argmax(F))
    print(f"peak {F[i]:.4f} N at u = {u[i]:.3f} mm; last F = {F[-1]:.4f} N "
          f"({F[-1] / F[i]:.3f} of the peak) at u = {u[-1]:.4f} mm, {result.steps} steps, "
          f"status {result.status}: {result.failure}")
    assert result.status == "separated", result.failure
    summary = result.summary()
    assert summary["separated"] is True and summary["crack_band_connected"] is True
    assert F[-1] < 0.05 * F[i] and summary["force_end_over_max"] < 0.05
    assert 0.15 < F[i] < 0.18  # the quick plate's peak (quarter, N): 0.1577
    assert abs(u[-1] - U_SEPARATION) < 0.02  # mm, 1 and 2 ranks, dolfinx 0.5 and 0.9
    assert np.all(np.diff(d) >= 0.0) and d[-1] > 0.99 * case.params.d_cri
    # crack measures (clot_fenicsx.crack): the crack starts at the hole at the peak and
    # runs along the ligament (7.5 mm) at y ~ 0 to the outer edge
    s, c = summary, result.curve
    assert s["initiation_site"] == "hole" and s["crack_origin"] == [2.5, 0.0]
    # d reaches 0.5 d_cri at the force maximum: measured 1.2822 mm against u_c 1.2777 mm on 2
    # ranks (with tau_d = 0.1 s, before 2026-12-25, 1.331 against 1.370: the viscous damage
    # lagged behind the load)
    assert abs(s["initiation_displacement"] - u[i]) < 0.02 * u[i]
    x, y = s["initiation_point"]
    assert math.hypot(x, y) < 3.0 and abs(y) < 0.5
    L = c["crack_length"]
    # the tip: the broken point furthest from the origin, at the outer edge x = 10 mm once
    # separated (measured L = 7.61 mm: the band end at (10, ~1) mm)
    assert np.all(np.diff(L) >= 0) and 7.3 < L[-1] < 7.8
    tips = np.isfinite(c["tip_x"])
    assert c["tip_x"][-1] > 9.7 and np.all(np.abs(c["tip_y"][tips]) < 1.5)
    assert np.median(np.abs(c["tip_y"][tips])) < 0.5  # along the ligament y = 0
    assert s["crack_speed_mm_s"] > 1.2  # faster than the load point (1.2 mm/s)
    assert s["transport_length_mm"] == pytest.approx(0.2 / s["crack_speed_mm_s"])
    # dissipated energy (integral of Y dd): positive and never decreasing
    D = c["dissipation"]
    assert D[0] == 0.0 and D[-1] > 0.0 and np.all(np.diff(D) >= 0.0)
    assert s["dissipated_energy_mJ"] == D[-1]
    # the wake band (full width, mirrored quarter) is a few l = 0.6 mm wide
    assert 0.6 < s["wake_band_width_mm"] < 3.0


def _run(limit, out):
    cfg = plate_hole.settings(True)
    cfg["softening_control"] = True
    case = plate_hole._case(f"dd_{limit:g}", "h_min = 0.3 mm", None, 0.3, cfg["cd"], cfg)
    case = dataclasses.replace(case, stop_drop=0.5, u_end=3.0, max_cutbacks=12, every=0,
                               petsc_options={"snes_max_it": 15}, damage_increment=limit)
    r = run_case(case, out, WORLD, prefix="fracture_dd_")
    assert r.status == "stopped after the peak", r.failure
    return r.curve["u"], r.curve["F"]


def _u_at_drop(u, F, fraction):
    """Displacement where the force first falls to ``fraction`` of its maximum after it."""
    i = int(np.argmax(F))
    j = i + int(np.nonzero(F[i:] < fraction * F[i])[0][0])
    return u[j - 1] + (fraction * F[i] - F[j - 1]) * (u[j] - u[j - 1]) / (F[j] - F[j - 1])


@pytest.mark.ci_lane("host")
@pytest.mark.skip_in_parallel
def test_damage_increment_limit_converges(mpi_tmp_path):
    """Time-step control by the damage increment per step (TimeStepping.damage_increment):
    halving the limit from 0.1 to 0.05 changes the force at the displacement of the 50 %
    post-peak force drop by less than 2 % and the peak force by less than 1 % (measured:
    0.1 % and 0.4 %; without a limit the peak is 1.7 % below the converged value)."""
    u1, F1 = _run(0.1, mpi_tmp_path / "a")
    u2, F2 = _run(0.05, mpi_tmp_path / "b")
    u50 = _u_at_drop(u1, F1, 0.5)
    F_half = 0.5 * F1.max()
    assert abs(np.interp(u50, u2, F2) / F_half - 1.0) < 0.02
    assert abs(F2.max() / F1.max() - 1.0) < 0.01
    assert abs(_u_at_drop(u2, F2, 0.5) - u50) < 0.01  # mm
    assert len(u2) > len(u1)  # the smaller limit takes more steps


def test_damage_increment_must_be_a_fraction():
    from clot_fenicsx.simulation import TimeStepping

    for bad in (0.0, -0.1, 1.5):
        with pytest.raises(ValueError, match="damage_increment"):
            TimeStepping(t_end=1.0, dt=0.1, damage_increment=bad)
    assert TimeStepping(t_end=1.0, dt=0.1, damage_increment=0.05).damage_increment == 0.05


#: the quick double-edge specimen at u_y/u_x = 0.5 loaded to separation (``to_separation``,
#: this specimen's tau_d = 0.3 s, ``mixed_mode.TAU_D_FACTOR``): measured with dolfinx 0.5,
#: separated at u_x = 9.2915 mm serially (186 steps, 182 s) and at the same displacement on
#: 2 ranks (186 steps, to 1e-12 mm); peak shear force 0.087612 N at u_x = 8.195 mm; the force
#: falls below 5 % there (4.9 %). With half that tau_d: 8.7572 mm, peak 0.086965 N at 8.133 mm
DOUBLE_EDGE_SEPARATION = 9.29


@pytest.mark.ci_lane("host")
def test_double_edge_separates(mpi_tmp_path):
    """The double-edge specimen in tension and shear (u_y/u_x = 0.5, Figs. 24-27) is loaded
    through its softening branch until complete separation: the shear force below 5 % of
    its maximum and a band of d >= 0.95 d_cri from one notch tip to the other. The damage
    starts at a notch tip before the force maximum, and the band runs the whole ligament."""
    from clot_fenicsx.studies import mixed_mode
    from clot_fenicsx.studies.common import to_separation

    cfg = mixed_mode.settings(True)
    case = to_separation(mixed_mode._case("ratio_0.5", "u_y/u_x = 0.5", 0.5, cfg))
    case = dataclasses.replace(case, every=0)
    result = run_case(case, mpi_tmp_path, WORLD, prefix="fracture_de_")
    F, u, d = result.curve["F"], result.curve["u"], result.curve["d_max"]
    i = int(np.argmax(F))
    print(f"peak {F[i]:.6f} N at u_x = {u[i]:.4f} mm; last F/F_max {F[-1] / F[i]:.4f} at "
          f"u_x = {u[-1]:.4f} mm, {result.steps} steps, status {result.status}")
    assert result.status == "separated", result.failure
    s = result.summary()
    assert s["separated"] is True and s["crack_band_connected"] is True
    assert F[-1] < 0.05 * F[i]
    assert F[i] == pytest.approx(0.08761, rel=0.01) and u[i] == pytest.approx(8.195, rel=0.02)
    assert abs(u[-1] - DOUBLE_EDGE_SEPARATION) < 0.1  # mm, 1 and 2 ranks
    # the damage starts at a notch tip, (5, 0) or (15, 0) mm, before the maximum
    x, y = s["initiation_point"]
    assert min(math.hypot(x - 5.0, y), math.hypot(x - 15.0, y)) < 0.5
    assert s["initiation_displacement"] < u[i]
    # the broken band spans the 10 mm ligament between the tips
    assert 9.5 < s["crack_length_mm"] < 10.5
    assert np.all(np.diff(d) >= 0.0) and d[-1] > 0.99 * case.params.d_cri
    D = result.curve["dissipation"]
    assert D[-1] > 0.0 and np.all(np.diff(D) >= 0.0)
