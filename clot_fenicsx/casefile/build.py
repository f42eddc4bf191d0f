"""From a validated case file to a :class:`~clot_fenicsx.cases.Case` (docs/run.md).

The mesh comes from a builder of ``meshes/`` or a gmsh file; the parameters from a preset,
a parameter file and overrides; the boundary conditions name the mesh's physical groups.
:func:`check_groups` tells, before anything runs, which named groups do not exist.
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from .schema import CaseFileError

__all__ = ["build_case", "case_hash", "check_groups", "known_groups", "model_parameters_of",
           "time_stepping_of"]

#: output keys that may change between a run and its resumption
RESUMABLE_KEYS = ("folder", "progress_interval", "checkpoint_every", "checkpoint_minutes")


def case_hash(case: dict) -> str:
    """Hash of everything in the case that changes the results (not the output cadence of
    progress lines and checkpoints)."""
    from ..checkpoint import text_hash

    c = json.loads(json.dumps(case, default=str))
    for k in RESUMABLE_KEYS:
        c["output"].pop(k, None)
    c.pop("base_dir", None)
    return text_hash(json.dumps(c, sort_keys=True))


def _mesh_path(case: dict) -> Path:
    p = Path(case["mesh"]["file"])
    return p if p.is_absolute() else Path(case.get("base_dir", ".")) / p


# --------------------------------------------------------------------------- mesh

def _builder_kwargs(case: dict) -> tuple[str, dict]:
    import meshes

    m = case["mesh"]
    name = m["builder"]
    if name not in meshes.BUILDERS:
        raise CaseFileError(f"[mesh] builder = {name!r} is unknown; known: "
                            f"{', '.join(sorted(meshes.BUILDERS))}")
    res = meshes.resolutions(name)
    if m["resolution"] not in res:
        raise CaseFileError(f"[mesh] resolution = {m['resolution']!r} is unknown for {name}; "
                            f"known: {', '.join(sorted(res))}")
    kwargs = {k: m[k] for k in ("h_min", "h_max", "h_hole") if m[k] is not None}
    if m["cells"] is not None:
        kwargs["cells"] = m["cells"]
    for k, v in m["dimensions"].items():
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise CaseFileError(f"[mesh.dimensions] {k} = {v!r} must be a number (mm)")
        kwargs[k] = float(v)
    return name, kwargs


def check_mesh(case: dict) -> None:
    """Builder, resolution, sizes and dimensions valid, or the mesh file exists (no meshing)."""
    import meshes

    m = case["mesh"]
    if m["file"] is not None:
        path = _mesh_path(case)
        if not path.is_file():
            raise CaseFileError(f"[mesh] file = {m['file']!r}: {path} does not exist")
        return
    name, kwargs = _builder_kwargs(case)
    module = meshes._module(name)
    sizes = meshes.resolutions(name)[m["resolution"]].as_kwargs()
    sizes.update({k: kwargs.pop(k) for k in ("h_min", "h_max", "h_hole") if k in kwargs})
    kwargs.pop("cells", None)
    try:
        meshes.MeshSizes(**sizes)
        dims_cls = next(v for k, v in vars(module).items()
                        if k.endswith("Dimensions") and isinstance(v, type))
        meshes.common.replace_dimensions(dims_cls, None, kwargs)
    except meshes.SpecimenError as err:
        raise CaseFileError(f"[mesh] {err}") from None


def known_groups(case: dict, comm=None) -> dict[str, int]:
    """Name -> dimension of the mesh's physical groups (builders: their GROUPS; files: read
    on rank 0 with gmsh, without meshing)."""
    import meshes

    m = case["mesh"]
    if m["builder"] is not None:
        names = meshes._module(m["builder"]).GROUPS  # boundary groups, then the surface group
        return {g: (2 if i == len(names) - 1 else 1) for i, g in enumerate(names)}
    specimen = build_specimen(case, comm)
    return dict(specimen.group_dims)


def build_specimen(case: dict, comm=None):
    """The distributed specimen of the case (collective)."""
    import meshes

    m = case["mesh"]
    if m["file"] is not None:
        path = _mesh_path(case)
        if not path.is_file():
            raise CaseFileError(f"[mesh] file = {m['file']!r}: {path} does not exist")
        kw = {} if m["thickness"] is None else {"thickness": m["thickness"]}
        try:
            return meshes.read_msh(path, comm, **kw)
        except meshes.SpecimenError as err:
            raise CaseFileError(f"[mesh] file = {m['file']!r}: {err}") from None
    name, kwargs = _builder_kwargs(case)
    try:
        specimen = meshes.build(name, comm, resolution=m["resolution"], **kwargs)
    except (meshes.SpecimenError, TypeError) as err:
        raise CaseFileError(f"[mesh] {err}") from None
    if m["thickness"] is not None:
        specimen = dataclasses.replace(specimen, thickness=m["thickness"])
    return specimen


def check_groups(case: dict, groups: dict[str, int]) -> None:
    """Every group the case names exists (boundary groups for conditions); raises
    CaseFileError listing the groups that do."""
    top = max(groups.values(), default=1)
    boundary = sorted(g for g, dim in groups.items() if dim == top - 1)

    def need(group, where):
        if group not in boundary:
            raise CaseFileError(f"{where}: group {group!r} is not a boundary group of the mesh; "
                                f"its boundary groups: {', '.join(boundary)}")
    for i, bc in enumerate(case["bc"]):
        for g in bc["groups"]:
            need(g, f"[[bc]] #{i + 1} ({bc['type']})")
    if case["output"]["reaction"] is not None:
        need(case["output"]["reaction"], "[output] reaction")
    for g in case["stop"]["separation"] or ():
        if g not in groups:
            raise CaseFileError(f"[stop] separation: group {g!r} is not in the mesh; its "
                                f"groups: {', '.join(sorted(groups))}")


# --------------------------------------------------------------------------- model, time

def load_rate(case: dict) -> float | None:
    """Speed (mm/s) of the loaded boundary: of the reaction's condition, else of the first
    moving displacement or pin (None: a load path or no moving boundary)."""
    want = case["output"]["reaction"]
    moving = []
    for bc in case["bc"]:
        if bc["type"] == "displacement" and bc["rate"]:
            moving.append((bc["groups"], abs(bc["rate"])))
        elif bc["type"] == "pin" and any(bc["velocity"]):
            moving.append((bc["groups"], math.hypot(*bc["velocity"])))
    for groups, rate in moving:
        if want is None or want in groups:
            return rate
    return None


def model_parameters_of(case: dict):
    """The case's ClotParameters (preset, file, overrides, softening control)."""
    from ..cases import model_parameters
    from ..parameters import ClotParameters, ParameterError, preset

    m = case["model"]
    try:
        if m["file"] is not None:
            path = Path(m["file"])
            path = path if path.is_absolute() else Path(case.get("base_dir", ".")) / path
            if not path.is_file():
                raise CaseFileError(f"[model] file = {m['file']!r}: {path} does not exist")
            params = ClotParameters.from_toml(path, base=preset(m["preset"]))
        else:
            params = preset(m["preset"])
        if m["parameters"]:
            params = params.with_overrides(m["parameters"])
    except ParameterError as err:
        raise CaseFileError(f"[model] {err}") from None
    return model_parameters(params, m["softening_control"], load_rate(case))


