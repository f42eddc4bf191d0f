"""Same numbers on dolfinx 0.5.2 and 0.9: this run's cross-version record (tests/cross_version.py)
is written to ``$CLOT_FENICSX_XVERSION_DIR`` (default ``<repo>/.cross-version``) and compared
with the record of every other dolfinx version found there (``scripts/chroot-lane.sh`` run on
its own puts the host lane's record beside its own; ``.ci/run``, whose lanes run side by side,
compares the two records after both lanes). Serial only: the record is a serial run.
"""

from __future__ import annotations

import json

import cross_version
import dolfinx
import numpy as np
import pytest

pytestmark = pytest.mark.skip_in_parallel


@pytest.fixture(scope="module")
def record():
    rec = cross_version.make_record()
    cross_version.write(rec, cross_version.record_path())
    return rec


def test_record_is_complete_and_sane(record):
    mp = record["material_point"]
    assert len(mp["lam"]) == 101 and mp["lam"][0] == 1.0 and mp["lam"][-1] == 2.0
    assert mp["P11"][0] == pytest.approx(0.0, abs=1e-12) and max(mp["P11"]) > 0
    tz = record["terzaghi"]
    assert all(0 < e < 0.02 for e in tz["p_error"]) and tz["first_step_error"][0] < 1e-3
    ns = record["notched_strip"]
    assert len(ns["force"]) == 6 and ns["u"] == pytest.approx([0.25 * k for k in range(1, 7)])
    assert ns["force"][0] > 0 and np.all(np.diff(ns["force"]) > 0)  # rising, before the peak
    on_disk = json.loads(cross_version.record_path().read_text())
    assert on_disk["versions"]["dolfinx"] == dolfinx.__version__
    assert cross_version.compare(on_disk, record) and all(
        rel == 0.0 for _, _, rel, _ in cross_version.compare(on_disk, record))


def test_compare_detects_a_difference(record):
    other = json.loads(json.dumps(record))
    other["material_point"]["P11"][50] *= 1 + 1e-7
    rows = {(g, n): rel for g, n, rel, _ in cross_version.compare(other, record)}
    assert 1e-8 < rows[("material_point", "P11")] < 1e-6
    _, ok = cross_version.report(cross_version.compare(other, record), "a", "b")
    assert not ok
    del other["terzaghi"]["U_h"]
    with pytest.raises(ValueError, match="terzaghi"):
        cross_version.compare(other, record)


def test_agrees_with_the_other_dolfinx_versions(record):
    mine = cross_version.record_path()
    others = [p for p in sorted(mine.parent.glob("dolfinx-*.json")) if p != mine]
    if not others:
        pytest.skip(f"no record of another dolfinx version in {mine.parent} "
                    "(.ci/run compares the lanes' records after both have run)")
    failures = []
    for path in others:
        theirs = json.loads(path.read_text())
        lines, ok = cross_version.report(
            cross_version.compare(record, theirs), f"dolfinx {dolfinx.__version__}",
            f"dolfinx {theirs['versions']['dolfinx']} ({path.name})")
        print("\n".join(lines))
        if not ok:
            failures.append("\n".join(lines))
    assert not failures, "\n".join(failures)
