"""The fit's data file (``clot-fenicsx fit DATA.toml``, docs/fit.md): the measured curves, the
parameters to fit, the start and the bounds, read and checked before anything is computed.

Every error is a :class:`FitInputError` whose message starts with ``FILE:LINE:`` (the data
file, or the CSV file of a curve) and says what is wrong and what would be right.
"""

from __future__ import annotations

import csv
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..parameters import (
    DERIVED,
    PARAMETER_INFO,
    PRESET_NAMES,
    ClotParameters,
    ParameterError,
    Range,
    preset,
)
from ..parameters.validation import unknown_message

__all__ = ["CONDITIONS", "DAMAGE_PARAMETERS", "STRESS_UNITS", "Curve", "FitInput",
           "FitInputError", "read_fit_input", "softening_drop"]

#: Drainage conditions of a uniaxial curve (the material-point driver's load cases).
CONDITIONS = ("undrained", "drained")
#: Stress units of a curve and their factor to MPa.
STRESS_UNITS = {"MPa": 1.0, "kPa": 1e-3, "Pa": 1e-6}
#: Parameters of the damage law: fitted only if a curve reaches the softening branch.
DAMAGE_PARAMETERS = ("Y0_fib", "Y0_m", "b_S", "d_cri", "varpi", "hbar")
#: A curve reaches the softening branch when its stress falls by at least this fraction of
#: its maximum after the maximum.
SOFTENING_DROP = 0.05

_TOP_KEYS = {"start", "initial", "parameters", "log_parameters", "bounds", "curve",
             "max_evaluations", "stretch_increment"}
_CURVE_KEYS = {"name", "test", "condition", "stretch_rate", "time_column", "file",
               "stretch_column", "stress_column", "stress_unit", "weight", "stretch", "stress",
               "time"}


class FitInputError(ValueError):
    """Bad fit input: ``FILE:LINE: what is wrong; what is allowed``."""


@dataclass
class Curve:
    """One measured uniaxial curve: nominal (first Piola) stress in MPa at increasing
    stretches, with the time of each point (from the stretch rate or a time column)."""

    name: str
    condition: str
    stretch: np.ndarray
    stress: np.ndarray  # MPa
    time: np.ndarray  # s, from rest (stretch 1 at t = 0)
    weight: float = 1.0
    source: str = ""

    @property
    def scale(self) -> float:
        """The curve's stress range (max - min, MPa): its residuals are divided by it."""
        return float(np.ptp(self.stress)) or float(np.max(np.abs(self.stress))) or 1.0


@dataclass
class FitInput:
    """Everything the fit needs, checked."""

    path: Path
    start: ClotParameters
    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    log: np.ndarray  # bool per parameter: fitted as ln(p)
    curves: list[Curve]
    max_evaluations: int = 100
    stretch_increment: float = 0.005
    warnings: list[str] = field(default_factory=list)


def softening_drop(curve: Curve) -> float:
    """How far the stress falls after its maximum, as a fraction of the maximum."""
    i = int(np.argmax(curve.stress))
    peak = curve.stress[i]
    return float((peak - np.min(curve.stress[i:])) / peak) if peak > 0 else 0.0


# ---------------------------------------------------------------------- reading
def _line_of(text: str, needle: str, start_line: int = 1) -> int:
    """The first line (1-based, from ``start_line``) that contains ``needle``; else 1."""
    for k, line in enumerate(text.splitlines()[start_line - 1:], start=start_line):
        if needle in line.split("#", 1)[0]:
            return k
    return 1


class _Where:
    """``FILE:LINE:`` prefixes for the keys of the data file."""

    def __init__(self, path: Path, text: str):
        self.path, self.text = path, text
        self.curve_lines = [k for k, line in enumerate(text.splitlines(), start=1)
                            if line.strip().startswith("[[curve]]")]

    def __call__(self, key: str, curve: int | None = None, section: str | None = None) -> str:
        start = self.curve_lines[curve] if curve is not None and curve < len(
            self.curve_lines) else 1
        if section is not None:
            start = _line_of(self.text, f"[{section}]")
        return f"{self.path}:{_line_of(self.text, key, start)}"

    def error(self, key: str, message: str, curve: int | None = None,
              section: str | None = None) -> FitInputError:
        return FitInputError(f"{self(key, curve, section)}: {message}")


