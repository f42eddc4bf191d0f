r"""Loading through the softening branch (docs/fracture.md): the quick plate with a hole
(coarsest quick mesh, h_min = 0.3 mm, 4292 DOFs) with the fracture regularisation is loaded
past its force maximum until the force has fallen below 15 % of it, without a solver failure.
Before the cures of docs/fracture.md the same case stopped at 71 % of the peak (the residual
jumped each time a point broke; the compaction barrier of damaged material was only C1 at
J = 1; the chains of breaking points locked)."""

from __future__ import annotations

import dataclasses

import numpy as np
from mpi4py import MPI

from clot_fenicsx.studies import plate_hole
from clot_fenicsx.studies.common import run_case

WORLD = MPI.COMM_WORLD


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
