"""Boundary conditions by physical-group name.

Every condition names a boundary group of the mesh's facet tags (``groups`` maps names to
tags, as built by ``meshes/``); a name that does not exist is an error listing the names
that do.  Loads are functions of time, applied through ``fem.Constant`` values so that
forms are compiled once.

* ``Displacement(group, component, rate=..., target=...)``: u_c = min(rate t, target) in mm
  (rate in mm/s; a negative rate moves the other way, target is a magnitude);
  ``Displacement(group, component)`` with rate 0 holds the component at zero;
  ``Displacement(group, component, path=((0, 0), (10, 2), (20, 0)))``: piecewise-linear
  (t [s], u [mm]) points, held at the last value after the last time (load-unload cycles).
* ``Symmetry(group, normal_component)``: u_n = 0 on a symmetry plane.
* ``Drained(group)``: p = 0 (free outflow); all other faces are impermeable (zero flux),
  which ``Impermeable(group)`` states explicitly (it adds nothing to the forms).
* ``Traction(group, vector, ramp_time=0)``: nominal (reference) traction in MPa, ramped
  linearly over ``ramp_time`` seconds (step load if 0).

``tag_boundary(mesh, {name: predicate})`` names boundary facets of a mesh built without
gmsh (``compat.rectangle`` etc.) and returns ``(facet_tags, groups)``.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass

import numpy as np
from dolfinx import fem


class BoundaryConditionError(ValueError):
    pass


@dataclass(frozen=True)
class Displacement:
    group: str
    component: int
    rate: float = 0.0  # mm/s
    target: float | None = None  # mm, magnitude at which the displacement is held
    start: float = 0.0  # mm, value at t = 0
    path: tuple | None = None  # ((t0, u0), (t1, u1), ...): s, mm; replaces rate/target/start

    def __post_init__(self):
        if self.path is None:
            return
        pts = tuple((float(t), float(u)) for t, u in self.path)
        times = [t for t, _ in pts]
        if len(pts) < 2 or any(b <= a for a, b in zip(times, times[1:])) or times[0] < 0:
            raise BoundaryConditionError(
                f"Displacement on {self.group!r}: path = {self.path!r} must have at least two "
                f"(t, u) points with strictly increasing times t >= 0"
            )
        if self.rate != 0.0 or self.target is not None or self.start != 0.0:
            raise BoundaryConditionError(
                f"Displacement on {self.group!r}: give either path or rate/target/start"
            )
        object.__setattr__(self, "path", pts)

    def value(self, t: float) -> float:
        if self.path is not None:
            times, values = zip(*self.path)
            return float(np.interp(t, times, values))
        u = self.start + self.rate * t
        if self.target is not None:
            lim = abs(self.target)
            u = float(np.clip(u, -lim, lim))
        return u

    @property
    def is_loading(self) -> bool:
        if self.path is not None:
            return any(u != 0.0 for _, u in self.path)
        return self.rate != 0.0


@dataclass(frozen=True)
class Symmetry:
    group: str
    normal_component: int


@dataclass(frozen=True)
class Drained:
    group: str


@dataclass(frozen=True)
class Impermeable:
    group: str


@dataclass(frozen=True)
class Traction:
    group: str
    vector: tuple  # MPa (nominal, reference configuration)
    ramp_time: float = 0.0  # s

    def factor(self, t: float) -> float:
        if self.ramp_time <= 0.0:
            return 1.0
        return min(t / self.ramp_time, 1.0)


def tag_boundary(mesh, where: dict):
    """Facet tags and groups of the boundary facets selected by ``where`` (name ->
    ``predicate(x) -> bool array`` on vertex coordinates: a facet is selected when all its
    vertices satisfy it, as for
    ``dolfinx.mesh.locate_entities_boundary``); tags 1, 2, ... in the order of ``where``.
    A facet selected by several predicates (a corner) keeps the first one. Returns
    ``(facet_tags, groups)`` with ``groups`` mapping each name to its tag."""
    from dolfinx import mesh as dmesh

    fdim = mesh.topology.dim - 1
    mesh.topology.create_connectivity(fdim, mesh.topology.dim)
    groups, indices, values = {}, [], []
    for tag, (name, select) in enumerate(where.items(), start=1):
        facets = dmesh.locate_entities_boundary(mesh, fdim, select)
        groups[name] = tag
        indices.append(facets)
        values.append(np.full(facets.size, tag, dtype=np.int32))
    indices, values = np.concatenate(indices), np.concatenate(values)
    indices, first = np.unique(indices, return_index=True)  # a corner keeps its first tag
    return dmesh.meshtags(mesh, fdim, indices.astype(np.int32), values[first]), groups


def check_group(name: str, groups: dict) -> int:
    if name not in groups:
        close = difflib.get_close_matches(name, list(groups), n=3)
        hint = f" Did you mean {close}?" if close else ""
        raise BoundaryConditionError(
            f"boundary group {name!r} is not in the mesh; available groups: "
            f"{sorted(groups)}.{hint}"
        )
    return groups[name]


class DirichletSet:
    """The dolfinx Dirichlet conditions of a problem on the mixed space W = (u, p, Ybar)."""

    def __init__(self, W, facet_tags, groups: dict, conditions):
        mesh = W.mesh
        fdim = mesh.topology.dim - 1
        gdim = mesh.geometry.dim
        self.conditions = list(conditions)
        self.bcs = []
        self._loads = []  # (condition, Constant)
        for c in self.conditions:
            if isinstance(c, (Displacement, Symmetry)):
                comp = c.component if isinstance(c, Displacement) else c.normal_component
                if not 0 <= comp < gdim:
                    raise BoundaryConditionError(
                        f"{type(c).__name__} on {c.group!r}: component {comp} is not in "
                        f"[0, {gdim - 1}] for a {gdim}D mesh"
                    )
                tag = check_group(c.group, groups)
                facets = facet_tags.indices[facet_tags.values == tag]
                Vc = W.sub(0).sub(comp)
                dofs = fem.locate_dofs_topological(Vc, fdim, facets)
                value = fem.Constant(mesh, 0.0)
                if isinstance(c, Displacement):
                    value.value = c.value(0.0)
                    self._loads.append((c, value))
                self.bcs.append(fem.dirichletbc(value, dofs, Vc))
            elif isinstance(c, Drained):
                tag = check_group(c.group, groups)
                facets = facet_tags.indices[facet_tags.values == tag]
                Vp = W.sub(1)
                dofs = fem.locate_dofs_topological(Vp, fdim, facets)
                self.bcs.append(fem.dirichletbc(fem.Constant(mesh, 0.0), dofs, Vp))
            elif isinstance(c, (Impermeable, Traction)):
                check_group(c.group, groups)
            else:
                raise BoundaryConditionError(f"unknown boundary condition {c!r}")

    def update(self, t: float) -> None:
        for c, const in self._loads:
            const.value = c.value(t)

    @property
    def loading(self):
        """The displacement conditions that move (rate != 0 or a non-zero path)."""
        return [c for c, _ in self._loads if c.is_loading]
