"""Measures of the single-edge cracked specimen's fields and curves (Figs. 14-18): where the
damage is, the crack at given load levels, the pore pressure and the fluid at its tip, and
the direction of the fluid's flow there.

Each takes a :class:`~clot_fenicsx.cases.CaseResult` of the specimen (its dimensions, its
curve with the crack measures of :mod:`clot_fenicsx.crack`) and, where fields are needed, a
:class:`~clot_fenicsx.postprocess.FieldSnapshot` of it. Positions are in the reference
configuration unless stated. Pure functions of gathered data (rank 0 or every rank alike).
"""

from __future__ import annotations

import numpy as np

from ..postprocess import crack_angle

__all__ = ["crack_at_levels", "crack_measures", "damage_location", "flow_towards_tip",
           "fluid_at_tip", "force_at", "pin_window", "tip_point", "tip_pressure"]


def crack_measures(result, snapshot=None) -> dict:
    """Angle, extent and area of the damaged region (d > 0.5 d_max) within 10 mm of the notch
    tip at ``snapshot`` (default: the peak's, else the last)."""
    s = snapshot or result.peak_snapshot or result.last_snapshot
    d = result.specimen.dimensions
    if s is None:
        return {}
    # cells within 10 mm of the tip: the ligament ahead of it, not the pin-bearing zones
    c = crack_angle(s, d.crack_tip, (1.0, 0.0), threshold=0.5, max_distance=10.0)
    return {"snapshot": s.label, "crack_angle_deg": c.angle, "damage_extent_mm": c.extent,
            "damaged_area_mm2": c.area}


def damage_location(result, snapshot) -> dict:
    """Where the damage is largest: overall, near the notch tip (3 mm) and near the pin holes
    (within one pin diameter of a hole centre)."""
    d = result.specimen.dimensions
    c = snapshot.centroids()
    v = snapshot.cell_values("damage")
    near_tip = np.hypot(c[:, 0] - d.crack_tip[0], c[:, 1] - d.crack_tip[1]) < 3.0
    near_pins = np.zeros(len(c), dtype=bool)
    for centre in (d.load_hole_centre, d.fixture_hole_centre):
        near_pins |= np.hypot(c[:, 0] - centre[0], c[:, 1] - centre[1]) < 3.0 * d.pin_radius
    i = int(np.argmax(v))
    return {"snapshot": snapshot.label, "d_max": float(v[i]), "x": float(c[i, 0]),
            "y": float(c[i, 1]), "d_notch": float(v[near_tip].max(initial=0.0)),
            "d_grips": float(v[near_pins].max(initial=0.0))}


def fluid_at_tip(result, snapshot, radius: float = 1.0) -> dict:
    """Largest fluid fraction within ``radius`` of the crack tip at ``snapshot``
    (:func:`tip_point`: the notch tip before a crack), and its excess over the specimen's
    median (the uniform initial value is 1 - n_0S)."""
    tip, _ = tip_point(result, snapshot)
    c = snapshot.centroids()
    n_f = snapshot.cell_values("fluid_fraction")
    near = np.hypot(c[:, 0] - tip[0], c[:, 1] - tip[1]) < radius
    top = float(n_f[near].max()) if near.any() else float("nan")
    return {"snapshot": snapshot.label, "tip_max": top, "median": float(np.median(n_f)),
            "excess": top - float(np.median(n_f))}


def pin_window(snapshot, result, half=6.0):
    """A window around the (deformed) notch tip of a snapshot."""
    d = result.specimen.dimensions
    tip = np.asarray(d.crack_tip)
    if "u" in snapshot.point_data:
        i = int(np.argmin(np.linalg.norm(snapshot.points - tip, axis=1)))
        tip = tip + snapshot.point_data["u"][i]
    return (tip[0] - 4.0, tip[0] + 2 * half - 4.0, tip[1] - half, tip[1] + half)


