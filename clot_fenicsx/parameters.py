"""Material and model parameters of the blood-clot fracture model.

One immutable, validated parameter set, :class:`ClotParameters`, holds every parameter of
the paper (``paper/clot_fracture_model.tex``: the parameter list at the end of Section 3,
table ``table:parameter_whole_blood_clot`` in Section 4, and the constants fixed in the
text), plus the two modelling options of ``MODEL-NOTES.md`` and two numerical regularisations
of failure (``tau_d``, ``f_res``; not in the paper, see ``docs/parameters.md``).

Units are **mm, MPa, s** throughout, hence forces in N, energies per volume in MPa and
densities in t/mm³ (1 g/cm³ = 1e-9 t/mm³).

Every field carries a :class:`ParameterInfo` in its dataclass metadata (symbol, unit,
meaning, source, allowed range); :data:`PARAMETER_INFO` exposes them by name, and
:meth:`ClotParameters.fields_table` / :meth:`ClotParameters.format_table` print them.

Typical use::

    from clot_fenicsx.parameters import ClotParameters, preset

    p = preset("low")                              # table values, n_fib = 0.15
    p = p.replace(b_S=2.5, cd0_over_beta=0.02)     # plate example, Sec. 4.1
    p = p.with_overrides({"swelling": "current"})  # strings are parsed (CLI --set)
    p.to_toml("clot.toml")
    q = ClotParameters.from_toml("clot.toml")      # q == p

Invalid values raise :class:`ParameterError` (a :class:`ValueError`) whose message names
the parameter, the value given and what is allowed.

This module imports only the standard library; ``tomli_w`` is used for writing TOML values
when installed, otherwise a built-in writer (flat ``key = value`` tables only) is used.
"""

import dataclasses
import difflib
import math
import numbers
import os
import tomllib
import types
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

try:  # optional, only for writing TOML values
    import tomli_w as _tomli_w
except ImportError:  # pragma: no cover - depends on the environment
    _tomli_w = None

__all__ = [
    "DEFAULT_PRESET",
    "DERIVED",
    "FRACTURE_REGULARISATION",
    "PARAMETER_INFO",
    "PRESETS",
    "PRESET_NAMES",
    "ClotParameters",
    "ParameterError",
    "ParameterInfo",
    "ParameterRow",
    "parameter_info",
    "parse_assignment",
    "parse_assignments",
    "preset",
]

#: Tolerance of the consistency check J_cp = n_0S (relative to max(1, |n_0S|)).
J_CP_TOLERANCE = 1e-12

#: Allowed values of the ``swelling`` option (MODEL-NOTES item 3).
SWELLING_CHOICES = ("reference", "current")

#: Allowed values of the ``switch_stretch`` option: the fibre stretch Lambda_0 that the
#: compression switches H, H_TC^fib and H_TCA compare with 1 and Lambda_cri (MODEL-NOTES
#: items 4, 9, 17; docs/model.md, "Compression").
SWITCH_STRETCH_CHOICES = ("as_formed", "dry", "principal")

#: Overrides that switch on the numerical regularisation of failure for fracture runs past
#: the peak force (docs/parameters.md, "Loading past the peak force"):
#: ``preset("middle").with_overrides(FRACTURE_REGULARISATION)``.
FRACTURE_REGULARISATION = {"tau_d": 0.1, "degrade_compaction": False, "f_res": 3e-3}

#: Reserved key of dicts / TOML files that selects the base preset.
PRESET_KEY = "preset"


class ParameterError(ValueError):
    """An invalid, unknown or ill-typed model parameter.

    The message names the parameter, the value given and what is allowed. ``name`` and
    ``value`` are kept as attributes (``None`` when the error concerns several keys).
    """

    def __init__(self, message: str, name: str | None = None, value: Any = None):
        ValueError.__init__(self, message)
        self.name = name
        self.value = value


# --------------------------------------------------------------------------------------
# Field metadata and allowed ranges
# --------------------------------------------------------------------------------------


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
    source: str  #: where the value comes from (table / text / MODEL-NOTES item)
    #: constituents | fibrin | cells | damage | constants | options | regularisation | derived
    group: str
    allowed: Range | tuple[str, ...] | None = None  #: range or allowed strings

    def allowed_text(self) -> str:
        if isinstance(self.allowed, Range):
            return self.allowed.describe()
        if isinstance(self.allowed, tuple):
            return "one of " + ", ".join(repr(c) for c in self.allowed)
        return "true or false"


