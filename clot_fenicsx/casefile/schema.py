"""The case-file format: sections, keys, types, ranges (docs/run.md, "Case files").

:func:`validate` checks a parsed TOML document against :data:`SECTIONS` and returns it with
the defaults filled in; every error is a :class:`CaseFileError` naming the key, the value and
what is allowed (unknown keys with the closest known one). Nothing here imports dolfinx.
"""

from __future__ import annotations

import difflib
import math
from collections.abc import Callable
from dataclasses import dataclass

__all__ = ["BC_TYPES", "SECTIONS", "CaseFileError", "Key", "validate"]


class CaseFileError(ValueError):
    """A bad case file: the message names the key, the value and what is allowed."""


_REQUIRED = object()


@dataclass(frozen=True)
class Key:
    """One key: its type ("float", "int", "bool", "str", "floats" (list), "pair" (two
    floats), "strs", "path" (list of [t, u] pairs), "table"), default (``_REQUIRED``: must be
    given), a check ``(value) -> str | None`` (the complaint), and a one-line meaning."""

    kind: str
    default: object = None
    check: Callable | None = None
    doc: str = ""


def positive(v):
    return None if v > 0 else "must be > 0"


def non_negative(v):
    return None if v >= 0 else "must be >= 0"


def at_least(n):
    return lambda v: None if v >= n else f"must be >= {n}"


def open_unit(v):
    return None if 0 < v < 1 else "must lie in (0, 1)"


def unit_left_open(v):
    return None if 0 < v <= 1 else "must lie in (0, 1]"


def unit_closed(v):
    return None if 0 <= v <= 1 else "must lie in [0, 1]"


def one_of(*choices):
    return lambda v: None if v in choices else f"must be one of {', '.join(map(repr, choices))}"


def component(v):
    return None if v in (0, 1, 2) else "must be 0 (x), 1 (y) or 2 (z)"


SECTIONS: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("str", None, None, "case name (default: the file name without .toml)"),
        "description": Key("str", "", None, "free text, copied into summary.json"),
    },
    "mesh": {
        "builder": Key("str", None, None, "a specimen builder of meshes/ (or give file)"),
        "file": Key("str", None, None, "a gmsh .msh file with named physical groups"),
        "resolution": Key("str", "quick", None, "the builder's named element sizes"),
        "h_min": Key("float", None, positive, "mm, element size on the crack path"),
        "h_max": Key("float", None, positive, "mm, element size away from it"),
        "h_hole": Key("float", None, positive, "mm, element size on grip holes"),
        "cells": Key("int", None, at_least(1), "cells per side (notched_strip)"),
        "dimensions": Key("table", {}, None, "the builder's geometry values, mm"),
        "thickness": Key("float", None, positive, "mm, out-of-plane thickness (default 6.5)"),
    },
    "model": {
        "preset": Key("str", "middle", one_of("low", "middle", "high"), "fibrin content"),
        "file": Key("str", None, None, "a parameter TOML file (clot-fenicsx params --out)"),
        "parameters": Key("table", {}, None, "parameter overrides, name = value"),
        "softening_control": Key("bool", True, None,
                                 "the softening control (tau_d, f_res; docs/parameters.md) "
                                 "that lets runs continue past the force maximum"),
    },
    "time": {
        "t_end": Key("float", None, positive, "s, end of the time range (or stop.displacement)"),
        "dt": Key("float", _REQUIRED, positive, "s, first time step"),
        "dt_max": Key("float", None, positive, "s, largest time step (default dt)"),
        "dt_min": Key("float", None, positive, "s, smallest time step (default 1e-6 dt)"),
        "max_cutbacks": Key("int", 6, at_least(4), "halvings of dt before a step fails"),
        "growth": Key("float", 1.5, at_least(1.0), "dt factor after an easy step"),
        "damage_increment": Key("float", None, unit_left_open, "largest damage change a step"),
    },
    "stop": {
        "displacement": Key("float", None, positive, "mm, stop at this load-point travel"),
        "force_drop": Key("float", None, open_unit, "stop once F < (1 - drop) F_max"),
        "separation": Key("strs", None, None, "[from_group, to_group]: stop once separated"),
    },
    "solver": {
        "linear_solver": Key("str", "mumps", None, "mumps, mumps_ooc, fieldsplit_gamg, ..."),
        "rtol": Key("float", None, positive, "SNES relative tolerance"),
        "atol": Key("float", None, positive, "SNES absolute tolerance"),
        "max_it": Key("int", None, at_least(1), "SNES iterations per solve"),
        "stagger_tol": Key("float", None, positive, "internal-variable change to stop passes"),
        "max_stagger": Key("int", None, at_least(1), "staggered passes per step"),
        "reference_tol": Key("float", None, non_negative, "tolerance relative to the force"),
        "petsc": Key("table", {}, None, "further PETSc options of the SNES, name = value"),
    },
    "output": {
        "folder": Key("str", None, None, "output folder (default results/<name>; --out wins)"),
        "every": Key("int", 5, non_negative, "fields.xdmf every N accepted steps (0: never)"),
        "fields": Key("strs", None, None, "derived fields of fields.xdmf (default: all)"),
        "snapshots": Key("floats", [], None, "mm, load levels at which fields are gathered"),
        "snapshot_peak": Key("bool", True, None, "gather the fields at the force maximum"),
        "reaction": Key("str", None, None, "group whose reaction is the force (default: "
                        "the first moving displacement or pin)"),
        "reaction_component": Key("int", None, component, "component of that reaction"),
        "progress_interval": Key("float", 5.0, positive, "s between progress lines"),
        "checkpoint_every": Key("int", 25, non_negative, "checkpoint every N steps (0: never)"),
        "checkpoint_minutes": Key("float", 20.0, non_negative,
                                  "checkpoint every M minutes (0: never)"),
    },
}

