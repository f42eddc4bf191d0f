r"""Loading through the softening branch (docs/fracture.md): the quick plate with a hole
(coarsest quick mesh, h_min = 0.3 mm, 4292 DOFs) with the fracture regularisation is loaded
past its force maximum until the force has fallen below 15 % of it, without a solver failure.
Before the cures of docs/fracture.md the same case stopped at 71 % of the peak (the residual
jumped each time a point broke; the compaction barrier of damaged material was only C1 at
J = 1; the chains of breaking points locked)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from mpi4py import MPI

from clot_fenicsx.studies import plate_hole
from clot_fenicsx.studies.common import run_case

WORLD = MPI.COMM_WORLD


# Serial only: on 2 ranks the same run once went to 15 % of the peak in the same 76 steps as
# serially, and once (in a full suite run) stopped at 65 % with the last solves stalling at
# |R| ~ 1e-6, i.e. the post-peak path on 2 ranks is not yet reproducible (docs/fracture.md).
@pytest.mark.skip_in_parallel
def test_quick_plate_softens_to_15_percent(mpi_tmp_path):
    cfg = plate_hole.settings(True)
    cfg["regularise"] = True
    case = plate_hole._case("softening", "h_min = 0.3 mm", None, 0.3, cfg["cd"], cfg)
    case = dataclasses.replace(case, stop_drop=0.85, u_end=3.0, max_cutbacks=12, every=0,
                               petsc_options={"snes_max_it": 15})
    result = run_case(case, mpi_tmp_path, WORLD, prefix="fracture_")
    F, u, d = result.curve["F"], result.curve["u"], result.curve["d_max"]
    i = int(np.argmax(F))
    print(f"peak {F[i]:.4f} N at u = {u[i]:.3f} mm; last F = {F[-1]:.4f} N "
          f"({F[-1] / F[i]:.3f} of the peak) at u = {u[-1]:.3f} mm, {result.steps} steps, "
          f"status {result.status}: {result.failure}; band connected: "
          f"{result.meta.get('crack_band_connected')}")
    assert result.status == "stopped after the peak", result.failure
    assert F[-1] < 0.15 * F[i] and u[-1] > u[i]
    assert 0.15 < F[i] < 0.18  # the quick plate's peak (quarter, N): 0.1633
    assert np.all(np.diff(d) >= 0.0) and d[-1] > 0.99 * case.params.d_cri
    summary = result.summary()
    assert summary["force_end_over_max"] < 0.15
    # the separation measures are there and consistent: not separated above 5 % of the peak
    assert summary["separated"] is False and isinstance(summary["crack_band_connected"], bool)


def _run(limit, out):
    cfg = plate_hole.settings(True)
    cfg["regularise"] = True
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
