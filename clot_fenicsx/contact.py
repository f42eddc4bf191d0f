r"""Rigid frictionless pins in grip holes (paper Sec. 4: "The internal surfaces of the holes in
the specimens contact with the external surface of the grips, and a frictionless contact
between them is considered. The grips are modeled as rigid bodies.").

A :class:`RigidPin` is a rigid circle of radius R with centre

    c(t) = c0 + velocity * min(t, t_stop),        t_stop = target / |velocity|,

(so the pin travels ``target`` mm and then stops; ``velocity = (0, 0)`` is the fixture grip).
It is an extra residual term of :class:`~clot_fenicsx.simulation.CoupledProblem`
(``extra_terms=[pin]``) and may serve as its ``reaction=`` (force and displacement of the
history CSV). No Dirichlet condition is involved: the specimen is held by the pins alone.

Gap and contact pressure
------------------------
At a point X of the hole surface (current position x = X + u) the normal gap to the pin is

    g = |x - c| - R - (|X - c0| - R_hole),        n = (x - c) / |x - c|,

n pointing from the pin centre into the specimen. The bracket is the distance of the
*discrete* reference surface from the true circle: the mesh (3-node triangles) replaces the
hole by a polygon whose quadrature points lie up to R_hole (1 - cos(pi/N)) inside the circle
(0.2 % of R for N = 48 facets on the hole). Without the bracket a pin that fills the hole
would penetrate by that sag at t = 0 and press with ~ epsilon * sag at rest; with it, a pin
of the hole's radius touches the undeformed hole everywhere with g = 0 exactly, and a rigid
motion of pin and specimen together (translation, or rotation about the pin centre) leaves
g unchanged. ``R_hole`` is measured from the group's vertices (which lie on the circle; an
error is raised when they do not lie on one circle about ``centre``). R < R_hole leaves a
clearance: the pin travels R_hole - R before it touches.

The impenetrability condition g >= 0 is enforced by a penalty: the nominal contact pressure
(force per unit *reference* length of the hole, MPa)

    lambda_N = epsilon <-g>,       <a> = max(a, 0)  (Macaulay bracket),

acts on the specimen along +n (the pin pushes the surface out of itself). The term is the
variation of the penalty energy Pi_c = int epsilon/2 <-g>^2 dA_0 over the reference hole
surface (dA_0 = ds):

    R_c(u; v) = dPi_c[v] = -int lambda_N n . v ds(hole)       (delta g = n . v),

added to the momentum residual int P : Grad v dV - ... = 0. So at equilibrium the specimen
receives the traction +lambda_N n per reference area, and the Jacobian (``ufl.derivative`` of
the residual) is the symmetric penalty tangent, including the geometric part
lambda_N / |x - c| (I - n n) from the rotation of n. Integrating over the reference facet is a
choice, not an approximation: lambda_N is a nominal (first-Piola) pressure, and as epsilon
grows it tends to the Lagrange multiplier of g >= 0 whatever area it is measured on; only the
meaning of epsilon (per reference rather than current area) depends on the choice, and the
reference form is the exact variation of Pi_c (no d(da)/du terms). Frictionless: the traction
is along n, so it has no tangential part and no moment about the pin centre; the force of a
pin on the specimen passes through the pin's centre.

Smoothing
---------
The Macaulay bracket makes the residual only piecewise smooth: its tangent jumps from epsilon
to 0 where a point's gap changes sign. With a fitted pin the contact boundary lies near the
hole's equator, where the gap is flat in the direction of the pull (it changes at second
order), so Newton iterates flip the status of those points back and forth and stagnate.
Measured on the single-edge specimen with h_min = 0.085 mm and the full model (53k DOFs):
every solve of the first step failed with the plain bracket, down to dt = 3.7e-4 s after twelve
cut-backs, the residual's largest entries at the fixture hole's equator and the contact
length of that pin jumping between 13.5 and 16.8 mm over the iterations. The pressure law is
therefore rounded over |g| < delta (default; ``smoothing`` = s):

    lambda_N = epsilon <-g>                        for |g| >= delta,
    lambda_N = epsilon (delta - g)^2 / (4 delta)   for |g| < delta,
    delta = s E_ref / epsilon = s h / kappa        (default s = 0.01: 6e-5 mm for h = 0.6 mm),

C1 (the parabola meets the ramp with its slope at both ends), never below the plain penalty,
and the plain one outside the band; it is the variation of a C2 energy, so the Jacobian is
still exact. With it the same step converges: at dt = 1.5 s with no cut-back for the plain
model, after 3 cut-backs (dt = 0.19 s) with the demos' softening control. Its price: at
g = 0 the pressure is epsilon delta / 4 = s E_ref / 4 (a fitted pin at rest presses on its
hole with 0.25 % of E_ref until the hole has opened by about delta), and a pin with clearance
starts to push delta before it touches. On the quick single-edge specimen (same steps) the
force rises by 0.48 % at 0.031 mm of grip travel, 0.02 % at 0.25 mm and 2e-6 relative at 1 mm.
``smoothing = 0`` restores the plain bracket.

The tangent at g = 0 is epsilon / 2 (with ``smoothing = 0``: the switch is ``conditional(g <=
0, ...)``, so epsilon): a fitted pin at rest is a (bilateral) spring in the first Newton
iteration and the Jacobian is regular.

Penalty
-------
Default epsilon = kappa E_ref / h (MPa/mm), h = mean reference length of the hole's facets,
E_ref = :func:`reference_modulus` of the model (small-strain Young's modulus; give ``modulus``
or ``penalty`` to override). The penetration is then p / epsilon = (p / E_ref) h / kappa: a
fraction 1/kappa of an element size times the contact strain p / E_ref, i.e. an extra
compliance of relative size ~ h / (kappa R) next to that of the material around the hole.
Measured with the plain penalty (``smoothing = 0``, below; tests/test_contact.py; plate, R = 2
mm, h = 0.45 mm, E_ref = 2.9 MPa, pin travel 0.01 mm): kappa = 10 / 100 / 1000 give
penetrations at the quadrature points of 5.3e-5 / 5.6e-6 / 5.8e-7 mm (epsilon times
penetration, the peak pressure, stays at 3.5-3.8e-3 MPa) and forces 0.012686 / 0.012763 /
0.012770 N/mm: with kappa = 100 (default) the penetration is 0.06 % of the travel and the force
0.07 % below its epsilon -> infinity limit. At the P2 nodes the penetration stays ~1.5e-5 mm
whatever epsilon: the quadratic trace bulges between the two quadrature points of a facet (a
discretisation error, not a penalty one). Newton: the first step from rest needs 7-15
iterations (the active set is found), later steps 2-3 (neo-Hookean) with the extrapolated
predictor; kappa = 1e4 made the backtracking line search stagnate on the active-set changes, so
a larger penalty is not free. An augmented-Lagrangian update was not needed at this accuracy.

Rigid-body modes
----------------
A pin that fills its hole constrains both translations of the hole: a hole centre offset e
from the pin centre penetrates on the half circle facing the pin, and the penalty returns a
force epsilon (pi/2) R |e| (per unit thickness) opposite to e, the same in every direction.
Two fitted pins (fixture fixed, load pin moved in y with x held) thus fix the specimen's
translations and its rotation: no extra u_x condition is needed, and none is used for the
cracked specimen in the tests (their x forces vanish: each pin force passes through its pin's
centre, and both centres lie on x = W/2). With a clearance (R < R_hole) a pin holds nothing
until it touches: the specimen must then be held by something else (another pin in contact,
a Dirichlet condition).

Post-processing (collective): :meth:`RigidPin.force` (y force on the specimen, N/mm per unit
thickness, the load-grip reaction of the paper), :meth:`RigidPin.force_vector`,
:meth:`RigidPin.penetration` (max <-g> at the quadrature points or nodes of the hole, mm),
:meth:`RigidPin.contact_length` (reference length in contact, mm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

from . import compat
from .boundary import check_group

__all__ = ["DEFAULT_PENALTY_FACTOR", "DEFAULT_SMOOTHING", "RigidPin", "penalty_pressure",
           "reference_modulus"]

#: kappa in the default penalty epsilon = kappa E_ref / h.
DEFAULT_PENALTY_FACTOR = 100.0

#: s of the smoothed penalty: the law is rounded over |g| < delta = s E_ref / epsilon.
DEFAULT_SMOOTHING = 0.01

# relative difference of pin and hole radii below which the pin fills the hole (no clearance)
_FIT_TOL = 1e-9

# t_stop of a pin without target: no stop (a finite value, so that no inf enters the kernels)
_NEVER = 1e30


def penalty_pressure(g, epsilon, delta):
    """Nominal contact pressure (UFL) at the gap ``g``: epsilon <-g> for ``delta`` = 0, else
    the smoothed law epsilon (delta - g)^2 / (4 delta) for |g| < delta, the same ramp
    outside (module docstring, "Smoothing")."""
    if isinstance(delta, (int, float)) and delta == 0:
        return ufl.conditional(ufl.le(g, 0.0), -epsilon * g, 0.0)
    return ufl.conditional(
        ufl.le(g, -delta), -epsilon * g,
        ufl.conditional(ufl.lt(g, delta), epsilon * (delta - g) ** 2 / (4.0 * delta), 0.0))


def reference_modulus(model) -> float:
    """Small-strain Young's modulus E_ref (MPa) of ``model``, for the default penalty:
    E = mu_0 (3 lambda_0 + 2 mu_0) / (lambda_0 + mu_0) of the model's ``initial_moduli``
    (``constitutive.MaterialModel``: for a ``NeoHookeanSolid`` its mu and lambda; for a
    ``ClotModel`` the intact instantaneous drained skeleton, 0.0174 MPa for the "middle"
    preset). An order of magnitude is all the penalty needs."""
    mu, lm = model.initial_moduli()
    return mu * (3.0 * lm + 2.0 * mu) / (lm + mu)


@dataclass
class _Built:
    """The UFL objects of one pin on one CoupledForms (kept for post-processing)."""

    forms: object
    tags: tuple
    measure: object
    gap: object
    pressure: object
    normal: object
    penalty: float
    hole_radius: float
    mean_facet_length: float
    constants: dict = field(default_factory=dict)
    compiled: dict = field(default_factory=dict)


@dataclass(frozen=True)
class RigidPin:
    """A rigid frictionless circular pin in the hole ``group`` (see the module docstring).

    Attributes:
        group: boundary group(s) of the hole surface (a name or a tuple of names).
        centre: initial pin centre c0 (x, y), mm.
        radius: pin radius R, mm (<= the hole radius; equal: the pin fills the hole).
        velocity: pin velocity (vx, vy), mm/s; (0, 0) for the fixture grip.
        target: travel (mm) after which the pin stops; None: it never stops.
        penalty: epsilon, MPa/mm (nominal pressure per mm of penetration); None:
            ``penalty_factor * modulus / h`` with h the mean facet length of the hole.
        penalty_factor: kappa of the default penalty.
        modulus: E_ref (MPa) of the default penalty; None: :func:`reference_modulus` of the
            problem's model.
        hole_radius: radius of the hole, mm; None: measured from the group's vertices.
        quadrature_degree: of the contact integral; None: that of the problem's ``ds``.
        smoothing: s of the smoothed penalty (module docstring, "Smoothing"): the pressure
            law is rounded over gaps |g| < delta = s E_ref / epsilon; 0: the plain Macaulay
            bracket.
    """

    group: str | tuple
    centre: tuple
    radius: float
    velocity: tuple = (0.0, 0.0)
    target: float | None = None
    penalty: float | None = None
    penalty_factor: float = DEFAULT_PENALTY_FACTOR
    modulus: float | None = None
    hole_radius: float | None = None
    quadrature_degree: int | None = None
    smoothing: float = DEFAULT_SMOOTHING
    _built: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self):
        groups = (self.group,) if isinstance(self.group, str) else tuple(self.group)
        if not groups or not all(isinstance(g, str) for g in groups):
            raise ValueError(f"RigidPin: group = {self.group!r} must be a group name or a "
                             "tuple of names")
        object.__setattr__(self, "group", groups[0] if len(groups) == 1 else groups)
        for name in ("centre", "velocity"):
            value = tuple(float(c) for c in getattr(self, name))
            if len(value) != 2 or not all(math.isfinite(c) for c in value):
                raise ValueError(f"RigidPin on {self.group!r}: {name} = {getattr(self, name)!r}"
                                 " must be two finite numbers (mm, mm/s)")
            object.__setattr__(self, name, value)
        positive = {"radius": self.radius, "penalty": self.penalty,
                    "penalty_factor": self.penalty_factor, "modulus": self.modulus,
                    "hole_radius": self.hole_radius}
        for name, value in positive.items():
            if value is not None and not (math.isfinite(value) and value > 0):
                raise ValueError(f"RigidPin on {self.group!r}: {name} = {value!r} must be > 0")
        if self.target is not None and not (math.isfinite(self.target) and self.target >= 0):
            raise ValueError(f"RigidPin on {self.group!r}: target = {self.target!r} mm must "
                             "be >= 0 (a travel distance)")
        if self.hole_radius is not None and self.radius > self.hole_radius:
            raise ValueError(f"RigidPin on {self.group!r}: radius = {self.radius} mm exceeds "
                             f"hole_radius = {self.hole_radius} mm (interference fit)")
        if not (math.isfinite(self.smoothing) and 0.0 <= self.smoothing <= 1.0):
            raise ValueError(f"RigidPin on {self.group!r}: smoothing = {self.smoothing!r} must "
                             "be in [0, 1] (0: the plain penalty; default "
                             f"{DEFAULT_SMOOTHING})")
        if self.quadrature_degree is not None and self.quadrature_degree < 1:
            raise ValueError(f"RigidPin on {self.group!r}: quadrature_degree = "
                             f"{self.quadrature_degree} must be >= 1")

    # ------------------------------------------------------------------ kinematics of the pin
    @property
    def groups(self) -> tuple:
        return (self.group,) if isinstance(self.group, str) else tuple(self.group)

    @property
    def stop_time(self) -> float:
        """Time (s) at which the pin has travelled ``target`` (inf if it never stops)."""
        speed = math.hypot(*self.velocity)
        if self.target is None or speed == 0.0:
            return math.inf
        return self.target / speed

    def travel(self, t: float) -> tuple[float, float]:
        """Pin displacement c(t) - c0 (mm)."""
        s = min(float(t), self.stop_time)
        return (self.velocity[0] * s, self.velocity[1] * s)

    def displacement(self, t: float) -> float:
        """y displacement of the pin (mm): the grip displacement of the history CSV."""
        return self.travel(t)[1]

    # ------------------------------------------------------------------ forms
    def residual(self, forms) -> ufl.Form:
        """-int lambda_N n . v ds(hole): the contact term of the momentum residual."""
        b = self._build(forms)
        return -b.pressure * ufl.dot(b.normal, forms.v) * b.measure

    def gap(self, forms):
        """UFL expression of the gap g (mm) on ``forms`` (a CoupledForms)."""
        return self._build(forms).gap

    def penalty_value(self, problem) -> float:
        """The penalty epsilon (MPa/mm) in use on ``problem`` (a CoupledProblem or forms)."""
        return self._build(_forms_of(problem)).penalty

    def _build(self, forms) -> _Built:
        key = id(forms)
        b = self._built.get(key)
        if b is not None and b.forms is forms:
            return b
        mesh = forms.mesh
        if mesh.geometry.dim != 2:
            raise ValueError(f"RigidPin on {self.group!r}: a {mesh.geometry.dim}D mesh; pins "
                             "are circles in 2D (plane strain) meshes")
        groups = forms.groups or {}
        tags = tuple(check_group(g, groups) for g in self.groups)
        facet_tags = forms.ds.subdomain_data()
        if facet_tags is None:
            raise ValueError("RigidPin: the forms' ds has no facet tags (subdomain_data)")
        facets = np.concatenate([facet_tags.indices[facet_tags.values == t] for t in tags])
        r_hole, spread = _hole_radius(mesh, facets, self.centre)
        if self.hole_radius is None:
            if not spread < 1e-6 * max(r_hole, 1.0):
                raise ValueError(
                    f"RigidPin on {self.group!r}: the vertices of the group are not on a circle "
                    f"about centre = {self.centre} (their distances spread by {spread:.3g} mm "
                    f"about {r_hole:.6g} mm); check the centre or give hole_radius")
        else:
            r_hole = float(self.hole_radius)
        if self.radius > r_hole * (1 + _FIT_TOL):
            raise ValueError(f"RigidPin on {self.group!r}: radius = {self.radius} mm exceeds the "
                             f"hole radius {r_hole:.6g} mm (interference fit)")
        if abs(r_hole - self.radius) <= _FIT_TOL * r_hole:
            # a fitted pin: no clearance at all (not the round-off of the measured radius), so
            # that g = 0 exactly at rest and the tangent there is nonzero (epsilon / 2 smoothed)
            r_hole = float(self.radius)
        h = _mean_facet_length(mesh, facets)
        E = None  # E_ref, needed by the default penalty and by the smoothing only
        if self.penalty is None or self.smoothing > 0:
            E = self.modulus if self.modulus is not None else reference_modulus(forms.model)
        eps = float(self.penalty) if self.penalty is not None else self.penalty_factor * E / h
        delta = self.smoothing * E / eps if self.smoothing > 0 else 0.0

        # everything that a user may change is a Constant: one kernel for every pin
        c0 = fem.Constant(mesh, np.array(self.centre, dtype=np.float64))
        vel = fem.Constant(mesh, np.array(self.velocity, dtype=np.float64))
        t_stop = fem.Constant(mesh, min(self.stop_time, _NEVER))
        epsilon = fem.Constant(mesh, eps)
        R = fem.Constant(mesh, float(self.radius))
        R_hole = fem.Constant(mesh, r_hole)

        X = ufl.SpatialCoordinate(mesh)
        c = c0 + vel * ufl.min_value(forms.t, t_stop)
        d = X + forms.u - c
        dist = ufl.sqrt(ufl.dot(d, d))
        D0 = X - c0
        g = dist - R - (ufl.sqrt(ufl.dot(D0, D0)) - R_hole)
        pressure = penalty_pressure(g, epsilon, fem.Constant(mesh, delta) if delta > 0 else 0.0)
        normal = d / dist
        ds = forms.ds
        if self.quadrature_degree is not None:
            meta = dict(ds.metadata() or {})
            meta["quadrature_degree"] = int(self.quadrature_degree)
            ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags, metadata=meta)
        measure = ds(tags[0] if len(tags) == 1 else tags)
        constants = {"c0": c0, "velocity": vel, "t_stop": t_stop, "penalty": epsilon,
                     "radius": R, "hole_radius": R_hole}
        b = _Built(forms=forms, tags=tags, measure=measure, gap=g, pressure=pressure,
                   normal=normal, penalty=eps, hole_radius=r_hole, mean_facet_length=h,
                   constants=constants)
        self._built[key] = b
        return b

    # ------------------------------------------------------------------ post-processing
    def _scalar(self, problem, name: str, integrand) -> float:
        b = self._build(_forms_of(problem))
        form = b.compiled.get(name)
        if form is None:
            form = compat.form(integrand(b) * b.measure, name=f"pin_{name}")
            b.compiled[name] = form
        comm = b.forms.mesh.comm
        return comm.allreduce(float(fem.assemble_scalar(form)), op=MPI.SUM)

    def force_vector(self, problem) -> tuple[float, float]:
        """Force of the pin on the specimen, int lambda_N n ds (N/mm: per unit thickness)."""
        fx = self._scalar(problem, "fx", lambda b: b.pressure * b.normal[0])
        fy = self._scalar(problem, "fy", lambda b: b.pressure * b.normal[1])
        return fx, fy

    def force(self, problem) -> float:
        """y force of the pin on the specimen, int lambda_N n_y ds (N/mm, per unit thickness;
        ``CoupledProblem.reaction_force`` multiplies by the thickness). Collective."""
        return self._scalar(problem, "fy", lambda b: b.pressure * b.normal[1])

    def contact_length(self, problem) -> float:
        """Reference length (mm) of the hole surface where g < 0, at the quadrature points."""
        return self._scalar(problem, "contact_length",
                            lambda b: ufl.conditional(ufl.lt(b.gap, 0.0), 1.0, 0.0))

    def penetration(self, problem, at: str = "quadrature") -> float:
        """max <-g> (mm) over the hole surface at the current time ``forms.t``. Collective.

        ``at="quadrature"``: at the quadrature points of the contact integral, where the
        penalty acts (this is what decreases as 1/epsilon); ``at="nodes"``: at the
        displacement nodes (P2: the vertices and mid-side points of the facets), where the
        quadratic trace may bulge into the pin between the quadrature points by an amount
        that does not vanish with epsilon (it is a discretisation error, O(h^2)).
        """
        if at not in ("quadrature", "nodes"):
            raise ValueError(f"penetration: at = {at!r}; allowed: 'quadrature', 'nodes'")
        forms = _forms_of(problem)
        b = self._build(forms)
        ev = b.compiled.get(("gap", at))
        if ev is None:
            if at == "nodes":
                s = np.array([0.0, 0.5, 1.0])
            else:
                meta = b.measure.metadata() or {}
                s = compat.quadrature_points("interval", int(meta.get("quadrature_degree", 2)))
                s = np.asarray(s).reshape(-1)
            ev = _FacetEvaluator(forms.mesh, forms.ds.subdomain_data(), b.tags, b.gap, s)
            b.compiled[("gap", at)] = ev
        g = ev.values()
        local = float(np.max(-g, initial=0.0))
        return forms.mesh.comm.allreduce(local, op=MPI.MAX)


class _FacetEvaluator:
    """Values of a scalar UFL expression at given points of the tagged facets of a triangle
    mesh: the points ``s`` in [0, 1] of each facet are mapped to the reference triangle for
    each of its three facets (basix numbering: facet i is opposite vertex i), the expression
    is compiled once at all 3 len(s) points and each facet takes its own len(s)."""

    _FACET_VERTICES = ((1, 2), (0, 2), (0, 1))
    _REFERENCE = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])

    def __init__(self, mesh, facet_tags, tags, expr, s):
        tdim = mesh.topology.dim
        if mesh.topology.cell_name() != "triangle":
            raise ValueError("RigidPin: penetration is implemented for triangle meshes")
        fdim = tdim - 1
        mesh.topology.create_connectivity(fdim, tdim)
        mesh.topology.create_connectivity(tdim, fdim)
        f_to_c = mesh.topology.connectivity(fdim, tdim)
        c_to_f = mesh.topology.connectivity(tdim, fdim)
        facets = np.concatenate([facet_tags.indices[facet_tags.values == t] for t in tags])
        cells = np.array([f_to_c.links(f)[0] for f in facets], dtype=np.int32)
        local = np.array([int(np.flatnonzero(c_to_f.links(c) == f)[0])
                          for f, c in zip(facets, cells)], dtype=np.int64)
        s = np.asarray(s, dtype=np.float64)
        V = self._REFERENCE
        points = np.vstack([V[a] + s[:, None] * (V[b] - V[a]) for a, b in self._FACET_VERTICES])
        self.ns = s.size
        self.cells, self.local = cells, local
        self.mesh = mesh
        self.expr = compat.expression(expr, points, name="pin_gap")

    def values(self) -> np.ndarray:
        if self.cells.size == 0:
            return np.zeros(0)
        v = compat.evaluate_expression_on_cells(self.expr, self.cells, mesh=self.mesh)
        v = v.reshape(self.cells.size, 3, self.ns)
        return v[np.arange(self.cells.size), self.local, :].ravel()


def _forms_of(problem):
    return getattr(problem, "forms", problem)


def _facet_nodes(mesh, facets) -> np.ndarray:
    """Geometry node coordinates (n, 2) of the given local facets (owned and ghost)."""
    nodes = compat.entities_to_geometry(mesh, mesh.topology.dim - 1, facets)
    return mesh.geometry.x[np.unique(nodes.ravel()), :2] if nodes.size else np.zeros((0, 2))


def _hole_radius(mesh, facets, centre) -> tuple[float, float]:
    """(max, spread max - min) of the distances of the group's vertices from ``centre``, over
    all ranks (max and min do not depend on how the vertices are shared between ranks)."""
    X = _facet_nodes(mesh, facets)
    r = np.hypot(X[:, 0] - centre[0], X[:, 1] - centre[1])
    comm = mesh.comm
    r_max = comm.allreduce(float(np.max(r, initial=-np.inf)), op=MPI.MAX)
    r_min = comm.allreduce(float(np.min(r, initial=np.inf)), op=MPI.MIN)
    if not np.isfinite(r_max):
        raise ValueError("RigidPin: the hole group has no facets")
    return r_max, r_max - r_min


def _mean_facet_length(mesh, facets) -> float:
    """Mean length (mm) of the owned facets among ``facets``, over all ranks."""
    fdim = mesh.topology.dim - 1
    n_owned = mesh.topology.index_map(fdim).size_local
    owned = np.asarray(facets, dtype=np.int32)
    owned = owned[owned < n_owned]
    if owned.size:
        nodes = compat.entities_to_geometry(mesh, fdim, owned)
        X = mesh.geometry.x
        length = float(np.sum(np.linalg.norm(X[nodes[:, 1]] - X[nodes[:, 0]], axis=1)))
    else:
        length = 0.0
    comm = mesh.comm
    total = comm.allreduce(length, op=MPI.SUM)
    count = comm.allreduce(int(owned.size), op=MPI.SUM)
    return total / count