#: keys of each [[bc]] type (besides "type" and "group")
BC_TYPES: dict[str, dict[str, Key]] = {
    "displacement": {
        "component": Key("int", _REQUIRED, component, "0 (x), 1 (y)"),
        "rate": Key("float", 0.0, None, "mm/s (0: held)"),
        "target": Key("float", None, positive, "mm, magnitude at which it is held"),
        "start": Key("float", 0.0, None, "mm, value at t = 0"),
        "path": Key("path", None, None, "[[t, u], ...] piecewise linear (s, mm)"),
    },
    "symmetry": {"component": Key("int", _REQUIRED, component, "normal component")},
    "drained": {},
    "impermeable": {},
    "traction": {
        "vector": Key("pair", _REQUIRED, None, "MPa, nominal traction (x, y)"),
        "ramp_time": Key("float", 0.0, non_negative, "s, linear ramp (0: step load)"),
    },
    "pin": {
        "centre": Key("pair", _REQUIRED, None, "mm, initial pin centre"),
        "radius": Key("float", _REQUIRED, positive, "mm, pin radius"),
        "velocity": Key("pair", [0.0, 0.0], None, "mm/s, pin velocity"),
        "target": Key("float", None, positive, "mm, travel after which the pin stops"),
        "penalty_factor": Key("float", None, positive, "contact penalty factor"),
        "smoothing": Key("float", None, unit_closed, "smoothing of the contact penalty "
                         "(0: plain; default 0.01, clot_fenicsx/contact.py)"),
    },
}


def _where(section: str, key: str, index: int | None = None) -> str:
    if section == "bc":
        return f"[[bc]] #{index + 1} key {key!r}"
    return f"[{section}] key {key!r}" if section else f"key {key!r}"


