"""A demo stopped by SIGTERM and continued (``clot_fenicsx.studies.resume``, the demo
command's ``--resume``) gives what the uninterrupted demo gives, on 1 and 2 ranks.

Two short cases of the quick plate (h_min 0.3 mm, load steps of 0.05 mm to u = 0.4 and 1.6 mm,
the second with a snapshot at u = 1.2 mm and damage growing, so with cut steps): the study is
stopped by SIGTERM during the second case (after its step at u = 1.3 mm, past the snapshot),
then resumed in the same folder: the first
case is read back from its record (not solved again), the second continues from its
checkpoint, and both curves, the snapshot's damage and the summary's numbers equal those of
the uninterrupted study to the curve files' 10 digits. A record of other case options is
refused naming what differs, and a study started afresh in the folder removes the records
and checkpoints of the earlier run.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal

import numpy as np
import pytest
from mpi4py import MPI

from clot_fenicsx.checkpoint import CheckpointError, CheckpointPolicy, Interrupted
from clot_fenicsx.studies import plate_hole
from clot_fenicsx.studies.common import Study
from clot_fenicsx.studies.resume import RECORD

WORLD = MPI.COMM_WORLD
SIGNAL_ONLY = CheckpointPolicy(every_steps=None, every_minutes=None, on_signal=True)


def _killing(setup, u_kill):
    """``setup`` with a probe column that sends SIGTERM to rank 0's process once the load
    point has passed ``u_kill`` (mm; the column itself is 0)."""
    def wrapped(specimen, model):
        s = setup(specimen, model)
        fired = []

        def kill(problem, t):
            if t * plate_hole.RATE >= u_kill - 1e-12 and not fired:
                fired.append(t)
                if WORLD.rank == 0:
                    os.kill(os.getpid(), signal.SIGTERM)
            return 0.0

        s.probes = {**s.probes, "kill": kill}
        return s
    return wrapped


def _cases(u_kill=np.inf):
    cfg = plate_hole.settings(True)
    cfg["softening_control"] = True
    base = plate_hole._case("a", "a", None, 0.3, cfg["cd"], cfg)
    base = dataclasses.replace(base, du=0.05, du_max=0.05, every=0, stop_drop=None,
                               setup=_killing(base.setup, u_kill))
    return (dataclasses.replace(base, u_end=0.4),
            dataclasses.replace(base, name="b", label="b", u_end=1.6, snapshots=(1.2,)))


def _study(folder, **options):
    study = Study("resume-test", "t", folder, quick=True, **options)
    study.progress, study.separate, study.linear_solver = None, False, None
    return study


@pytest.mark.ci_lane("chroot")
def test_stopped_demo_resumes_to_the_uninterrupted_results(mpi_tmp_path):
    a, b = _cases()
    ref = _study(mpi_tmp_path / "ref", resume=False)
    ref_results = [ref.run(a), ref.run(b)]
    ref_summary = ref.write()
    assert ref_results[1].curve["d_max"][-1] > 0.0  # damage has started: internal state

    out = mpi_tmp_path / "stopped"
    stopped = _study(out, resume=False)
    stopped.checkpoint = SIGNAL_ONLY
    stopped.run(a)
    with pytest.raises(Interrupted):
        stopped.run(_cases(u_kill=1.3)[1])
    assert (out / "cases" / "a" / RECORD).is_file()
    assert not (out / "cases" / "b" / RECORD).exists()
    assert (out / "cases" / "b" / "checkpoint" / "meta.json").is_file()
    history_a = (out / "cases" / "a" / "history.csv").stat().st_mtime_ns

    resumed = _study(out, resume=True)
    resumed.checkpoint = SIGNAL_ONLY
    results = [resumed.run(a), resumed.run(b)]
    summary = resumed.write()
    # the first case was read back, not solved again
    assert (out / "cases" / "a" / "history.csv").stat().st_mtime_ns == history_a
    assert results[0].specimen is not None and results[0].steps == 8
    for r, q in zip(ref_results, results):
        assert r.steps == q.steps and r.status == q.status
        for key in ("u", "F", "d_max", "crack_length", "dissipation"):
            assert np.allclose(q.curve[key], r.curve[key], rtol=1e-9, atol=1e-12), key
    s_ref, s = ref_results[1].snapshots[0], results[1].snapshots[0]
    assert s.displacement == pytest.approx(s_ref.displacement)
    assert np.allclose(s.cell_data["damage"], s_ref.cell_data["damage"], rtol=1e-9, atol=1e-12)
    for name in ("a", "b"):
        c_ref, c = ref_summary["cases"][name], summary["cases"][name]
        assert c["peak_force_N"] == pytest.approx(c_ref["peak_force_N"], rel=1e-9)
        assert c["max_damage"] == pytest.approx(c_ref["max_damage"], rel=1e-9, abs=1e-12)
    assert summary["resumed"] is True and ref_summary["resumed"] is False
    # the times count the kept work of the first launch too
    assert summary["cases"]["b"]["wall_time_s"] > 0.0
    assert summary["wall_time_s"] >= summary["cases"]["a"]["wall_time_s"]
    if WORLD.rank == 0:
        on_disk = json.loads((out / "summary.json").read_text())
        assert on_disk["cases"]["b"]["steps"] == ref_results[1].steps > 32  # cut steps

    # a record of other case options is refused, naming what differs
    other = dataclasses.replace(a, petsc_options={"snes_max_it": 9})
    with pytest.raises(CheckpointError, match="case_options"):
        _study(out, resume=True).run(other)
    # a study started afresh in the folder removes the earlier run's records and checkpoints
    _study(out, resume=False)
    assert not (out / "cases" / "a" / RECORD).exists()
    assert not (out / "cases" / "b" / "checkpoint").exists()
