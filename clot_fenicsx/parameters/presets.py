"""The named parameter sets of the paper (low / middle / high fibrin content) and the
overrides of the numerical softening control used by the fracture demos."""

import types
from collections.abc import Mapping

from .clot_parameters import ClotParameters
from .info import PRESET_KEY, ParameterError

__all__ = ["DEFAULT_PRESET", "SOFTENING_CONTROL", "PRESETS", "PRESET_KEY",
           "PRESET_NAMES", "preset"]

#: Overrides that switch on the softening control for fracture runs past
#: the peak force (docs/parameters.md, "Loading past the peak force"):
#: ``preset("middle").with_overrides(SOFTENING_CONTROL)``. tau_d is for a load-point
#: speed of 0.5 mm/s (the demos scale it with the rate, ``cases.model_parameters``): 0.0125 s,
#: 0.00625 mm of travel, is where halving it moves the paper-resolution plate's peak force by
#: less than 1 % (-0.74 %; the earlier 0.1 s put it 14 % above the limit tau_d -> 0,
#: docs/full-runs.md, "How small are the softening controls at this resolution").
SOFTENING_CONTROL = {"tau_d": 0.0125, "degrade_compaction": False, "f_res": 3e-3,
                     "tau_drain": 1e-3, "residual_convex": True}

#: Name of the preset that equals ``ClotParameters()``.
DEFAULT_PRESET = "middle"

#: Fibrin content of whole blood clots, table:parameter_whole_blood_clot / Fig. 14.
_N_FIB = {"low": 0.15, "middle": 0.35, "high": 0.643}

#: Preset name -> parameter set (all table values; they differ only in n_fib).
PRESETS: Mapping[str, ClotParameters] = types.MappingProxyType(
    {name: ClotParameters(n_fib=n_fib) for name, n_fib in _N_FIB.items()})

#: Allowed preset names, in order of increasing fibrin content.
PRESET_NAMES: tuple[str, ...] = tuple(PRESETS)


def preset(name: str) -> ClotParameters:
    """The parameter set of a preset: ``"low"``, ``"middle"`` or ``"high"`` fibrin content."""
    try:
        return PRESETS[name]
    except (KeyError, TypeError):
        raise ParameterError(
            f"preset = {name!r} is not a known preset; allowed: "
            f"{', '.join(repr(n) for n in PRESET_NAMES)}", PRESET_KEY, name) from None
