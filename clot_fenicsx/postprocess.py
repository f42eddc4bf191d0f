r"""Post-processing of force-displacement curves and of damage fields (numpy only).

Curves
    :func:`peak` gives the maximum force and the **critical displacement** u_c, the displacement
    at which the force is largest (the paper's definition, Sec. 4.3), and says whether the
    maximum was actually passed (the force fell after it) or is just the last point computed.

Fields
    A :class:`FieldSnapshot` is a triangle mesh (reference coordinates, mm) with vertex data
    (P1: u, p, Ybar) and cell data (DG0: damage, void ratio, ...), gathered on one rank (see
    :func:`clot_fenicsx.field_plots.gather_snapshot`); it can be saved to / loaded from ``.npz``.
    On it:

    * :func:`band_profile`: width of the region d > ``threshold`` x max(d on the line) along a
      straight line across the band (the full width at ``threshold`` of the maximum);
    * :func:`band_region`: the region d > ``threshold`` x max(d) (optionally within a window):
      its area, its principal axes (area-weighted second moments of the cell centroids), its
      length along the major axis, and the mean width = area / length;
    * :func:`crack_angle`: the deflection of a crack from its initial direction, from the cells
      with d > ``threshold`` x max(d) ahead of the crack tip: the major principal axis of their
      area-weighted second moment *about the tip* (a least-squares line through the tip), and,
      as a second estimate, the direction from the tip to their centroid.

Everything here is plain numpy on arrays, so it is tested on synthetic fields
(``tests/test_postprocess.py``) and works the same on a serial or a gathered parallel result.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "BandProfile",
    "BandRegion",
    "CrackPath",
    "FieldSnapshot",
    "Peak",
    "band_connects",
    "band_profile",
    "band_region",
    "crack_angle",
    "peak",
    "refined_peak",
]


# --------------------------------------------------------------------------- curves

@dataclass(frozen=True)
class Peak:
    """Maximum of a force-displacement curve.

    Attributes:
        force: the largest force (N), with its sign.
        displacement: critical displacement u_c (mm), the displacement at the largest force.
        index: its index in the curve.
        passed: True if the force fell by at least ``min_drop`` (relative) after the maximum,
            i.e. the curve has a genuine interior maximum; False if the maximum is (close to)
            the last point computed (the run stopped before the peak or right at it).
        drop: relative drop after the maximum, (|F_max| - |F_last|) / |F_max|.
        last_displacement: displacement of the last point of the curve (mm).
    """

    force: float
    displacement: float
    index: int
    passed: bool
    drop: float
    last_displacement: float

    def as_dict(self) -> dict:
        return asdict(self)


def peak(displacement, force, min_drop: float = 0.002) -> Peak:
    """Maximum of |force| along a curve and the displacement where it occurs.

    ``min_drop``: relative drop of |F| after the maximum that counts as having passed it.
    Raises ValueError for empty or mismatched arrays.
    """
    u = np.asarray(displacement, dtype=float).ravel()
    f = np.asarray(force, dtype=float).ravel()
    if u.size == 0 or u.size != f.size:
        raise ValueError(f"peak: need equal, non-empty arrays (got {u.size} and {f.size})")
    ok = np.isfinite(f) & np.isfinite(u)
    if not ok.any():
        raise ValueError("peak: no finite force values")
    a = np.where(ok, np.abs(f), -np.inf)
    i = int(np.argmax(a))
    fmax = float(a[i])
    last = int(np.flatnonzero(ok)[-1])
    drop = (fmax - float(a[last])) / fmax if fmax > 0 else 0.0
    return Peak(force=float(f[i]), displacement=float(u[i]), index=i,
                passed=bool(i < last and drop >= min_drop), drop=float(drop),
                last_displacement=float(u[last]))


def refined_peak(displacement, force) -> tuple[float, float]:
    """(displacement, |force|) of the maximum of |force| resolved finer than the load steps:
    the vertex of the parabola through the discrete maximum and its two neighbours (any
    spacing). The discrete maximum where it is the first or last point, or where the three
    points do not bend down."""
    u = np.asarray(displacement, dtype=float).ravel()
    a = np.abs(np.asarray(force, dtype=float).ravel())
    pk = peak(u, a)
    i = pk.index
    if i == 0 or i >= len(u) - 1 or not np.all(np.isfinite(a[i - 1:i + 2])):
        return pk.displacement, abs(pk.force)
    x, y = u[i - 1:i + 2], a[i - 1:i + 2]
    c2, c1, c0 = np.polyfit(x - x[1], y, 2)
    if not c2 < 0:
        return pk.displacement, abs(pk.force)
    s = -c1 / (2.0 * c2)
    s = float(np.clip(s, x[0] - x[1], x[2] - x[1]))
    return float(x[1] + s), float(c0 + c1 * s + c2 * s * s)


# --------------------------------------------------------------------------- fields

@dataclass
class FieldSnapshot:
    """A 2D triangle mesh with vertex and cell data (all on one rank).

    Attributes:
        points: (N, 2) reference (undeformed) vertex coordinates, mm.
        cells: (M, 3) vertex indices of the triangles.
        point_data: name -> (N,) or (N, k) vertex values (e.g. "u" (N, 2) mm, "p" MPa).
        cell_data: name -> (M,) or (M, k) cell values (e.g. "damage", "void_ratio").
        time: s; displacement: load-point displacement, mm; label: free text.
    """

    points: np.ndarray
    cells: np.ndarray
    point_data: dict = field(default_factory=dict)
    cell_data: dict = field(default_factory=dict)
    time: float = 0.0
    displacement: float = 0.0
    label: str = ""

    def __post_init__(self):
        self.points = np.asarray(self.points, dtype=float)[:, :2]
        self.cells = np.asarray(self.cells, dtype=np.int64).reshape(-1, 3)
        for name, v in self.point_data.items():
            if len(v) != len(self.points):
                raise ValueError(f"point data {name!r}: {len(v)} values for "
                                 f"{len(self.points)} points")
        for name, v in self.cell_data.items():
            if len(v) != len(self.cells):
                raise ValueError(f"cell data {name!r}: {len(v)} values for "
                                 f"{len(self.cells)} cells")

    # ---- geometry
    @property
    def num_cells(self) -> int:
        return len(self.cells)

    def centroids(self) -> np.ndarray:
        return self.points[self.cells].mean(axis=1)

    def areas(self) -> np.ndarray:
        p = self.points[self.cells]
        a = p[:, 1] - p[:, 0]
        b = p[:, 2] - p[:, 0]
        return 0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0])

    def cell_sizes(self) -> np.ndarray:
        """Longest edge of every cell, mm."""
        p = self.points[self.cells]
        e = [np.linalg.norm(p[:, i] - p[:, j], axis=1) for i, j in ((0, 1), (1, 2), (2, 0))]
        return np.max(e, axis=0)

    def deformed_points(self, name: str = "u", scale: float = 1.0) -> np.ndarray:
        return self.points + scale * np.asarray(self.point_data[name])[:, :2]

    def locate(self, xy) -> np.ndarray:
        """Index of the cell containing each point (N, 2) (-1 outside the mesh)."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))[:, :2]
        p = self.points[self.cells]
        x0 = p[:, 0]
        e1 = p[:, 1] - x0
        e2 = p[:, 2] - x0
        det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
        lo = p.min(axis=1)
        hi = p.max(axis=1)
        tol = 1e-10 * max(1.0, float(np.ptp(self.points)))
        out = np.full(len(xy), -1, dtype=np.int64)
        for k, q in enumerate(xy):
            cand = np.flatnonzero(np.all(q >= lo - tol, axis=1) & np.all(q <= hi + tol, axis=1))
            if cand.size == 0:
                continue
            d = q - x0[cand]
            s = (d[:, 0] * e2[cand, 1] - d[:, 1] * e2[cand, 0]) / det[cand]
            t = (e1[cand, 0] * d[:, 1] - e1[cand, 1] * d[:, 0]) / det[cand]
            inside = (s >= -1e-9) & (t >= -1e-9) & (s + t <= 1 + 1e-9)
            if inside.any():
                out[k] = cand[np.argmax(inside)]
        return out

    def cell_values(self, name: str) -> np.ndarray:
        """Cell values of ``name``: cell data, or the mean of the vertex values."""
        if name in self.cell_data:
            return np.asarray(self.cell_data[name])
        if name in self.point_data:
            return np.asarray(self.point_data[name])[self.cells].mean(axis=1)
        known = sorted(self.cell_data) + sorted(self.point_data)
        raise KeyError(f"no field {name!r}; have {known}")

    # ---- storage
    def save(self, path) -> None:
        arrays = {"points": self.points, "cells": self.cells,
                  "meta": np.array([self.time, self.displacement])}
        arrays.update({f"point_{k}": np.asarray(v) for k, v in self.point_data.items()})
        arrays.update({f"cell_{k}": np.asarray(v) for k, v in self.cell_data.items()})
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(path, label=np.array(self.label), **arrays)

    @classmethod
    def load(cls, path) -> FieldSnapshot:
        with np.load(path) as z:
            pd = {k[6:]: z[k] for k in z.files if k.startswith("point_")}
            cd = {k[5:]: z[k] for k in z.files if k.startswith("cell_")}
            meta = z["meta"]
            return cls(z["points"], z["cells"], pd, cd, float(meta[0]), float(meta[1]),
                       str(z["label"]))