def _param(default, symbol, unit, meaning, source, group, allowed=None):
    info = ParameterInfo(symbol, unit, meaning, source, group, allowed)
    return field(default=default, metadata={"info": info})


TABLE = "table:parameter_whole_blood_clot"


# --------------------------------------------------------------------------------------
# The parameter set
# --------------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True, kw_only=True)
class ClotParameters:
    """All parameters of the clot fracture model; defaults are the ``middle`` preset.

    Units mm, MPa, s (densities t/mm³). Each field's metadata (``PARAMETER_INFO[name]``)
    gives symbol, unit, meaning, source and allowed range. Instances are immutable and
    validated on construction; use :meth:`replace` or :meth:`with_overrides` to vary them.
    """

    # ---- constituents (Sec. 3 parameter list; table) --------------------------------
    rho_SR: float = _param(
        1.4e-9, "ρ^SR", "t/mm³", "realistic (true) density of the solid constituent",
        f"{TABLE}: 1.4 g/cm³", "constituents", POSITIVE)
    rho_FR: float = _param(
        1.0e-9, "ρ^FR", "t/mm³", "realistic (true) density of the fluid (interstitial water)",
        f"{TABLE}: 1.0 g/ml", "constituents", POSITIVE)
    n_fib: float = _param(
        0.35, "n^fib", "-", "volume fraction of the fibrin network in the solid phase",
        f"{TABLE}: 0.15 / 0.35 / 0.643 (low / middle / high, Fig. 14)", "constituents",
        OPEN_UNIT)
    n_0S: float = _param(
        0.526, "n_0S^S", "-", "initial solid volume fraction (solid reference configuration)",
        f"{TABLE}", "constituents", OPEN_UNIT)

    # ---- fibrin network --------------------------------------------------------------
    mu_fib: float = _param(
        0.0123, "μ^fib", "MPa", "equilibrium shear modulus of the fibrin network (N_t0 k_b T)",
        f"{TABLE}", "fibrin", POSITIVE)
    lambda_fib: float = _param(
        0.0185, "λ_l^fib", "MPa", "equilibrium Lamé parameter of the fibrin network",
        f"{TABLE}", "fibrin", POSITIVE)
    mu_e_fib: float = _param(
        0.0101, "μ^e,fib", "MPa", "non-equilibrium shear modulus of the fibrin network",
        f"{TABLE}", "fibrin", POSITIVE)
    lambda_e_fib: float = _param(
        0.0151, "λ_l^e,fib", "MPa", "non-equilibrium Lamé parameter of the fibrin network",
        f"{TABLE}", "fibrin", POSITIVE)
    n_monomer: int = _param(
        216, "n", "-", "number of fibrin monomers (Kuhn segments) per fibre",
        f"{TABLE}", "fibrin", AT_LEAST_ONE)
    phi_fib: float = _param(
        0.1058, "φ^fib", "MPa·s", "viscosity of the fibrin network (viscous flow of B_e)",
        f"{TABLE}", "fibrin", POSITIVE)
    E_fm_ratio: float = _param(
        3.0, "Ē_fm/(n μ^fib)", "-", "normalised monomer modulus; Ē_fm := N_t0 n E_fm",
        f"{TABLE}", "fibrin", POSITIVE)
    H_fm: float = _param(
        0.01, "H_fm", "MPa·s", "viscosity of the fibrin monomer stretch λ_fm evolution",
        f"{TABLE} (printed '-'); unit MPa·s per MODEL-NOTES item 10", "fibrin", POSITIVE)
    J_cp: float = _param(
        0.526, "J_cp", "-", "volume ratio J_S at the compaction point (J_cp := n_0S)",
        f"{TABLE}; text after equ:free_energy_component_physical_chain_eq", "fibrin",
        OPEN_UNIT)

    # ---- blood cells -----------------------------------------------------------------
    mu_m: float = _param(
        0.0003077, "μ^m", "MPa", "shear modulus of the blood cells",
        f"{TABLE}; MODEL-NOTES item 13", "cells", POSITIVE)
    lambda_m: float = _param(
        0.0004615, "λ_l^m", "MPa", "Lamé parameter of the blood cells",
        f"{TABLE}; MODEL-NOTES item 13", "cells", POSITIVE)

    # ---- damage and non-local regularisation -----------------------------------------
    cd0_over_beta: float = _param(
        0.0289, "c_d0/β_d", "mm²", "normalised initial regularisation parameter of Ȳ_eqv",
        f"{TABLE} (0.02 in the plate example, Sec. 4.1); MODEL-NOTES item 15", "damage",
        NON_NEGATIVE)
    h: float = _param(
        1e-10, "h", "-", "coupling modulus between local and non-local driving force",
        f"{TABLE}; MODEL-NOTES item 15", "damage", POSITIVE)
    d_cri: float = _param(
        0.8, "d_cri", "-", "critical damage value (d̃ = d/d_cri)",
        f"{TABLE}", "damage", OPEN_UNIT)
    b_S: float = _param(
        0.07, "b^S", "-", "damage development (resistance evolution) parameter",
        f"{TABLE} (2.5 in the plate example, Sec. 4.1)", "damage", POSITIVE)
    Y0_fib: float = _param(
        0.0020, "Y_0^fib", "MPa", "initial damage resistance of the fibrin fibres",
        f"{TABLE}; MODEL-NOTES item 7", "damage", POSITIVE)
    Y0_m: float = _param(
        0.00025, "Y_0^m", "MPa", "initial damage resistance of the blood cells",
        f"{TABLE}; MODEL-NOTES item 7", "damage", POSITIVE)
    varpi: float = _param(
        0.2, "ϖ", "-", "weight of the blood-cell contribution to Y_eqv",
        f"{TABLE}; equ:equivalent_driving_force", "damage", NON_NEGATIVE)
    hbar: float = _param(
        1.1, "ħ", "-", "exponent of the volume fractions in Y_eqv",
        f"{TABLE}; equ:equivalent_driving_force", "damage", ANY)
    hbar_TC: float = _param(
        0.0, "ħ_TC^fib", "-", "damage switch H_TC^fib of compressed fibrin (Λ_0 < 1)",
        f"{TABLE}; MODEL-NOTES item 9", "damage", CLOSED_UNIT)

    # ---- constants fixed in the text -------------------------------------------------
    Lambda_cri: float = _param(
        0.605, "Λ_cri^fib", "-", "compression-buckling switch of fibrin fibres (H_TCA)",
        "Fig. 6 caption; MODEL-NOTES items 4, 5", "constants", OPEN_UNIT)
    R_TC: float = _param(
        0.174, "R_TC", "-", "buckling / compression stiffness ratio (H_TCA = R_TC)",
        "Fig. 6 caption; MODEL-NOTES item 5", "constants", UNIT_LEFT_OPEN)
    t_min: float = _param(
        0.005, "t_min", "-", "minimum of the interaction evolution function t(d̃)",
        "Fig. 3 caption; equ:modified_Sigmoid_1_sim_sym", "constants", UNIT_LEFT_OPEN)
    a_t: float = _param(
        15.0, "a_t", "-", "slope parameter of the interaction evolution function t(d̃)",
        "Fig. 3 caption; equ:modified_Sigmoid_1_sim_sym", "constants", POSITIVE)
    eta_F: float = _param(
        8.9e-10, "η^F", "MPa·s", "dynamic viscosity of the fluid",
        "text after equ:permeability (printed 'MPa'); unit per MODEL-NOTES item 11",
        "constants", POSITIVE)
    D_fib: float = _param(
        500e-6, "D_fib", "mm", "diameter of a fibrin fibre (500 nm)",
        "text after equ:permeability", "constants", POSITIVE)
    D_m: float = _param(
        8e-3, "D_m", "mm", "diameter of a blood cell (8 µm)",
        "text after equ:permeability", "constants", POSITIVE)

    # ---- model options ---------------------------------------------------------------
    swelling: str = _param(
        "reference", "λ_sw", "-",
        "λ_sw = (n^S)^(-1/3) at n_0S ('reference', energy-consistent) "
        "or at the current n^S = n_0S/J ('current')",
        "MODEL-NOTES item 3", "options", SWELLING_CHOICES)
    switch_stretch: str = _param(
        "dry", "Λ_0 (switches)", "-",
        "fibre stretch of the compression switches H, H_TC, H_TCA: 'as_formed' = 8-chain "
        "stretch (λ_sw/λ_sw0) √(I1/3) from the stress-free state; 'dry' = λ_sw √(I1/3) = r/r_0 "
        "from the dry length (never < 1 with swelling = 'reference'); 'principal' = affine "
        "fibres along the principal stretches (compressed when none exceeds 1, buckled below "
        "Λ_cri)",
        "equ:stretch_fibrin; Fig. 6; MODEL-NOTES items 4, 9, 17; docs/model.md", "options",
        SWITCH_STRETCH_CHOICES)
    evolving_regularization: bool = _param(
        True, "c_d", "-",
        "c_d = c_d0 t(d̃) if true (equ:evolving_regularization_para), constant c_d0 if false",
        "equ:evolving_regularization_para", "options", None)

    degrade_compaction: bool = _param(
        True, "f·ξ", "-",
        "the compaction terms λ_cp ξ are degraded by damage like the rest of ψ (true, the "
        "paper) or kept intact for J < 1, so that J_cp stays a barrier in damaged material",
        "equ:free_energy_solid_parts, equ:XI_lambda_cp; docs/parameters.md", "options", None)

    # ---- numerical regularisation of failure (not in the paper; docs/parameters.md) ----
    tau_d: float = _param(
        0.0, "τ_d", "s",
        "relaxation time of the viscous (Duvaut–Lions) damage regularisation "
        "ḋ = ⟨d(Ȳ) − d⟩/τ_d; 0 = the paper's rate-independent law",
        "not in the paper: numerical regularisation of snap-back (docs/parameters.md)",
        "regularisation", NON_NEGATIVE)
    f_res: float = _param(
        0.0, "f_res", "-",
        "residual stiffness: points with f = 1 − d/d_cri < f_res are broken (a crack) and keep "
        "only a soft solid of f_res × the intact moduli (and J > J_cp); 0 = off",
        "not in the paper: numerical regularisation of full damage (docs/parameters.md)",
        "regularisation", UNIT_RIGHT_OPEN)

    # ---- validation ------------------------------------------------------------------
    def __post_init__(self) -> None:
        for f in fields(self):
            value = _check_type(f.name, getattr(self, f.name), f.type)
            object.__setattr__(self, f.name, value)
            _check_allowed(f.name, value, _INFO_OF_FIELD[f.name])
        _check_consistency(self)

    # ---- derived, read-only ----------------------------------------------------------
    @property
    def E_fm_bar(self) -> float:
        """Ē_fm = (Ē_fm/(n μ^fib)) · n · μ^fib, modulus of the monomers of the network [MPa]."""
        return self.E_fm_ratio * self.n_monomer * self.mu_fib

    @property
    def n_m(self) -> float:
        """n^m = 1 − n^fib, volume fraction of blood cells in the solid [-] (MODEL-NOTES 13)."""
        return 1.0 - self.n_fib

    @property
    def lambda_sw0(self) -> float:
        """λ_sw0 = n_0S^(−1/3), swelling stretch at the reference state [-] (MODEL-NOTES 3)."""
        return self.n_0S ** (-1.0 / 3.0)

    # ---- construction and variation --------------------------------------------------
    def replace(self, **overrides: Any) -> "ClotParameters":
        """A copy with some fields replaced; values must already have the field's type."""
        _check_names(overrides)
        return dataclasses.replace(self, **overrides)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "ClotParameters":
        """A copy with fields replaced; string values are parsed to the field's type.

        ``{"n_fib": "0.15", "evolving_regularization": "false"}`` as from ``--set``;
        non-string values are taken as they are (and validated).
        """
        _check_names(overrides)
        parsed = {k: _parse_value(k, v) if isinstance(v, str) else v for k, v in overrides.items()}
        return dataclasses.replace(self, **parsed)

    def to_dict(self) -> dict[str, Any]:
        """Field name -> value (built-in Python types), in declaration order."""
        return {name: getattr(self, name) for name in _FIELD_NAMES}

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, base: "ClotParameters | None" = None
    ) -> "ClotParameters":
        """A parameter set from a flat mapping; missing fields come from the base.

        The base is ``preset(data["preset"])`` if the reserved key ``"preset"`` is present,
        else ``base``, else the ``middle`` preset. Unknown keys are an error; so is a
        ``"preset"`` key that disagrees with an explicitly given ``base``.
        """
        data = dict(data)
        if PRESET_KEY in data:
            name = data.pop(PRESET_KEY)
            file_base = preset(name)
            if base is not None and base != file_base:
                raise ParameterError(
                    f"{PRESET_KEY} = {name!r} conflicts with the base parameter set given "
                    f"separately (e.g. --preset); give the base preset in one place only",
                    PRESET_KEY, name)
            base = file_base
        if base is None:
            base = PRESETS[DEFAULT_PRESET]
        return base.replace(**data)

    # ---- TOML ------------------------------------------------------------------------
    def to_toml_string(self) -> str:
        """Flat TOML table of all fields, one commented ``name = value`` line each."""
        lines = [
            "# clot-fenicsx parameter set (units: mm, MPa, s; densities in t/mm³)",
            "# read with ClotParameters.from_toml(path) or `clot-fenicsx params --from FILE`",
            "",
        ]
        group = None
        entries = [(n, _toml_assignment(n, getattr(self, n))) for n in _FIELD_NAMES]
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
            lines.append(f"#   {name} = {getattr(self, name):.6g}  [{info.unit}] {info.meaning}")
        return "\n".join(lines) + "\n"

    def to_toml(self, path: str | os.PathLike) -> None:
        """Write :meth:`to_toml_string` to ``path`` (UTF-8)."""
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(self.to_toml_string())

    @classmethod
    def from_toml_string(
        cls, text: str, *, base: "ClotParameters | None" = None
    ) -> "ClotParameters":
        """Parse a flat TOML table (optionally with ``preset = "low"``), see :meth:`from_dict`.

        A text without any key (empty, or comments only) is an error, not the base set: a
        parameter file says what it sets."""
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
        return cls.from_dict(data, base=base)

    @classmethod
    def from_toml(
        cls, path: str | os.PathLike, *, base: "ClotParameters | None" = None
    ) -> "ClotParameters":
        """Read a flat TOML file (optionally with ``preset = "low"`` as the base)."""
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
        try:
            return cls.from_toml_string(text, base=base)
        except ParameterError as exc:
            raise ParameterError(f"{os.fspath(path)}: {exc}", exc.name, exc.value) from None

    # ---- printing --------------------------------------------------------------------
    def fields_table(self, *, derived: bool = True) -> list["ParameterRow"]:
        """One row per field (and per derived quantity if ``derived``)."""
        names = _FIELD_NAMES + (DERIVED if derived else ())
        rows = []
        for name in names:
            info = PARAMETER_INFO[name]
            rows.append(ParameterRow(name, info.symbol, getattr(self, name), info.unit,
                                     info.meaning, info.source, info.group))
        return rows

    def format_table(self, *, derived: bool = True) -> str:
        """Aligned text table: name, value, unit, symbol, meaning; grouped."""
        rows = self.fields_table(derived=derived)
        values = [_format_value(r.value, r.group == "derived") for r in rows]
        wn = max(len(r.name) for r in rows)
        wv = max(len(v) for v in values)
        wu = max(len(r.unit) for r in rows)
        ws = max(len(r.symbol) for r in rows)
        header = f"{'name':<{wn}}  {'value':>{wv}}  {'unit':<{wu}}  {'symbol':<{ws}}  meaning"
        lines = [header, "-" * len(header)]
        group = None
        for r, v in zip(rows, values):
            if r.group != group:
                lines.append(f"[{r.group}]")
                group = r.group
            lines.append(
                f"{r.name:<{wn}}  {v:>{wv}}  {r.unit:<{wu}}  {r.symbol:<{ws}}  {r.meaning}")
        return "\n".join(lines)


