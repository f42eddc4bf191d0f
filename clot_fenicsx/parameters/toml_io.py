"""Parameter files: a flat TOML table of ``name = value``, one line per field with its unit,
symbol and meaning as a comment, and the derived quantities as comments at the end.

Values are written by ``tomli_w`` (a dependency of the package) and read by ``tomllib``;
``ClotParameters.to_toml`` / ``from_toml`` are the entry points.
"""

import tomllib
from typing import Any

import tomli_w

from .clot_parameters import _FIELD_NAMES, DERIVED, PARAMETER_INFO
from .info import PRESET_KEY, ParameterError
from .presets import PRESET_NAMES

__all__ = ["read_toml_string", "to_toml_string"]

_HEADER = (
    "# clot-fenicsx parameter set (units: mm, MPa, s; densities in t/mm³)",
    "# read with ClotParameters.from_toml(path) or `clot-fenicsx params --from FILE`",
    "",
)


def _assignment(name: str, value: Any) -> str:
    """``name = value`` in TOML (shortest round-trip repr of floats)."""
    return tomli_w.dumps({name: value}).strip()


def to_toml_string(params) -> str:
    """Flat TOML table of all fields of ``params``, one commented ``name = value`` line
    each, grouped as :data:`~clot_fenicsx.parameters.PARAMETER_INFO` groups them."""
    lines = list(_HEADER)
    group = None
    entries = [(n, _assignment(n, getattr(params, n))) for n in _FIELD_NAMES]
    vwidth = max(len(a) for _, a in entries)
    for name, assignment in entries:
        info = PARAMETER_INFO[name]
        if info.group != group:
            if group is not None:
                lines.append("")
            lines.append(f"# --- {info.group}")
            group = info.group
        lines.append(f"{assignment:<{vwidth}}  # [{info.unit}] {info.symbol}: {info.meaning}")
    lines += ["", "# derived (not read back):"]
    for name in DERIVED:
        info = PARAMETER_INFO[name]
        lines.append(f"#   {name} = {getattr(params, name):.6g}  [{info.unit}] {info.meaning}")
    return "\n".join(lines) + "\n"


def read_toml_string(text: str) -> dict[str, Any]:
    """The flat table of a parameter file's text (``preset`` key included, not applied).

    Invalid TOML, a text without any key (empty, or comments only) and nested tables are
    errors (:class:`~clot_fenicsx.parameters.ParameterError`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"invalid TOML: {exc}") from exc
    if not data:
        names = " | ".join(f'"{n}"' for n in PRESET_NAMES)
        raise ParameterError(
            f"no parameters (the file has no key); expected {PRESET_KEY} = {names} and/or "
            "parameter keys NAME = VALUE (e.g. b_S = 2.5); 'clot-fenicsx params --out FILE' "
            "writes a complete file")
    nested = [k for k, v in data.items() if isinstance(v, dict)]
    if nested:
        raise ParameterError(
            f"parameter files must be a flat table of name = value; found table(s) "
            f"{', '.join(f'[{k}]' for k in nested)}", nested[0], data[nested[0]])
    return data
