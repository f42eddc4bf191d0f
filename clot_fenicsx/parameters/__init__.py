"""Material and model parameters of the blood-clot fracture model.

One immutable, validated parameter set, :class:`ClotParameters`, holds every parameter of
the paper (``paper/clot_fracture_model.tex``: the parameter list at the end of Section 3,
table ``table:parameter_whole_blood_clot`` in Section 4, and the constants fixed in the
text), plus the two modelling options of docs/model.md and two softening controls
of failure (``tau_d``, ``f_res``; not in the paper, see ``docs/parameters.md``).

Units are **mm, MPa, s** throughout, hence forces in N, energies per volume in MPa and
densities in t/mm³ (1 g/cm³ = 1e-9 t/mm³).

Every field carries a :class:`ParameterInfo` in its dataclass metadata (symbol, unit,
meaning, source, allowed range); :data:`PARAMETER_INFO` exposes them by name, and
:meth:`ClotParameters.fields_table` lists them (``clot-fenicsx params`` prints the table).

Typical use::

    from clot_fenicsx.parameters import ClotParameters, preset

    p = preset("low")                              # table values, n_fib = 0.15
    p = p.replace(b_S=2.5, cd0_over_beta=0.02)     # plate example, Sec. 4.1
    p = p.with_overrides({"swelling": "current"})  # strings are parsed (CLI --set)
    p.to_toml("clot.toml")
    q = ClotParameters.from_toml("clot.toml")      # q == p

Invalid values raise :class:`ParameterError` (a :class:`ValueError`) whose message names
the parameter, the value given and what is allowed.

The package, by job: :mod:`.info` (metadata, ranges, the error), :mod:`.validation` (the
checks and the parsing of string values), :mod:`.clot_parameters` (the parameter set),
:mod:`.presets` (the named sets), :mod:`.toml_io` (parameter files). It imports the standard
library and ``tomli_w`` (writing TOML) only; the ``NAME=VALUE`` parsing and the table
printing of the command line are in :mod:`clot_fenicsx.commands.params`.
"""

from .clot_parameters import DERIVED, PARAMETER_INFO, ClotParameters, ParameterRow, parameter_info
from .info import (
    ANY,
    AT_LEAST_ONE,
    CLOSED_UNIT,
    J_CP_TOLERANCE,
    NON_NEGATIVE,
    OPEN_UNIT,
    POSITIVE,
    PRESET_KEY,
    SWELLING_CHOICES,
    SWITCH_STRETCH_CHOICES,
    TABLE,
    UNIT_LEFT_OPEN,
    UNIT_RIGHT_OPEN,
    ParameterError,
    ParameterInfo,
    Range,
)
from .presets import DEFAULT_PRESET, PRESET_NAMES, PRESETS, SOFTENING_CONTROL, preset

__all__ = [
    "ANY",
    "AT_LEAST_ONE",
    "CLOSED_UNIT",
    "DEFAULT_PRESET",
    "DERIVED",
    "SOFTENING_CONTROL",
    "J_CP_TOLERANCE",
    "NON_NEGATIVE",
    "OPEN_UNIT",
    "PARAMETER_INFO",
    "POSITIVE",
    "PRESETS",
    "PRESET_KEY",
    "PRESET_NAMES",
    "SWELLING_CHOICES",
    "SWITCH_STRETCH_CHOICES",
    "TABLE",
    "UNIT_LEFT_OPEN",
    "UNIT_RIGHT_OPEN",
    "ClotParameters",
    "ParameterError",
    "ParameterInfo",
    "ParameterRow",
    "Range",
    "parameter_info",
    "preset",
]