def read_fit_input(path) -> FitInput:
    """Read and check the data file ``path`` (TOML, docs/fit.md)."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as err:
        raise FitInputError(f"{path}: cannot be read ({err.strerror or err})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise FitInputError(f"{path}:{getattr(err, 'lineno', 1)}: not valid TOML: {err}") from None
    where = _Where(path, text)
    unknown = sorted(set(doc) - _TOP_KEYS)
    if unknown:
        raise where.error(unknown[0], f"unknown key {unknown[0]!r}; allowed: "
                          f"{', '.join(sorted(_TOP_KEYS))}")
    start = _start(doc.get("start", "middle"), path, where)
    names = _names(doc, where)
    start = _initial(doc, names, start, where)
    curves = [_curve(c, k, path, where) for k, c in enumerate(_curve_tables(doc, where))]
    lower, upper = _bounds(doc, names, start, where)
    log = np.array([_use_log(doc, n, lo, where) for n, lo in zip(names, lower)])
    fit = FitInput(path=path, start=start, names=names, lower=lower, upper=upper, log=log,
                   curves=curves,
                   max_evaluations=_positive_int(doc, "max_evaluations", 100, where),
                   stretch_increment=_positive_float(doc, "stretch_increment", 0.005, where))
    _check_damage_parameters(fit, where)
    return fit


def _start(value, path: Path, where: _Where) -> ClotParameters:
    if not isinstance(value, str):
        raise where.error("start", f"start = {value!r}: give a preset name "
                          f"({', '.join(PRESET_NAMES)}) or a parameter file (TOML)")
    if value in PRESET_NAMES:
        return preset(value)
    file = (path.parent / value) if not Path(value).is_absolute() else Path(value)
    if not file.is_file():
        raise where.error("start", f"start = {value!r} is neither a preset "
                          f"({', '.join(PRESET_NAMES)}) nor an existing parameter file "
                          f"(looked for {file})")
    try:
        return ClotParameters.from_toml(file)
    except (ParameterError, tomllib.TOMLDecodeError) as err:
        raise where.error("start", f"start file {file}: {err}") from None


def _initial(doc, names, start: ClotParameters, where: _Where) -> ClotParameters:
    """The start set with the ``[initial]`` values of fitted parameters."""
    initial = doc.get("initial", {})
    if not isinstance(initial, dict):
        raise where.error("initial", "initial must be a table: [initial] name = value")
    for n, v in initial.items():
        if n not in names:
            raise where.error(n, f"initial value for {n!r}, which is not in parameters",
                              section="initial")
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise where.error(n, f"initial {n} = {v!r} must be a number", section="initial")
    try:
        return start.replace(**{n: float(v) for n, v in initial.items()})
    except ParameterError as err:
        raise where.error(err.name or "initial", f"initial: {err}") from None


def _names(doc, where: _Where) -> tuple[str, ...]:
    names = doc.get("parameters")
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise where.error("parameters", "parameters must be a non-empty list of parameter "
                          "names, e.g. parameters = [\"mu_fib\", \"phi_fib\"]")
    fields = [n for n, info in PARAMETER_INFO.items() if n not in DERIVED]
    for n in names:
        if n not in PARAMETER_INFO or n in DERIVED:
            raise where.error(n, unknown_message([n], fields, {d: PARAMETER_INFO[d]
                                                               for d in DERIVED}))
        if not isinstance(PARAMETER_INFO[n].allowed, Range):
            raise where.error(n, f"parameter {n!r} is an option "
                              f"({PARAMETER_INFO[n].allowed_text()}), not a number to fit")
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise where.error(dup, f"parameter {dup!r} is listed twice")
    return tuple(names)


def _curve_tables(doc, where: _Where) -> list:
    curves = doc.get("curve")
    if not isinstance(curves, list) or not curves:
        raise where.error("curve", "no [[curve]] tables: give at least one measured curve")
    return curves


def _bounds(doc, names, start, where: _Where):
    given = doc.get("bounds", {})
    if not isinstance(given, dict):
        raise where.error("bounds", "bounds must be a table: [bounds] name = [lower, upper]")
    extra = sorted(set(given) - set(names))
    if extra:
        raise where.error(extra[0], f"bounds for {extra[0]!r}, which is not in parameters",
                          section="bounds")
    lower, upper = [], []
    for n in names:
        allowed: Range = PARAMETER_INFO[n].allowed
        lo = -math.inf if allowed.lo is None else allowed.lo
        hi = math.inf if allowed.hi is None else allowed.hi
        if n in given:
            b = given[n]
            if (not isinstance(b, list) or len(b) != 2
                    or not all(isinstance(x, (int, float)) for x in b) or not b[0] < b[1]):
                raise where.error(n, f"bounds of {n!r} = {b!r}: give [lower, upper] with "
                                  f"lower < upper", section="bounds")
            if not (allowed.contains(b[0]) or b[0] == allowed.lo) or not (
                    allowed.contains(b[1]) or b[1] == allowed.hi):
                raise where.error(n, f"bounds of {n!r} = {b!r} are outside its allowed "
                                  f"{allowed.describe()}", section="bounds")
            lo, hi = float(b[0]), float(b[1])
        value = float(getattr(start, n))
        if not lo <= value <= hi:
            raise where.error(n, f"the start value {n} = {value:g} is outside its bounds "
                              f"[{lo:g}, {hi:g}]")
        lower.append(lo)
        upper.append(hi)
    return np.array(lower), np.array(upper)


def _use_log(doc, name, lower, where: _Where) -> bool:
    log = doc.get("log_parameters", True)
    if not isinstance(log, bool):
        raise where.error("log_parameters", f"log_parameters = {log!r} must be true or false")
    return bool(log) and lower >= 0.0


def _positive_int(doc, key, default, where: _Where) -> int:
    v = doc.get(key, default)
    if isinstance(v, bool) or not isinstance(v, int) or v < 1:
        raise where.error(key, f"{key} = {v!r} must be a whole number >= 1")
    return v


def _positive_float(doc, key, default, where: _Where) -> float:
    v = doc.get(key, default)
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v < math.inf:
        raise where.error(key, f"{key} = {v!r} must be a number > 0")
    return float(v)


def _check_damage_parameters(fit: FitInput, where: _Where) -> None:
    damage = [n for n in fit.names if n in DAMAGE_PARAMETERS]
    if damage and not any(softening_drop(c) >= SOFTENING_DROP for c in fit.curves):
        raise where.error(damage[0], f"{damage[0]!r} is a damage parameter: it can be fitted "
                          f"only from a curve that reaches the softening branch (stress falling "
                          f"by >= {SOFTENING_DROP:.0%} after its maximum), and none does")


# ---------------------------------------------------------------------- one curve
def _curve(table, k: int, path: Path, where: _Where) -> Curve:
    if not isinstance(table, dict):
        raise where.error("[[curve]]", "each [[curve]] must be a table", k)
    unknown = sorted(set(table) - _CURVE_KEYS)
    if unknown:
        raise where.error(unknown[0], f"curve {k + 1}: unknown key {unknown[0]!r}; allowed: "
                          f"{', '.join(sorted(_CURVE_KEYS))}", k)
    name = str(table.get("name", f"curve{k + 1}"))
    test = table.get("test", "uniaxial")
    if test != "uniaxial":
        raise where.error("test", f"curve {name!r}: test = {test!r}; allowed: 'uniaxial'", k)
    condition = table.get("condition")
    if condition not in CONDITIONS:
        raise where.error("condition" if "condition" in table else "[[curve]]",
                          f"curve {name!r}: condition = {condition!r}; allowed: "
                          f"{', '.join(map(repr, CONDITIONS))}", k)
    unit = table.get("stress_unit", "MPa")
    if unit not in STRESS_UNITS:
        raise where.error("stress_unit", f"curve {name!r}: stress_unit = {unit!r}; allowed: "
                          f"{', '.join(STRESS_UNITS)}", k)
    weight = table.get("weight", 1.0)
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not weight > 0:
        raise where.error("weight", f"curve {name!r}: weight = {weight!r} must be > 0", k)
    stretch, stress, time, source, line_of_row = _columns(table, name, k, path, where)
    _check_values(stretch, stress, time, name, source, line_of_row)
    if time is None:
        rate = table.get("stretch_rate")
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (
                0 < rate < math.inf):
            raise where.error("stretch_rate" if "stretch_rate" in table else "[[curve]]",
                              f"curve {name!r}: stretch_rate = {rate!r} must be a number "
                              f"> 0 (1/s), or give a time column", k)
        time = (stretch - 1.0) / float(rate)
    return Curve(name=name, condition=condition, stretch=stretch,
                 stress=stress * STRESS_UNITS[unit], time=time, weight=float(weight),
                 source=source)


def _columns(table, name, k, path: Path, where: _Where):
    """(stretch, stress, time or None, source, line of row i) from the CSV or inline."""
    if "file" in table:
        return _csv_columns(table, name, k, path, where)
    if "stretch" not in table or "stress" not in table:
        raise where.error("[[curve]]", f"curve {name!r}: give file = \"data.csv\" or inline "
                          f"stretch = [...] and stress = [...]", k)
    cols = []
    for key in ("stretch", "stress", "time"):
        v = table.get(key)
        if v is None:
            cols.append(None)
            continue
        if not isinstance(v, list) or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise where.error(key, f"curve {name!r}: {key} must be a list of numbers", k)
        cols.append(np.array(v, dtype=float))
    line = where(name if "name" in table else "[[curve]]", k)
    source = line.rsplit(":", 1)[0]
    first = int(line.rsplit(":", 1)[1])
    return cols[0], cols[1], cols[2], source, lambda i: first


def _csv_columns(table, name, k, path: Path, where: _Where):
    file = path.parent / str(table["file"])
    columns = {key: table.get(key) for key in ("stretch_column", "stress_column", "time_column")}
    for key in ("stretch_column", "stress_column"):
        if not isinstance(columns[key], str):
            raise where.error("file", f"curve {name!r}: give {key} = the name of the "
                              f"column in {table['file']}", k)
    try:
        with open(file, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as err:
        raise where.error("file", f"curve {name!r}: {file} cannot be read "
                          f"({err.strerror or err})", k) from None
    if not rows:
        raise FitInputError(f"{file}:1: empty file; expected a header line with the columns")
    header = [h.strip() for h in rows[0]]
    index = {}
    for key, col in columns.items():
        if col is None:
            continue
        if col not in header:
            raise FitInputError(f"{file}:1: no column {col!r} ({key} of curve {name!r}); "
                                f"the columns are {', '.join(map(repr, header))}")
        index[key] = header.index(col)
    values = {key: [] for key in index}
    lines = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        for key, j in index.items():
            try:
                values[key].append(float(row[j]))
            except (ValueError, IndexError):
                cell = row[j] if j < len(row) else "(missing)"
                raise FitInputError(f"{file}:{lineno}: column {header[j]!r} = {cell!r} is "
                                    f"not a number") from None
        lines.append(lineno)
    if not lines:
        raise FitInputError(f"{file}:2: no data rows after the header")
    arr = {key: np.array(v) for key, v in values.items()}
    return (arr["stretch_column"], arr["stress_column"], arr.get("time_column"), str(file),
            lambda i: lines[i])


def _check_values(stretch, stress, time, name, source, line_of_row) -> None:
    if stretch.size != stress.size or (time is not None and time.size != stretch.size):
        raise FitInputError(f"{source}:{line_of_row(0)}: curve {name!r}: stretch, stress "
                            f"(and time) must have the same length")
    if stretch.size < 3:
        raise FitInputError(f"{source}:{line_of_row(0)}: curve {name!r}: {stretch.size} "
                            f"points; at least 3 are needed")
    for label, arr in (("stretch", stretch), ("stress", stress), ("time", time)):
        if arr is not None and not np.all(np.isfinite(arr)):
            i = int(np.argmin(np.isfinite(arr)))
            raise FitInputError(f"{source}:{line_of_row(i)}: curve {name!r}: {label} "
                                f"{arr[i]} is not a finite number")
    if stretch[0] < 1.0:
        raise FitInputError(f"{source}:{line_of_row(0)}: curve {name!r}: stretch "
                            f"{stretch[0]:g} < 1; the fit takes tension curves from rest "
                            f"(stretch >= 1)")
    bad = np.nonzero(np.diff(stretch) <= 0.0)[0]
    if bad.size:
        i = int(bad[0]) + 1
        raise FitInputError(f"{source}:{line_of_row(i)}: curve {name!r}: stretch "
                            f"{stretch[i]:g} after {stretch[i - 1]:g}: the stretch must "
                            f"increase from point to point")
    if time is not None:
        bad = np.nonzero(np.diff(time) <= 0.0)[0]
        if bad.size or time[0] < 0:
            i = int(bad[0]) + 1 if bad.size else 0
            raise FitInputError(f"{source}:{line_of_row(i)}: curve {name!r}: time "
                                f"{time[i]:g} s: the time must be >= 0 and increase (a "
                                f"curve whose rate is zero cannot be fitted)")