def _frozen_setattr(self, name: str, value: Any) -> None:
    raise dataclasses.FrozenInstanceError(
        f"cannot assign to {name!r}: ClotParameters is immutable; use .replace()")


def _frozen_delattr(self, name: str) -> None:
    raise dataclasses.FrozenInstanceError(
        f"cannot delete {name!r}: ClotParameters is immutable")


# With slots=True, CPython 3.11's generated frozen __setattr__ raises TypeError (not
# FrozenInstanceError) for names that are not fields; make every assignment fail alike.
ClotParameters.__setattr__ = _frozen_setattr
ClotParameters.__delattr__ = _frozen_delattr


class ParameterRow(NamedTuple):
    """One row of :meth:`ClotParameters.fields_table`."""

    name: str
    symbol: str
    value: Any
    unit: str
    meaning: str
    source: str
    group: str


# --------------------------------------------------------------------------------------
# Metadata lookup
# --------------------------------------------------------------------------------------

_FIELD_NAMES: tuple[str, ...] = tuple(f.name for f in fields(ClotParameters))
_INFO_OF_FIELD: dict[str, ParameterInfo] = {
    f.name: f.metadata["info"] for f in fields(ClotParameters)
}
_TYPE_OF_FIELD: dict[str, type] = {f.name: f.type for f in fields(ClotParameters)}

