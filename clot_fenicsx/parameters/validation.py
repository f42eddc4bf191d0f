"""The checks of a parameter set: known names, built-in types, allowed ranges and choices,
consistency between parameters; and the parsing of a value given as a string (``--set``,
:meth:`~clot_fenicsx.parameters.ClotParameters.with_overrides`) to its parameter's type.

Every failure raises :class:`~clot_fenicsx.parameters.ParameterError` naming the parameter,
the value given and what is allowed. The functions are given what they check against (the
:class:`~clot_fenicsx.parameters.ParameterInfo` of a field, the field names), so that this
module does not depend on the parameter set. Standard library only.
"""

import difflib
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from .info import PRESET_KEY, ParameterError, ParameterInfo, Range

__all__ = ["check_allowed", "check_consistency", "check_names", "check_type", "describe",
           "parse_value", "unknown_message"]

_TRUE = ("true", "1")
_FALSE = ("false", "0")


def describe(info: ParameterInfo) -> str:
    """``[symbol: meaning; unit U]``, appended to the messages about one parameter."""
    return f"[{info.symbol}: {info.meaning}; unit {info.unit}]"


def unknown_message(names: Iterable[str], field_names: Sequence[str],
                    derived: Mapping[str, ParameterInfo]) -> str:
    """Why each of ``names`` cannot be set (derived, reserved or unknown: with suggestions)."""
    parts = []
    suggest_all = False
    for name in names:
        if name in derived:
            parts.append(
                f"{name!r} is a derived quantity ({derived[name].meaning}) "
                f"and cannot be set")
            continue
        if name == PRESET_KEY:
            parts.append(f"{name!r} selects a base set and is only allowed in a "
                         f"dict / TOML file; use preset(name)")
            continue
        close = difflib.get_close_matches(name, list(field_names), n=3, cutoff=0.6)
        if close:
            parts.append(f"unknown parameter {name!r} (did you mean "
                         f"{' or '.join(repr(c) for c in close)}?)")
        else:
            parts.append(f"unknown parameter {name!r}")
            suggest_all = True
    msg = "; ".join(parts)
    if suggest_all:
        msg += "; known parameters: " + ", ".join(field_names)
    return msg


def check_names(mapping: Mapping[str, Any], field_names: Sequence[str],
                derived: Mapping[str, ParameterInfo]) -> None:
    """Every key of ``mapping`` is one of ``field_names``."""
    unknown = [k for k in mapping if k not in field_names]
    if unknown:
        value = mapping[unknown[0]]
        raise ParameterError(unknown_message(unknown, field_names, derived), unknown[0], value)


def check_type(name: str, value: Any, kind: type, info: ParameterInfo) -> Any:
    """Return ``value`` as the built-in ``kind`` or raise; bools are never numbers."""
    got = type(value).__name__
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected a bool (true or false) "
            f"{describe(info)}", name, value)
    if kind is str:
        if isinstance(value, str):
            return value
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected a string "
            f"{describe(info)}", name, value)
    is_bool = isinstance(value, bool) or got == "bool_"
    if kind is int:
        if isinstance(value, numbers.Integral) and not is_bool:
            return int(value)
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected an integer "
            f"{describe(info)}", name, value)
    if kind is float:
        if isinstance(value, numbers.Real) and not is_bool:
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(
                    f"{name} = {value!r} is not a finite number {describe(info)}", name, value)
            return value
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected a real number "
            f"(float or int) {describe(info)}", name, value)
    raise TypeError(f"unsupported field type {kind!r} of {name}")  # pragma: no cover


def check_allowed(name: str, value: Any, info: ParameterInfo) -> None:
    """``value`` lies in the allowed range, or is one of the allowed strings, of ``info``."""
    allowed = info.allowed
    if isinstance(allowed, Range) and not allowed.contains(value):
        raise ParameterError(
            f"{name} = {value!r} is outside the allowed {allowed.describe()} {describe(info)}",
            name, value)
    if isinstance(allowed, tuple) and value not in allowed:
        raise ParameterError(
            f"{name} = {value!r} is not one of the allowed values "
            f"{', '.join(repr(c) for c in allowed)} {describe(info)}", name, value)