# --------------------------------------------------------------------------- damage band

@dataclass(frozen=True)
class BandProfile:
    """Band width along a line (see :func:`band_profile`). Lengths in mm."""

    width: float  # total length of the line where value > level
    level: float  # the threshold value used
    maximum: float  # max of the value along the line
    s_first: float  # arc length (from ``start``) of the first and last crossing
    s_last: float
    start: tuple
    end: tuple

    def as_dict(self) -> dict:
        return asdict(self)


def band_profile(snapshot: FieldSnapshot, name: str, start, end, threshold: float = 0.5,
                 reference: str = "line", samples: int = 801) -> BandProfile:
    """Width of the band {value > threshold x max} crossed by the segment start -> end.

    The field is sampled at ``samples`` equidistant points (cell values: piecewise constant);
    ``reference`` is "line" (max along the segment: the full width at ``threshold`` of the
    profile's maximum) or "global" (max over the whole snapshot). The width is the summed
    length of the sub-segments above the level (0 when the maximum is 0).
    """
    if reference not in ("line", "global"):
        raise ValueError(f"band_profile: reference = {reference!r}; allowed 'line', 'global'")
    a = np.asarray(start, dtype=float)[:2]
    b = np.asarray(end, dtype=float)[:2]
    length = float(np.linalg.norm(b - a))
    s = np.linspace(0.0, length, samples)
    xy = a + np.outer(s / length, b - a)
    cells = snapshot.locate(xy)
    vals = snapshot.cell_values(name)
    v = np.where(cells >= 0, vals[np.clip(cells, 0, None)], np.nan)
    vmax = float(np.nanmax(v)) if np.isfinite(v).any() else 0.0
    ref = vmax if reference == "line" else float(np.max(vals))
    level = threshold * ref
    if not ref > 0:
        return BandProfile(0.0, level, vmax, math.nan, math.nan, tuple(a), tuple(b))
    above = np.nan_to_num(v, nan=-np.inf) > level
    ds = length / (samples - 1)
    # each sample stands for a segment of length ds (half at both ends)
    weight = np.full(samples, ds)
    weight[[0, -1]] = 0.5 * ds
    idx = np.flatnonzero(above)
    return BandProfile(float(np.sum(weight[above])), level, vmax,
                       float(s[idx[0]]) if idx.size else math.nan,
                       float(s[idx[-1]]) if idx.size else math.nan, tuple(a), tuple(b))