_DERIVED_INFO: dict[str, ParameterInfo] = {
    "E_fm_bar": ParameterInfo(
        "Ē_fm", "MPa", "monomer modulus of the network, E_fm_ratio · n_monomer · mu_fib",
        f"{TABLE} (Ē_fm/(n μ^fib) = 3)", "derived"),
    "n_m": ParameterInfo(
        "n^m", "-", "volume fraction of blood cells in the solid, 1 − n_fib",
        "MODEL-NOTES item 13", "derived"),
    "lambda_sw0": ParameterInfo(
        "λ_sw0", "-", "swelling stretch at the reference state, n_0S^(−1/3)",
        "equ:swelling_stretch; MODEL-NOTES items 3, 4", "derived"),
}

#: Names of the derived, read-only properties (not settable, not written to TOML).
DERIVED: tuple[str, ...] = tuple(_DERIVED_INFO)

#: Name -> :class:`ParameterInfo` for every field and derived property.
PARAMETER_INFO: Mapping[str, ParameterInfo] = types.MappingProxyType(
    {**_INFO_OF_FIELD, **_DERIVED_INFO})


def parameter_info(name: str) -> ParameterInfo:
    """Symbol, unit, meaning, source and allowed range of a parameter."""
    try:
        return PARAMETER_INFO[name]
    except KeyError:
        raise ParameterError(_unknown_message([name]), name) from None


