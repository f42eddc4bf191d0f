"""The single-edge specimen's measures (``clot_fenicsx.studies.sent_measures``) on synthetic
curves and fields with known answers: the force at a displacement between steps, the crack
length at load levels (and a level the run did not reach), the crack tip of a snapshot's step
(the notch tip before a crack), the pore pressure of largest magnitude near the tip, and the
share of the radial Darcy flux that points to the tip for converging, diverging and
tangential flow, also when the specimen is displaced rigidly."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from helpers import structured_snapshot

from clot_fenicsx.studies.sent_measures import (
    crack_at_levels,
    flow_towards_tip,
    force_at,
    tip_point,
    tip_pressure,
)

NOTCH_TIP = (12.0, 0.0)


def _result():
    u = np.array([1.0, 2.0, 4.0, 6.0])
    nan = float("nan")
    curve = {"u": u, "F": np.array([0.1, 0.2, 0.3, 0.1]),
             "crack_length": np.array([0.0, 0.0, 1.5, 8.0]),
             "tip_x": np.array([nan, nan, 13.5, 20.0]), "tip_y": np.array([nan, nan, 0.0, 0.1])}
    return SimpleNamespace(curve=curve,
                           specimen=SimpleNamespace(dimensions=SimpleNamespace(crack_tip=NOTCH_TIP)))


def _snapshot(displacement, shift=(0.0, 0.0)):
    s = structured_snapshot(40, 40, (8.0, 18.0), (-5.0, 5.0))  # 0.25 mm grid
    s.displacement = displacement
    s.point_data["u"] = np.tile(np.asarray(shift, dtype=float), (len(s.points), 1))
    return s


def test_force_and_crack_length_at_levels():
    r = _result()
    assert force_at(r, 0.5) == pytest.approx(0.05)  # from rest
    assert force_at(r, 3.0) == pytest.approx(0.25)
    at = crack_at_levels(r, (2.0, 3.0, 7.0))
    assert [a["u_mm"] for a in at] == [2.0, 4.0, 6.0]
    assert [a["crack_length_mm"] for a in at] == [0.0, 1.5, 8.0]
    assert [a["reached"] for a in at] == [True, True, False]


def test_tip_point_and_tip_pressure():
    r = _result()
    before = _snapshot(2.0)
    tip, cracked = tip_point(r, before)
    assert tip == pytest.approx(NOTCH_TIP) and cracked is False
    s = _snapshot(4.0)
    tip, cracked = tip_point(r, s)
    assert tip == pytest.approx([13.5, 0.0]) and cracked is True
    # suction growing towards the tip: -1 kPa there, and a larger value 3 mm away (outside)
    dist = np.linalg.norm(s.points - tip, axis=1)
    s.point_data["p"] = -1e-3 * np.exp(-dist) + np.where(dist > 2.9, -5e-3, 0.0)
    t = tip_pressure(r, s, radius=1.0)
    assert t["p_kPa"] == pytest.approx(-1.0) and t["abs_p_kPa"] == pytest.approx(1.0)
    assert t["cracked"] is True and t["tip"] == pytest.approx([13.5, 0.0])


@pytest.mark.parametrize("shift", [(0.0, 0.0), (1.3, 7.0)])
def test_flow_towards_tip(shift):
    r = _result()
    s = _snapshot(4.0, shift)
    tip = np.array([13.5, 0.0])
    x = s.centroids()  # reference centroids; the rigid shift moves the tip alike
    towards = tip - x
    s.cell_data["darcy_velocity"] = 1e-3 * towards  # converging on the tip
    f = flow_towards_tip(r, s, radius=2.0)
    n_cells = int(np.sum((np.linalg.norm(towards, axis=1) < 2.0)))
    assert f["share_towards_tip"] == pytest.approx(1.0) and f["cells"] == n_cells
    assert f["max_speed_um_s"] == pytest.approx(2.0, rel=0.1)
    s.cell_data["darcy_velocity"] = -1e-3 * towards  # diverging
    assert flow_towards_tip(r, s)["share_towards_tip"] == pytest.approx(0.0)
    # converging on the left half, diverging on the right: no net direction
    sign = np.where(x[:, 0] < tip[0], 1.0, -1.0)[:, None]
    s.cell_data["darcy_velocity"] = 1e-3 * sign * towards
    assert flow_towards_tip(r, s)["share_towards_tip"] == pytest.approx(0.5, abs=0.05)
    # circling the tip: no radial flux at all
    s.cell_data["darcy_velocity"] = 1e-3 * np.column_stack([-towards[:, 1], towards[:, 0]])
    assert flow_towards_tip(r, s)["radial_fraction"] < 1e-12
    s.cell_data["darcy_velocity"] = 1e-3 * towards
    assert flow_towards_tip(r, s)["radial_fraction"] == pytest.approx(1.0)