def check_consistency(p, tolerance: float) -> None:
    """The rules between parameters of the set ``p``: J_cp = n_0S (to ``tolerance``
    relative to max(1, |n_0S|)), and an undeformed fibre below its locking stretch."""
    if abs(p.J_cp - p.n_0S) > tolerance * max(1.0, abs(p.n_0S)):
        raise ParameterError(
            f"J_cp = {p.J_cp!r} is inconsistent with n_0S = {p.n_0S!r}: the compaction point "
            f"is J_cp := n_0S (text after equ:free_energy_component_physical_chain_eq); "
            f"set J_cp equal to n_0S (J_cp = {p.n_0S!r})", "J_cp", p.J_cp)
    if p.tau_drain > 0.0 and p.f_res <= 0.0:
        raise ParameterError(
            f"tau_drain = {p.tau_drain!r} needs broken points to drain, but f_res = "
            f"{p.f_res!r}: a point is broken only with f_res > 0 (docs/parameters.md, "
            f"\"Loading past the peak force\"); set f_res > 0 or tau_drain = 0", "tau_drain",
            p.tau_drain)
    if p.crack_storage > 0.0 and p.f_res <= 0.0:
        raise ParameterError(
            f"crack_storage = {p.crack_storage!r} acts at broken points, but f_res = "
            f"{p.f_res!r}: a point is broken only with f_res > 0 (docs/parameters.md, "
            f"\"Loading past the peak force\"); set f_res > 0 or crack_storage = 0",
            "crack_storage", p.crack_storage)
    if 0.0 < p.permeability_cap < 2.0:
        raise ParameterError(
            f"permeability_cap = {p.permeability_cap!r} would cap the permeability of intact "
            f"material (J near 1; docs/parameters.md, \"Loading past the peak force\"); "
            f"use 0 (off) or a value >= 2 (5 lowers k at J = 1 by 0.19 % and caps it in opened "
            f"cells)",
            "permeability_cap", p.permeability_cap)
    # beta_0 = L^-1(Lambda_0/sqrt(n)) with Lambda_0 = lambda_sw0 at the undeformed state
    # (lambda_fm = 1) exists only below the locking stretch sqrt(n).
    if p.lambda_sw0 >= math.sqrt(p.n_monomer):
        raise ParameterError(
            f"n_monomer = {p.n_monomer!r} is too small for n_0S = {p.n_0S!r}: the undeformed "
            f"fibre stretch λ_sw0 = n_0S^(-1/3) = {p.lambda_sw0:.6g} must stay below the "
            f"locking stretch √n = {math.sqrt(p.n_monomer):.6g}; the allowed range is "
            f"n_monomer > n_0S^(-2/3) = {p.n_0S ** (-2.0 / 3.0):.6g}", "n_monomer", p.n_monomer)


def parse_value(name: str, text: str, kind: type, info: ParameterInfo) -> Any:
    """Parse ``text`` to ``kind`` (the type of the field ``name``): quotes around a string
    are dropped, booleans are true/false/1/0 (any case), numbers in decimal."""
    s = text.strip()
    if kind is str:
        if len(s) >= 2 and s[0] == s[-1] and s[0] in "'\"":
            s = s[1:-1]
        return s
    if kind is bool:
        low = s.lower()
        if low in _TRUE:
            return True
        if low in _FALSE:
            return False
        raise ParameterError(
            f"{name} = {text!r} cannot be parsed as a bool; allowed: true, false, 1, 0 "
            f"{describe(info)}", name, text)
    try:
        return int(s, 10) if kind is int else float(s)
    except ValueError:
        expected = "an integer" if kind is int else "a real number"
        raise ParameterError(
            f"{name} = {text!r} cannot be parsed as {expected} {describe(info)}",
            name, text) from None