def _coerce(kind: str, value, where: str):
    def bad(expected):
        return CaseFileError(f"{where} = {value!r} is a {type(value).__name__}; expected "
                             f"{expected}")
    number = (int, float)
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, number):
            raise bad("a number")
        if not math.isfinite(value):
            raise CaseFileError(f"{where} = {value!r} must be a finite number")
        return float(value)
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("an integer")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise bad("a string (in quotes)")
        return value
    if kind == "table":
        if not isinstance(value, dict):
            raise bad("a table")
        return dict(value)
    if kind in ("floats", "pair"):
        if not isinstance(value, list) or not all(
                isinstance(v, number) and not isinstance(v, bool) for v in value):
            raise bad("a list of numbers" if kind == "floats" else "two numbers [x, y]")
        if kind == "pair" and len(value) != 2:
            raise CaseFileError(f"{where} = {value!r} must be two numbers [x, y]")
        return [float(v) for v in value]
    if kind == "strs":
        if isinstance(value, str):
            value = [value]
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise bad("a list of strings")
        return list(value)
    if kind == "path":
        ok = isinstance(value, list) and len(value) >= 2 and all(
            isinstance(p, list) and len(p) == 2
            and all(isinstance(v, number) and not isinstance(v, bool) for v in p) for p in value)
        if not ok:
            raise CaseFileError(f"{where} = {value!r} must be a list of at least two [t, u] "
                                "pairs of numbers (s, mm)")
        times = [p[0] for p in value]
        if times[0] < 0 or any(b <= a for a, b in zip(times, times[1:])):
            raise CaseFileError(f"{where}: the times {times} must be >= 0 and increasing")
        return [[float(t), float(u)] for t, u in value]
    raise AssertionError(kind)


#: keys of earlier versions of the format -> their present names
RENAMED = {"regularise": "softening_control"}


def _unknown(key: str, known, where: str) -> CaseFileError:
    close = difflib.get_close_matches(key, list(known), n=1)
    if RENAMED.get(key) in known:
        close = [RENAMED[key]]
        hint = f"; it was renamed {close[0]!r}"
    else:
        hint = f"; did you mean {close[0]!r}?" if close else ""
    return CaseFileError(f"unknown {where} {key!r}{hint} (known: {', '.join(sorted(known))})")


def _table(data: dict, keys: dict[str, Key], section: str, index: int | None = None) -> dict:
    out = {}
    for key, value in data.items():
        if key not in keys:
            what = (f"key in [[bc]] #{index + 1}" if section == "bc"
                    else f"key in [{section}]" if section else "top-level key")
            raise _unknown(key, keys, what)
    for key, spec in keys.items():
        where = _where(section, key, index)
        if key not in data:
            if spec.default is _REQUIRED:
                raise CaseFileError(f"{where} is missing ({spec.doc})")
            out[key] = spec.default
            continue
        value = _coerce(spec.kind, data[key], where)
        if spec.check is not None:
            complaint = spec.check(value)
            if complaint:
                raise CaseFileError(f"{where} = {data[key]!r} {complaint}")
        out[key] = value
    return out


def validate(doc: dict) -> dict:
    """The case file ``doc`` (parsed TOML) checked and with defaults: {"name", "description",
    "mesh": {...}, "model": {...}, "bc": [{...}], "time", "stop", "solver", "output"}."""
    tables = [k for k in SECTIONS if k] + ["bc"]
    top = {k: v for k, v in doc.items() if not isinstance(v, (dict, list)) or k in SECTIONS[""]}
    for key, value in doc.items():
        if key in top:
            continue
        if key not in tables:
            raise _unknown(key, [*tables, *SECTIONS[""]], "section")
    out = _table(top, SECTIONS[""], "")
    for section in tables:
        if section == "bc":
            continue
        value = doc.get(section, {})
        if not isinstance(value, dict):
            raise CaseFileError(f"[{section}] must be a table (a [{section}] header), not "
                                f"{type(value).__name__}")
        out[section] = _table(value, SECTIONS[section], section)
    bcs = doc.get("bc", [])
    if not isinstance(bcs, list) or not all(isinstance(b, dict) for b in bcs):
        raise CaseFileError("bc must be a list of [[bc]] tables")
    if not bcs:
        raise CaseFileError("no [[bc]] entries: a case needs boundary conditions (see "
                            "clot-fenicsx init)")
    out["bc"] = [_bc(b, i) for i, b in enumerate(bcs)]
    _cross_checks(out)
    return out


