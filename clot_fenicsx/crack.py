r"""Crack measures of a case, step by step and at its end (docs/fracture.md, "Measures").

A :class:`CrackMonitor`, built by :class:`clot_fenicsx.driver.CaseRun` and called
after every accepted step, reads the damage d at the owned quadrature points (reference
coordinates, mm); a :class:`CrackTracker` (numpy and MPI only) derives from it

* the **initiation**: the first step with max d >= ``INITIATION_FRACTION`` d_cri, the point of
  largest d then, the load-point displacement, and the first named site
  (``CaseSetup.sites``) whose predicate holds at that point ("other" when none does);
* the **crack tip** at every step: the point with d >= ``TIP_FRACTION`` d_cri furthest from
  the crack origin (``CaseSetup.origin``; else the initiation point), and the crack length,
  its distance from the origin (curve columns ``tip_x``, ``tip_y``, ``crack_length``; NaN,
  NaN, 0 before any point reaches the level);
* the **dissipated energy** (curve ``dissipation``, mJ = N mm), the cumulative sum of

      Delta D_n = thickness x sum_q w_q |det J_q| J (Y^fib + Y^m)(t_n) (d_n - d_{n-1})

  over the quadrature points q (reference weights w_q, Jacobian determinant of the reference
  cell map, deformation J, Y^i = -(1/J) dW^i/dd in MPa at the end of the step): the work of
  the damage forces -dW/dd per reference volume, the material-point driver's ``D_dam``;
* at the end, the **crack speed** (least-squares slope of the length against time between
  10 and 90 % of the final length), the **transport length** D / V_c and the **wake band
  width** (:func:`wake_band_width` on the last snapshot).

Scores within ``DAMAGE_TIE`` / ``DISTANCE_TIE`` of the largest tie, and ties go to the
smallest x, then y: a field equal up to round-off gives the same point on any number of
ranks. :func:`crack_tip`, :func:`site_label`, :func:`crack_speed`, :func:`path_point` and
:func:`wake_band_width` are plain numpy (``tests/test_crack.py``).
"""

from __future__ import annotations

import math

import numpy as np
from mpi4py import MPI

__all__ = [
    "DAMAGE_TIE",
    "DISTANCE_TIE",
    "INITIATION_FRACTION",
    "PAPER_DIFFUSIVITY",
    "SPEED_WINDOW",
    "TIP_FRACTION",
    "WAKE_FRACTION",
    "CrackMonitor",
    "CrackTracker",
    "crack_speed",
    "crack_tip",
    "path_point",
    "site_label",
    "wake_band_width",
]

#: Initiation: the first step with max d >= this fraction of d_cri.
INITIATION_FRACTION = 0.5
#: Crack tip: the point with d >= this fraction of d_cri furthest from the origin.
TIP_FRACTION = 0.9
#: Propagation stage of the crack speed: this range of the final crack length.
SPEED_WINDOW = (0.1, 0.9)
#: The wake band width is measured this fraction of the way from origin to tip.
WAKE_FRACTION = 0.5
#: Fluid diffusivity of the paper, D = 2e-7 m^2/s (mm^2/s): transport length D / V_c.
PAPER_DIFFUSIVITY = 0.2
#: Damage values (-) and distances (mm) closer than these to the largest tie.
DAMAGE_TIE = 1e-8
DISTANCE_TIE = 1e-9


# --------------------------------------------------------------------------- numpy helpers

def _best(score, points, mask, tol: float = 0.0, top: float | None = None):
    """Index of the largest ``score`` among ``mask``, or None. Scores within ``tol`` of the
    largest (or of ``top``, if given) tie; ties go to the smallest x, then y."""
    idx = np.flatnonzero(mask)
    if idx.size == 0:
        return None
    s = score[idx]
    best = idx[s >= (s.max() if top is None else top) - tol]
    if best.size == 0:
        return None
    order = np.lexsort((points[best, 1], points[best, 0]))
    return int(best[order[0]])


