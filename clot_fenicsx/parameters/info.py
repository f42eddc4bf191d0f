"""What a parameter is and what it may be: :class:`ParameterInfo` (symbol, unit, meaning,
source, group, allowed values), the allowed ranges (:class:`Range`), the allowed strings of
the options, and the error every invalid value raises (:class:`ParameterError`).

Standard library only; nothing here knows the parameter set itself.
"""

from dataclasses import dataclass
from typing import Any

__all__ = [
    "AT_LEAST_ONE",
    "ANY",
    "CLOSED_UNIT",
    "J_CP_TOLERANCE",
    "NON_NEGATIVE",
    "OPEN_UNIT",
    "POSITIVE",
    "PRESET_KEY",
    "SWELLING_CHOICES",
    "SWITCH_STRETCH_CHOICES",
    "TABLE",
    "UNIT_LEFT_OPEN",
    "UNIT_RIGHT_OPEN",
    "ParameterError",
    "ParameterInfo",
    "Range",
]

#: Tolerance of the consistency check J_cp = n_0S (relative to max(1, |n_0S|)).
J_CP_TOLERANCE = 1e-12

#: Allowed values of the ``swelling`` option (docs/model.md reading 3).
SWELLING_CHOICES = ("reference", "current")

#: Allowed values of the ``switch_stretch`` option: the fibre stretch Lambda_0 that the
#: compression switches H, H_TC^fib and H_TCA compare with 1 and Lambda_cri (docs/model.md
#: readings 4, 9, 17 and "Compression").
SWITCH_STRETCH_CHOICES = ("as_formed", "dry", "principal")

#: Reserved key of dicts / TOML files that selects the base preset.
PRESET_KEY = "preset"

#: The paper's parameter table, cited as the source of most values.
TABLE = "table:parameter_whole_blood_clot"


class ParameterError(ValueError):
    """An invalid, unknown or ill-typed model parameter.

    The message names the parameter, the value given and what is allowed. ``name`` and
    ``value`` are kept as attributes (``None`` when the error concerns several keys).
    """

    def __init__(self, message: str, name: str | None = None, value: Any = None):
        ValueError.__init__(self, message)
        self.name = name
        self.value = value


@dataclass(frozen=True, slots=True)
class Range:
    """An interval of allowed real values; ``None`` bounds are unbounded."""

    lo: float | None = None
    hi: float | None = None
    lo_closed: bool = False
    hi_closed: bool = False

    def contains(self, x: float) -> bool:
        if self.lo is not None and not (x >= self.lo if self.lo_closed else x > self.lo):
            return False
        if self.hi is not None and not (x <= self.hi if self.hi_closed else x < self.hi):
            return False
        return True

    def describe(self) -> str:
        """E.g. ``open interval (0, 1)``, ``range > 0``."""
        lo, hi = _fmt_bound(self.lo), _fmt_bound(self.hi)
        if self.lo is not None and self.hi is not None:
            kind = {
                (False, False): "open interval",
                (True, True): "closed interval",
            }.get((self.lo_closed, self.hi_closed), "half-open interval")
            left, right = "[" if self.lo_closed else "(", "]" if self.hi_closed else ")"
            return f"{kind} {left}{lo}, {hi}{right}"
        if self.lo is not None:
            return f"range {'≥' if self.lo_closed else '>'} {lo}"
        if self.hi is not None:
            return f"range {'≤' if self.hi_closed else '<'} {hi}"
        return "range of finite numbers"


def _fmt_bound(x: float | None) -> str:
    if x is None:
        return ""
    return str(int(x)) if float(x).is_integer() else repr(x)


POSITIVE = Range(lo=0.0)
NON_NEGATIVE = Range(lo=0.0, lo_closed=True)
OPEN_UNIT = Range(lo=0.0, hi=1.0)
UNIT_LEFT_OPEN = Range(lo=0.0, hi=1.0, hi_closed=True)  # (0, 1]
CLOSED_UNIT = Range(lo=0.0, hi=1.0, lo_closed=True, hi_closed=True)
UNIT_RIGHT_OPEN = Range(lo=0.0, hi=1.0, lo_closed=True)  # [0, 1)
AT_LEAST_ONE = Range(lo=1.0, lo_closed=True)
ANY = Range()


@dataclass(frozen=True, slots=True)
class ParameterInfo:
    """Documentation and validation rule of one parameter."""

    symbol: str  #: symbol in the paper (unicode)
    unit: str  #: unit in the mm-MPa-s system, "-" if dimensionless
    meaning: str  #: one-line description
    source: str  #: where the value comes from (table / text / docs/model.md reading)
    #: constituents | fibrin | cells | damage | constants | options | softening_control | derived
    group: str
    allowed: Range | tuple[str, ...] | None = None  #: range or allowed strings

    def allowed_text(self) -> str:
        if isinstance(self.allowed, Range):
            return self.allowed.describe()
        if isinstance(self.allowed, tuple):
            return "one of " + ", ".join(repr(c) for c in self.allowed)
        return "true or false"