# --------------------------------------------------------------------------------------
# Checks
# --------------------------------------------------------------------------------------


def _describe(name: str) -> str:
    info = PARAMETER_INFO[name]
    return f"[{info.symbol}: {info.meaning}; unit {info.unit}]"


def _unknown_message(names: Iterable[str]) -> str:
    parts = []
    suggest_all = False
    for name in names:
        if name in _DERIVED_INFO:
            parts.append(
                f"{name!r} is a derived quantity ({_DERIVED_INFO[name].meaning}) "
                f"and cannot be set")
            continue
        if name == PRESET_KEY:
            parts.append(f"{name!r} selects a base set and is only allowed in a "
                         f"dict / TOML file; use preset(name)")
            continue
        close = difflib.get_close_matches(name, _FIELD_NAMES, n=3, cutoff=0.6)
        if close:
            parts.append(f"unknown parameter {name!r} (did you mean "
                         f"{' or '.join(repr(c) for c in close)}?)")
        else:
            parts.append(f"unknown parameter {name!r}")
            suggest_all = True
    msg = "; ".join(parts)
    if suggest_all:
        msg += "; known parameters: " + ", ".join(_FIELD_NAMES)
    return msg


def _check_names(mapping: Mapping[str, Any]) -> None:
    unknown = [k for k in mapping if k not in _INFO_OF_FIELD]
    if unknown:
        value = mapping[unknown[0]]
        raise ParameterError(_unknown_message(unknown), unknown[0], value)