def _bc(entry: dict, index: int) -> dict:
    where = f"[[bc]] #{index + 1}"
    kind = entry.get("type")
    if kind is None:
        raise CaseFileError(f"{where} has no 'type'; allowed: {', '.join(BC_TYPES)}")
    if kind not in BC_TYPES:
        raise _unknown(kind, BC_TYPES, f"{where} type")
    group = entry.get("group")
    if not (isinstance(group, str) or (isinstance(group, list) and group
                                       and all(isinstance(g, str) for g in group))):
        raise CaseFileError(f"{where} ({kind}): 'group' = {group!r} must be a group name or a "
                            "list of names")
    rest = {k: v for k, v in entry.items() if k not in ("type", "group")}
    out = _table(rest, BC_TYPES[kind], "bc", index)
    out.update(type=kind, groups=[group] if isinstance(group, str) else list(group))
    if kind == "displacement":
        if out["path"] is not None and (out["rate"] or out["target"] is not None
                                        or out["start"]):
            raise CaseFileError(f"{where} (displacement on {group!r}): give either path or "
                                "rate/target/start, not both")
        if out["target"] is not None and out["rate"] == 0.0:
            raise CaseFileError(f"{where} (displacement on {group!r}): target = "
                                f"{out['target']} mm with rate = 0 is never reached; give a "
                                "non-zero rate (mm/s)")
    if kind == "pin" and len(out["groups"]) != 1:
        raise CaseFileError(f"{where} (pin): one hole group, not {group!r}")
    return out


def _cross_checks(c: dict) -> None:
    mesh = c["mesh"]
    if (mesh["builder"] is None) == (mesh["file"] is None):
        raise CaseFileError("[mesh] needs exactly one of 'builder' (a specimen of meshes/) or "
                            "'file' (a gmsh .msh file)")
    if mesh["file"] is not None:
        for key in ("h_min", "h_max", "h_hole", "cells"):
            if mesh[key] is not None:
                raise CaseFileError(f"[mesh] key {key!r} applies to builders, not to a mesh "
                                    "file")
        if mesh["dimensions"]:
            raise CaseFileError("[mesh] 'dimensions' applies to builders, not to a mesh file")
    time, stop = c["time"], c["stop"]
    if time["t_end"] is None and stop["displacement"] is None:
        raise CaseFileError("[time] t_end is missing (s); or give [stop] displacement with a "
                            "loading rate")
    if time["dt_max"] is not None and time["dt_max"] < time["dt"]:
        raise CaseFileError(f"[time] dt_max = {time['dt_max']} s must be >= dt = {time['dt']} s")
    if time["dt_min"] is not None and time["dt_min"] > time["dt"]:
        raise CaseFileError(f"[time] dt_min = {time['dt_min']} s must be <= dt = {time['dt']} s")
    if stop["separation"] is not None and len(stop["separation"]) != 2:
        raise CaseFileError(f"[stop] separation = {stop['separation']!r} must be two group "
                            "names [from, to] (crack origin, opposite free edge)")
    seen = {}
    for i, bc in enumerate(c["bc"]):
        if bc["type"] in ("displacement", "symmetry"):
            for g in bc["groups"]:
                key = (g, bc["component"])
                if key in seen:
                    raise CaseFileError(f"[[bc]] #{seen[key] + 1} and #{i + 1} both fix "
                                        f"component {bc['component']} on group {g!r}; keep one")
                seen[key] = i