def crack_tip(points, damage, origin, level: float, zone=None):
    """The point with ``damage`` >= ``level`` furthest from ``origin``, and that distance.

    Parameters
    ----------
    points : (N, 2) array
        Reference coordinates (mm).
    damage : (N,) array
        Damage at the points.
    origin : (2,) sequence
        Crack origin (mm).
    level : float
        Damage level of the crack (``TIP_FRACTION`` d_cri in :class:`CrackMonitor`).
    zone : callable, optional
        Predicate on (N, 2) coordinates: only points where it holds can be the tip.

    Returns
    -------
    tip : (2,) array or None
        None if no point reaches ``level``.
    length : float
        Distance of the tip from ``origin`` (0 without a tip).
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    damage = np.asarray(damage, dtype=float).ravel()
    dist = np.hypot(points[:, 0] - origin[0], points[:, 1] - origin[1])
    mask = damage >= level
    if zone is not None:
        mask &= np.asarray(zone(points), dtype=bool)
    i = _best(dist, points, mask, DISTANCE_TIE)
    return (None, 0.0) if i is None else (points[i].copy(), float(dist[i]))


def site_label(point, sites: dict | None) -> str | None:
    """Name of the first site whose predicate holds at ``point`` ("other" when none does;
    None when ``point`` is None). ``sites``: name -> predicate on (N, 2) coordinates."""
    if point is None:
        return None
    xy = np.asarray(point, dtype=float).reshape(1, 2)
    for name, where in (sites or {}).items():
        if bool(np.asarray(where(xy), dtype=bool).ravel()[0]):
            return name
    return "other"


def crack_speed(time, length, window=SPEED_WINDOW) -> float | None:
    """Mean crack speed (mm/s): least-squares slope of ``length`` against ``time`` over the
    steps with window[0] L_f <= length <= window[1] L_f (L_f the final length). None if the
    crack did not propagate: L_f = 0, fewer than two steps (at distinct times) in the window,
    or a slope <= 0."""
    t = np.asarray(time, dtype=float).ravel()
    L = np.asarray(length, dtype=float).ravel()
    if L.size == 0 or not L[-1] > 0:
        return None
    sel = (L >= window[0] * L[-1]) & (L <= window[1] * L[-1])
    if sel.sum() < 2 or np.ptp(t[sel]) == 0:
        return None
    slope = float(np.polyfit(t[sel], L[sel], 1)[0])
    return slope if slope > 0 else None


def path_point(path, fraction: float, window: float = 0.25):
    """The point of the crack ``path`` (K, 2; origin first) at distance ``fraction`` x L from
    the origin (L: that of the last point; linear in the distance between the points, which
    never decreases along a tip history) and the unit direction of the chord between the
    points at (``fraction`` -/+ ``window``) L, which the tip's jitter across the band does
    not tilt. None if L = 0."""
    p = np.asarray(path, dtype=float).reshape(-1, 2)
    r = np.maximum.accumulate(np.hypot(p[:, 0] - p[0, 0], p[:, 1] - p[0, 1]))
    keep = np.concatenate([[True], np.diff(r) > 0])
    p, r = p[keep], r[keep]
    if not r[-1] > 0:
        return None

    def at(q):
        q = min(max(q, 0.0), r[-1])
        return np.array([np.interp(q, r, p[:, 0]), np.interp(q, r, p[:, 1])])

    chord = at((fraction + window) * r[-1]) - at((fraction - window) * r[-1])
    return at(fraction * r[-1]), chord / np.linalg.norm(chord)


def wake_band_width(snapshot, path, across: float, fraction: float = WAKE_FRACTION,
                    threshold: float = 0.5, mirror: bool = False) -> float | None:
    """Damage band width across the crack in its wake.

    Parameters
    ----------
    snapshot : clot_fenicsx.postprocess.FieldSnapshot
        The fields (cell data "damage"), usually the last state.
    path : (K, 2) array
        Crack path, origin first and the final tip last.
    across : float
        Half-length (mm) of the profile line, centred on the path, normal to it.
    fraction : float
        Where the line crosses the path (fraction of the final distance from the origin).
    threshold : float
        The band is d > ``threshold`` x max(d along the line) (``band_profile``).
    mirror : bool
        The crack runs on a symmetry line of the model (e.g. the quarter plate): the line
        leaves the mesh on one side, and the band width is twice the width measured.

    Returns
    -------
    float or None
        Width (mm); None if the path has no length.
    """
    from .postprocess import band_profile

    where = path_point(path, fraction)
    if where is None:
        return None
    centre, tangent = where
    normal = np.array([-tangent[1], tangent[0]])
    prof = band_profile(snapshot, "damage", centre - across * normal, centre + across * normal,
                        threshold, reference="line")
    return (2.0 if mirror else 1.0) * prof.width


# --------------------------------------------------------------------------- monitor

class CrackTracker:
    """The measures of :class:`CrackMonitor` on given points (plain numpy and MPI).

    Parameters
    ----------
    points : (N, 2) array
        Reference coordinates (mm) of this rank's points (owned only: each point on one rank).
    volume : (N,) array
        Their reference volume (mm^3: quadrature weight x |det J| x thickness).
    d_cri : float
        Damage bound of the parameter set.
    comm : mpi4py communicator
        The ranks that share the points.
    origin : (2,) sequence, optional
        Crack origin (mm); the initiation point when None.
    sites : dict, optional
        Name -> predicate on (N, 2) reference coordinates, for the initiation site.
    zone : callable, optional
        Predicate on (N, 2) coordinates: where the crack tip may lie (None: everywhere).
    diffusivity : float, optional
        Fluid diffusivity D (mm^2/s) of the transport length D / V_c (None: not computed).
    mirror : bool
        The crack runs on a symmetry line of the model (see :func:`wake_band_width`).
    across : float
        Half-length (mm) of the wake profile line.
    """

    columns = ("tip_x", "tip_y", "crack_length", "dissipation")

    def __init__(self, points, volume, d_cri: float, comm, origin=None,
                 sites: dict | None = None, zone=None, diffusivity: float | None = None,
                 mirror: bool = False, across: float = 5.0):
        self.points = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 2))
        self.volume = np.asarray(volume, dtype=float).ravel()
        self.comm = comm
        self.d_cri = float(d_cri)
        self.origin = None if origin is None else (float(origin[0]), float(origin[1]))
        self.sites = dict(sites or {})
        self.diffusivity = diffusivity
        self.mirror = bool(mirror)
        self.across = float(across)
        self._zone = (np.ones(len(self.points), dtype=bool) if zone is None
                      else np.asarray(zone(self.points), dtype=bool).ravel())
        self._d_prev = np.zeros(len(self.points))
        self.time, self.displacement, self.tips = [], [], []
        self.curve = {k: [] for k in self.columns}
        self.initiation = None  # (point, displacement, time) of the first step past the level

    def _select(self, score, mask, tol: float):
        """The global best point and its score, or (None, 0.0): the largest score, scores
        within ``tol`` of it tying (so that round-off does not decide), ties to the smallest
        x, then y. The same on every rank, however the points are distributed."""
        local = float(score[mask].max()) if mask.any() else -math.inf
        top = self.comm.allreduce(local, op=MPI.MAX)
        if top == -math.inf:
            return None, 0.0
        i = _best(score, self.points, mask, tol, top)
        mine = None if i is None else (float(self.points[i, 0]), float(self.points[i, 1]),
                                       float(score[i]))
        x, y, _ = min(c for c in self.comm.allgather(mine) if c is not None)
        return np.array([x, y]), top

    def _origin(self):
        if self.origin is None and self.initiation is not None:
            return tuple(self.initiation[0])
        return self.origin

    def update(self, t: float, displacement: float, d, force=None) -> dict:
        """Measures after an accepted step: ``d`` (N,) the damage at the points, ``force``
        (N,) J (Y^fib + Y^m) at the end of the step (MPa; None: no dissipation). Returns
        the curve row {tip_x, tip_y, crack_length, dissipation}. Collective."""
        d = np.asarray(d, dtype=float).ravel()
        if self.initiation is None:
            point, _ = self._select(d, d >= INITIATION_FRACTION * self.d_cri, DAMAGE_TIE)
            if point is not None:
                self.initiation = (point, float(displacement), float(t))
        origin = self._origin()
        tip, length = None, 0.0
        if origin is not None:
            dist = np.hypot(self.points[:, 0] - origin[0], self.points[:, 1] - origin[1])
            tip, length = self._select(dist, (d >= TIP_FRACTION * self.d_cri) & self._zone,
                                       DISTANCE_TIE)
        delta = d - self._d_prev
        work = np.zeros(len(d))
        if force is not None:
            grew = delta > 0  # 0 elsewhere, even where Y is not finite
            work[grew] = np.asarray(force, dtype=float).ravel()[grew] * delta[grew]
        increment = self.comm.allreduce(math.fsum(work * self.volume))
        self._d_prev = d.copy()
        total = (self.curve["dissipation"][-1] if self.time else 0.0) + increment
        row = {"tip_x": math.nan if tip is None else float(tip[0]),
               "tip_y": math.nan if tip is None else float(tip[1]),
               "crack_length": float(length), "dissipation": float(total)}
        self.time.append(float(t))
        self.displacement.append(float(displacement))
        self.tips.append(tip)
        for k, v in row.items():
            self.curve[k].append(v)
        return row

    def path(self) -> np.ndarray:
        """Crack path (K, 2): the origin, then the tip at each step at which it moved."""
        origin = self._origin()
        if origin is None:
            return np.zeros((0, 2))
        path = [np.asarray(origin, dtype=float)]
        for tip in self.tips:
            if tip is not None and not np.array_equal(tip, path[-1]):
                path.append(tip)
        return np.array(path)

    def summary(self, snapshot=None) -> dict:
        """The case's crack numbers (docs/fracture.md, "Measures"); ``snapshot``: the last
        state, for the wake band width. The same on every rank (``snapshot`` too)."""
        init = self.initiation
        length = self.curve["crack_length"][-1] if self.time else 0.0
        speed = crack_speed(self.time, self.curve["crack_length"])
        band = None
        if snapshot is not None and length > 0:
            band = wake_band_width(snapshot, self.path(), self.across, mirror=self.mirror)
        return {
            "initiation_site": site_label(None if init is None else init[0], self.sites),
            "initiation_point": None if init is None else [float(v) for v in init[0]],
            "initiation_displacement": None if init is None else init[1],
            "crack_origin": None if self.origin is None else list(self.origin),
            "crack_length_mm": float(length),
            "crack_speed_mm_s": speed,
            "diffusivity_mm2_s": self.diffusivity,
            "transport_length_mm": (self.diffusivity / speed
                                    if speed and self.diffusivity is not None else None),
            "dissipated_energy_mJ": self.curve["dissipation"][-1] if self.time else 0.0,
            "wake_band_width_mm": band,
        }


class CrackMonitor:
    """:class:`CrackTracker` on the owned quadrature points of a
    :class:`~clot_fenicsx.simulation.CoupledProblem` (collective over its mesh's ranks).

    Parameters
    ----------
    problem : CoupledProblem
        Its ``state.current["d"]`` and the fields are read after every accepted step.
    d_cri : float
        Damage bound of the parameter set.
    **options
        ``origin``, ``sites``, ``zone``, ``diffusivity``, ``mirror``, ``across`` of
        :class:`CrackTracker`.

    Call ``monitor(t, displacement)`` after every accepted step (returns the curve row,
    :attr:`columns`); :meth:`summary` gives the case's numbers at the end.
    """

    columns = CrackTracker.columns

    def __init__(self, problem, d_cri: float, **options):
        import ufl

        lay = problem.layout
        self._state = problem.state
        self._n = lay.num_owned_cells * lay.points_per_cell
        mesh = problem.mesh
        X = ufl.SpatialCoordinate(mesh)
        geo = lay.evaluator(ufl.as_vector([X[0], X[1], abs(ufl.JacobianDeterminant(mesh))]))
        geo = geo()[: self._n]
        volume = np.tile(lay.weights, lay.num_owned_cells) * geo[:, 2] * problem.thickness
        self.tracker = CrackTracker(geo[:, :2], volume, d_cri, mesh.comm, **options)
        self._force = None
        model, st = problem.model, problem.state
        if st is not None and "d" in st.current:
            f = problem.forms
            # d at its stored value (not d(Ybar, d_n) of the implicit forms: after the
            # commit that would add another viscous increment)
            s = model.material_state(f.F, f.Ybar, st.current, st.committed, dt=f.dt,
                                     implicit_damage=False)
            Y = model.damage_energy_release(s)
            if Y is not None:
                self._force = lay.evaluator(f.J * Y)

    def __call__(self, t: float, displacement: float) -> dict:
        """The curve row after an accepted step at time ``t`` (s), load ``displacement``
        (mm). Collective."""
        n = self._n
        if self._state is None or "d" not in self._state.current:
            d = np.zeros(n)
        else:
            d = self._state.get("d")[:n].reshape(n)
        force = None if self._force is None else self._force()[:n].reshape(n)
        return self.tracker.update(t, displacement, d, force)

    def summary(self, snapshot=None) -> dict:
        """:meth:`CrackTracker.summary`."""
        return self.tracker.summary(snapshot)