@dataclass(frozen=True)
class BandRegion:
    """Geometry of the region {value > level} (see :func:`band_region`). mm, mm², degrees."""

    area: float
    length: float  # extent along the major principal axis (+ one mean cell size)
    width: float  # area / length: the mean width across the band
    angle: float  # direction of the major axis, degrees in (-90, 90] from +x
    centroid: tuple
    level: float
    maximum: float
    num_cells: int

    def as_dict(self) -> dict:
        return asdict(self)


def _window_mask(centres, window):
    if window is None:
        return np.ones(len(centres), dtype=bool)
    x0, x1, y0, y1 = window
    return ((centres[:, 0] >= x0) & (centres[:, 0] <= x1)
            & (centres[:, 1] >= y0) & (centres[:, 1] <= y1))


def band_region(snapshot: FieldSnapshot, name: str = "damage", threshold: float = 0.5,
                window=None) -> BandRegion:
    """The region where the cell value exceeds ``threshold`` x its maximum (within ``window``
    = (x_min, x_max, y_min, y_max) if given): area, centroid, principal direction, length
    along it and mean width = area / length.

    The length is the spread of the selected centroids along the major axis plus one mean
    cell size (a band one cell long has the length of a cell, not 0).
    """
    c = snapshot.centroids()
    a = snapshot.areas()
    v = snapshot.cell_values(name)
    inside = _window_mask(c, window)
    vmax = float(np.max(v[inside])) if inside.any() else 0.0
    level = threshold * vmax
    sel = inside & (v > level) if vmax > 0 else np.zeros_like(inside)
    n = int(sel.sum())
    if n == 0:
        return BandRegion(0.0, 0.0, 0.0, math.nan, (math.nan, math.nan), level, vmax, 0)
    w = a[sel]
    pts = c[sel]
    area = float(w.sum())
    centre = (w[:, None] * pts).sum(axis=0) / area
    d = pts - centre
    M = (w[:, None, None] * d[:, :, None] * d[:, None, :]).sum(axis=0) / area
    evals, evecs = np.linalg.eigh(M)
    major = evecs[:, np.argmax(evals)]
    proj = d @ major
    h = float(np.mean(snapshot.cell_sizes()[sel]))
    length = float(proj.max() - proj.min()) + h
    angle = math.degrees(math.atan2(major[1], major[0]))
    if angle <= -90.0:
        angle += 180.0
    elif angle > 90.0:
        angle -= 180.0
    return BandRegion(area, length, area / length, angle, (float(centre[0]), float(centre[1])),
                      level, vmax, n)