def _check_type(name: str, value: Any, kind: type) -> Any:
    """Return ``value`` as the built-in ``kind`` or raise; bools are never numbers."""
    got = type(value).__name__
    if kind is bool:
        if isinstance(value, bool):
            return value
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected a bool (true or false) "
            f"{_describe(name)}", name, value)
    if kind is str:
        if isinstance(value, str):
            return value
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected a string "
            f"{_describe(name)}", name, value)
    is_bool = isinstance(value, bool) or got == "bool_"
    if kind is int:
        if isinstance(value, numbers.Integral) and not is_bool:
            return int(value)
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected an integer "
            f"{_describe(name)}", name, value)
    if kind is float:
        if isinstance(value, numbers.Real) and not is_bool:
            value = float(value)
            if not math.isfinite(value):
                raise ParameterError(
                    f"{name} = {value!r} is not a finite number {_describe(name)}", name, value)
            return value
        raise ParameterError(
            f"{name} = {value!r} has the wrong type {got}; expected a real number "
            f"(float or int) {_describe(name)}", name, value)
    raise TypeError(f"unsupported field type {kind!r} of {name}")  # pragma: no cover


def _check_allowed(name: str, value: Any, info: ParameterInfo) -> None:
    allowed = info.allowed
    if isinstance(allowed, Range) and not allowed.contains(value):
        raise ParameterError(
            f"{name} = {value!r} is outside the allowed {allowed.describe()} {_describe(name)}",
            name, value)
    if isinstance(allowed, tuple) and value not in allowed:
        raise ParameterError(
            f"{name} = {value!r} is not one of the allowed values "
            f"{', '.join(repr(c) for c in allowed)} {_describe(name)}", name, value)