def force_at(result, u: float) -> float:
    """The force at load-point displacement ``u`` (linear between the accepted steps; the
    curve starts at rest, F = 0 at u = 0)."""
    us = np.concatenate([[0.0], result.curve["u"]])
    fs = np.concatenate([[0.0], result.curve["F"]])
    return float(np.interp(u, us, fs))


def crack_at_levels(result, levels) -> list[dict]:
    """The crack length at the first accepted step at or beyond each load level (mm);
    ``reached`` False where the run ended before the level (its last step is given)."""
    c = result.curve
    out = []
    for level in levels:
        at = np.nonzero(c["u"] >= level * (1 - 1e-9))[0]
        i = int(at[0]) if len(at) else len(c["u"]) - 1
        out.append({"level_mm": float(level), "u_mm": float(c["u"][i]),
                    "crack_length_mm": float(c["crack_length"][i]), "reached": bool(len(at))})
    return out


def tip_point(result, snapshot) -> tuple[np.ndarray, bool]:
    """The crack tip at the step of ``snapshot`` (reference coordinates): the tracked tip
    (the curve's tip_x, tip_y), or the notch tip while no point is broken (then False)."""
    c = result.curve
    i = int(np.argmin(np.abs(c["u"] - snapshot.displacement)))
    x, y = c["tip_x"][i], c["tip_y"][i]
    if np.isfinite(x) and np.isfinite(y):
        return np.array([x, y], dtype=float), True
    return np.asarray(result.specimen.dimensions.crack_tip, dtype=float), False


def tip_pressure(result, snapshot, radius: float = 1.0) -> dict:
    """The pore pressure of largest magnitude at the vertices within ``radius`` (mm,
    reference) of the crack tip at ``snapshot`` (:func:`tip_point`), in kPa."""
    tip, cracked = tip_point(result, snapshot)
    p = np.asarray(snapshot.point_data["p"])
    near = np.linalg.norm(snapshot.points - tip, axis=1) < radius
    value = float("nan")
    if near.any():
        value = float(p[near][int(np.argmax(np.abs(p[near])))])
    return {"snapshot": snapshot.label, "u_mm": float(snapshot.displacement),
            "tip": tip.tolist(), "cracked": cracked, "p_kPa": 1e3 * value,
            "abs_p_kPa": abs(1e3 * value)}


def flow_towards_tip(result, snapshot, radius: float = 2.0) -> dict:
    """Which way the fluid flows around the crack tip at ``snapshot``: of the Darcy
    velocity's components along the lines to the tip (current configuration; cells whose
    deformed centroid lies within ``radius`` mm of the deformed tip), the share of their
    magnitudes that points towards the tip (1: all flow converges on the tip, 0.5: none
    net), and the radial components' share of the speeds (``radial_fraction``)."""
    tip, cracked = tip_point(result, snapshot)
    u = np.asarray(snapshot.point_data["u"])[:, :2]
    i = int(np.argmin(np.linalg.norm(snapshot.points - tip, axis=1)))
    tip_now = tip + u[i]
    x = (snapshot.points + u)[snapshot.cells].mean(axis=1)
    w = np.asarray(snapshot.cell_data["darcy_velocity"])[:, :2]
    r = tip_now - x
    dist = np.linalg.norm(r, axis=1)
    near = (dist < radius) & (dist > 1e-9)
    radial = np.einsum("ij,ij->i", w[near], r[near] / dist[near, None])
    total = float(np.abs(radial).sum())
    speed = np.linalg.norm(w[near], axis=1)
    share = float(np.clip(radial, 0.0, None).sum() / total) if total > 0 else float("nan")
    return {"snapshot": snapshot.label, "u_mm": float(snapshot.displacement),
            "tip": tip.tolist(), "cracked": cracked, "cells": int(near.sum()),
            "share_towards_tip": share,
            # how much of the flow is radial at all (0: it circles the tip)
            "radial_fraction": total / float(speed.sum()) if speed.sum() > 0 else float("nan"),
            "max_speed_um_s": 1e3 * float(np.linalg.norm(w[near], axis=1).max(initial=0.0))}