@dataclass(frozen=True)
class CrackPath:
    """Deflection of a crack from its initial direction (see :func:`crack_angle`).

    ``angle``: degrees, counter-clockwise from the initial crack direction (0: straight
    ahead); ``centroid_angle``: direction from the tip to the centroid of the damaged region,
    same convention; ``extent``: farthest damaged centroid ahead of the tip (mm).
    """

    angle: float
    centroid_angle: float
    extent: float
    area: float
    level: float
    num_cells: int
    tip: tuple
    direction: tuple

    def as_dict(self) -> dict:
        return asdict(self)


def crack_angle(snapshot: FieldSnapshot, tip, direction=(1.0, 0.0), name: str = "damage",
                threshold: float = 0.5, max_distance: float | None = None,
                reference: str = "local") -> CrackPath:
    """Crack deflection angle from the damage field ahead of a crack tip.

    Cells whose centroid lies ahead of ``tip`` (positive projection on ``direction``), within
    ``max_distance`` of it if given, and whose value exceeds ``threshold`` x max are selected;
    the max is taken over those cells ahead of the tip (``reference="local"``) or over the
    whole snapshot ("global"). Their area-weighted second moment about the tip gives the
    least-squares line through the tip; its angle from ``direction`` (counter-clockwise
    positive) is the deflection. NaN when no cell is selected.
    """
    if reference not in ("local", "global"):
        raise ValueError(f"crack_angle: reference = {reference!r}; allowed 'local', 'global'")
    tip = np.asarray(tip, dtype=float)[:2]
    e = np.asarray(direction, dtype=float)[:2]
    e = e / np.linalg.norm(e)
    n = np.array([-e[1], e[0]])
    c = snapshot.centroids() - tip
    a = snapshot.areas()
    v = snapshot.cell_values(name)
    ahead = c @ e > 0.0
    if max_distance is not None:
        ahead &= np.linalg.norm(c, axis=1) <= max_distance
    pool = ahead if reference == "local" else np.ones_like(ahead)
    vmax = float(np.max(v[pool])) if pool.any() else 0.0
    level = threshold * vmax
    sel = ahead & (v > level) if vmax > 0 else np.zeros_like(ahead)
    k = int(sel.sum())
    nan = CrackPath(math.nan, math.nan, 0.0, 0.0, level, 0, tuple(tip), tuple(e))
    if k == 0:
        return nan
    w = a[sel]
    d = c[sel]
    M = (w[:, None, None] * d[:, :, None] * d[:, None, :]).sum(axis=0)
    evals, evecs = np.linalg.eigh(M)
    axis = evecs[:, np.argmax(evals)]
    if axis @ e < 0:
        axis = -axis
    angle = math.degrees(math.atan2(axis @ n, axis @ e))
    g = (w[:, None] * d).sum(axis=0) / w.sum()
    centroid_angle = math.degrees(math.atan2(g @ n, g @ e))
    return CrackPath(angle, centroid_angle, float(np.max(d @ e)), float(w.sum()), level, k,
                     tuple(tip), tuple(e))


def band_connects(snapshot: FieldSnapshot, source, target, name: str = "damage",
                  threshold: float = 0.95) -> bool:
    """True if the cells with ``name`` >= ``threshold`` contain a chain of cells, each sharing a
    vertex with the next, from a cell touching ``source`` to a cell touching ``target``:
    ``source`` and ``target`` are predicates on (N, 2) reference vertex coordinates returning
    a boolean (N,) mask (e.g. the hole edge and the opposite free edge). This is the geometric
    half of "complete separation" (docs/fracture.md)."""
    cells = snapshot.cells
    on = np.asarray(snapshot.cell_data[name]).reshape(len(cells), -1)[:, 0] >= threshold
    if not on.any():
        return False
    sel = cells[on]
    src = np.asarray(source(snapshot.points), dtype=bool)
    tgt = np.asarray(target(snapshot.points), dtype=bool)
    # union-find over the vertices of the selected cells: vertices of one cell are joined
    parent = np.arange(len(snapshot.points))

    def find(i):
        root = i
        while parent[root] != root:
            root = parent[root]
        while parent[i] != root:
            parent[i], i = root, parent[i]
        return root

    for a, b, c in sel:
        ra, rb, rc = find(a), find(b), find(c)
        parent[rb] = ra
        parent[find(rc)] = ra
    used = np.unique(sel)
    roots_src = {find(v) for v in used if src[v]}
    return any(find(v) in roots_src for v in used if tgt[v])