def _check_consistency(p: ClotParameters) -> None:
    if abs(p.J_cp - p.n_0S) > J_CP_TOLERANCE * max(1.0, abs(p.n_0S)):
        raise ParameterError(
            f"J_cp = {p.J_cp!r} is inconsistent with n_0S = {p.n_0S!r}: the compaction point "
            f"is J_cp := n_0S (text after equ:free_energy_component_physical_chain_eq); "
            f"set J_cp equal to n_0S (J_cp = {p.n_0S!r})", "J_cp", p.J_cp)
    # beta_0 = L^-1(Lambda_0/sqrt(n)) with Lambda_0 = lambda_sw0 at the undeformed state
    # (lambda_fm = 1) exists only below the locking stretch sqrt(n).
    if p.lambda_sw0 >= math.sqrt(p.n_monomer):
        raise ParameterError(
            f"n_monomer = {p.n_monomer!r} is too small for n_0S = {p.n_0S!r}: the undeformed "
            f"fibre stretch λ_sw0 = n_0S^(-1/3) = {p.lambda_sw0:.6g} must stay below the "
            f"locking stretch √n = {math.sqrt(p.n_monomer):.6g}; the allowed range is "
            f"n_monomer > n_0S^(-2/3) = {p.n_0S ** (-2.0 / 3.0):.6g}", "n_monomer", p.n_monomer)


# --------------------------------------------------------------------------------------
# Parsing of CLI strings
# --------------------------------------------------------------------------------------

_TRUE = ("true", "1")
_FALSE = ("false", "0")


def _parse_value(name: str, text: str) -> Any:
    """Parse ``text`` to the type of field ``name`` (must be a known field)."""
    kind = _TYPE_OF_FIELD[name]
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
            f"{_describe(name)}", name, text)
    try:
        return int(s, 10) if kind is int else float(s)
    except ValueError:
        expected = "an integer" if kind is int else "a real number"
        raise ParameterError(
            f"{name} = {text!r} cannot be parsed as {expected} {_describe(name)}",
            name, text) from None


def parse_assignment(text: str) -> tuple[str, str]:
    """Split a CLI assignment ``"NAME=VALUE"`` into ``("NAME", "VALUE")`` (both stripped)."""
    name, sep, value = text.partition("=")
    name, value = name.strip(), value.strip()
    if not sep or not name:
        raise ParameterError(f"expected NAME=VALUE, got {text!r}", None, text)
    return name, value


def parse_assignments(items: Iterable[str]) -> dict[str, str]:
    """``["a=1", "b=x"]`` -> ``{"a": "1", "b": "x"}``; a repeated name is an error."""
    out: dict[str, str] = {}
    for item in items:
        name, value = parse_assignment(item)
        if name in out:
            raise ParameterError(
                f"{name} is set twice ({name}={out[name]!r} and {name}={value!r})", name, value)
        out[name] = value
    return out


# --------------------------------------------------------------------------------------
# TOML writing
# --------------------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    """Built-in writer of a TOML scalar (bool, int, finite float, str)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # shortest round-trip repr, e.g. 1.4e-09: valid TOML if finite
    if isinstance(value, str):
        escaped = []
        for ch in value:
            if ch in '"\\':
                escaped.append("\\" + ch)
            elif ord(ch) < 0x20 or ord(ch) == 0x7F:
                escaped.append(f"\\u{ord(ch):04x}")
            else:
                escaped.append(ch)
        return '"' + "".join(escaped) + '"'
    raise TypeError(f"cannot write {value!r} to TOML")  # pragma: no cover


def _toml_assignment(name: str, value: Any) -> str:
    if _tomli_w is not None:
        return _tomli_w.dumps({name: value}).strip()
    return f"{name} = {_toml_value(value)}"


def _format_value(value: Any, derived: bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}" if derived else repr(value)
    return str(value)


# --------------------------------------------------------------------------------------
# Presets
# --------------------------------------------------------------------------------------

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