def time_stepping_of(case: dict):
    from ..simulation import TimeStepping

    t = case["time"]
    t_end = t["t_end"]
    if t_end is None:
        rate = load_rate(case)
        if not rate:
            raise CaseFileError("[time] t_end is missing and no boundary moves at a rate to "
                                "reach [stop] displacement; give t_end (s)")
        t_end = case["stop"]["displacement"] / rate
    try:
        return TimeStepping(t_end=t_end, dt=t["dt"], dt_max=t["dt_max"], dt_min=t["dt_min"],
                            max_cutbacks=t["max_cutbacks"], growth=t["growth"],
                            damage_increment=t["damage_increment"])
    except ValueError as err:
        raise CaseFileError(f"[time] {err}") from None


# --------------------------------------------------------------------------- conditions

def _conditions(case: dict):
    from ..boundary import Displacement, Drained, Impermeable, Symmetry, Traction
    from ..contact import RigidPin

    conditions, pins = [], {}
    for bc in case["bc"]:
        for g in bc["groups"]:
            kind = bc["type"]
            if kind == "displacement":
                path = tuple(map(tuple, bc["path"])) if bc["path"] is not None else None
                if path is not None:
                    conditions.append(Displacement(g, bc["component"], path=path))
                else:
                    conditions.append(Displacement(g, bc["component"], rate=bc["rate"],
                                                   target=bc["target"], start=bc["start"]))
            elif kind == "symmetry":
                conditions.append(Symmetry(g, bc["component"]))
            elif kind == "drained":
                conditions.append(Drained(g))
            elif kind == "impermeable":
                conditions.append(Impermeable(g))
            elif kind == "traction":
                conditions.append(Traction(g, tuple(bc["vector"]), bc["ramp_time"]))
            elif kind == "pin":
                extra = {k: bc[k] for k in ("penalty_factor", "smoothing") if bc[k] is not None}
                pins[g] = RigidPin(g, tuple(bc["centre"]), bc["radius"],
                                   velocity=tuple(bc["velocity"]), target=bc["target"], **extra)
    return conditions, pins


def _near_group(specimen, name: str):
    """Predicate on (N, 2) points: within two facet lengths of the group ``name``."""
    from scipy.spatial import cKDTree

    mesh = specimen.mesh
    fdim = mesh.topology.dim - 1
    facets = specimen.facets(name) if specimen.group_dims[name] == fdim else None
    if facets is None:  # a surface group: its cells' vertices
        tags = specimen.cell_tags
        facets, fdim = tags.indices[tags.values == specimen.tag(name)], mesh.topology.dim
    mesh.topology.create_connectivity(fdim, 0)
    conn = mesh.topology.connectivity(fdim, 0)
    verts = np.unique(np.concatenate([conn.links(f) for f in facets])) if len(facets) else []
    from .. import compat

    x = np.zeros((0, 2))
    if len(verts):
        nodes = compat.entities_to_geometry(mesh, 0, np.asarray(verts, dtype=np.int32))
        x = mesh.geometry.x[np.asarray(nodes).ravel(), :2]
    allx = np.concatenate(mesh.comm.allgather(x))
    if not len(allx):
        raise CaseFileError(f"[stop] separation: group {name!r} has no entities")
    tree = cKDTree(allx)
    spacing = tree.query(allx, k=2)[0][:, 1] if len(allx) > 1 else np.array([1.0])
    tol = 2.0 * float(np.median(spacing))
    return lambda p: tree.query(np.asarray(p)[:, :2])[0] <= tol


def build_case(case: dict):
    """The :class:`~clot_fenicsx.cases.Case` of a validated case file."""
    from ..cases import Case, CaseSetup

    params = model_parameters_of(case)
    stepping = time_stepping_of(case)
    out, stop, sol = case["output"], case["stop"], case["solver"]

    def setup(specimen, model):
        check_groups(case, specimen.group_dims)
        conditions, pins = _conditions(case)
        reaction = None
        if out["reaction"] is not None:
            g = out["reaction"]
            if g in pins:
                reaction = pins[g]
            else:
                comp = out["reaction_component"]
                if comp is None:
                    comps = [c.component for c in conditions
                             if getattr(c, "group", None) == g and hasattr(c, "rate")
                             and c.is_loading]
                    if not comps:
                        raise CaseFileError(f"[output] reaction = {g!r}: give "
                                            "reaction_component (no moving displacement on it)")
                    comp = comps[0]
                reaction = (g, comp)
        elif pins and not any(getattr(c, "is_loading", False) for c in conditions):
            moving = [p for p in pins.values() if any(p.velocity)]
            reaction = moving[0] if moving else None
        separation = None
        if stop["separation"] is not None:
            separation = tuple(_near_group(specimen, g) for g in stop["separation"])
        return CaseSetup(conditions=conditions, extra_terms=list(pins.values()),
                         reaction=reaction, separation=separation)

    petsc = {f"snes_{k}": sol[k] for k in ("rtol", "atol", "max_it") if sol[k] is not None}
    petsc.update({k: v for k, v in sol["petsc"].items()})
    problem_options = {k: sol[k] for k in ("stagger_tol", "max_stagger", "reference_tol")
                       if sol[k] is not None}
    problem_options["linear_solver"] = sol["linear_solver"]
    meta = {"description": case["description"]} if case["description"] else {}

    def specimen(comm):
        return build_specimen(case, comm)

    return Case(name=case["name"], label=case["name"], specimen=specimen, params=params,
                setup=setup, stepping=stepping, u_stop=stop["displacement"],
                stop_drop=stop["force_drop"], stop_at_separation=stop["separation"] is not None,
                snapshots=tuple(out["snapshots"]), snapshot_peak=out["snapshot_peak"],
                every=out["every"], output_fields=(tuple(out["fields"]) if out["fields"]
                                                   is not None else None),
                max_cutbacks=stepping.max_cutbacks, growth=stepping.growth,
                damage_increment=stepping.damage_increment, petsc_options=petsc or None,
                problem_options=problem_options, meta=meta)
