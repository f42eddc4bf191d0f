"""The parameter set :class:`ClotParameters`: one immutable, validated dataclass whose fields
are every parameter of the paper, each with its :class:`~.info.ParameterInfo` in the field's
metadata; the derived quantities; and the tables of names and metadata built from its fields
(:data:`PARAMETER_INFO`, :data:`DERIVED`).

The checks are in :mod:`.validation`, the presets in :mod:`.presets`, the TOML files in
:mod:`.toml_io`; the methods here that need the last two import them when called (they
import this module). Standard library only.
"""

import dataclasses
import os
import types
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple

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
)
from .validation import (
    check_allowed,
    check_consistency,
    check_names,
    check_type,
    parse_value,
    unknown_message,
)

__all__ = ["DERIVED", "PARAMETER_INFO", "ClotParameters", "ParameterRow", "parameter_info"]


def _param(default, symbol, unit, meaning, source, group, allowed=None):
    info = ParameterInfo(symbol, unit, meaning, source, group, allowed)
    return field(default=default, metadata={"info": info})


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
        f"{TABLE} (printed '-'); unit MPa·s per docs/model.md reading 10", "fibrin", POSITIVE)
    J_cp: float = _param(
        0.526, "J_cp", "-", "volume ratio J_S at the compaction point (J_cp := n_0S)",
        f"{TABLE}; text after equ:free_energy_component_physical_chain_eq", "fibrin",
        OPEN_UNIT)

    # ---- blood cells -----------------------------------------------------------------
    mu_m: float = _param(
        0.0003077, "μ^m", "MPa", "shear modulus of the blood cells",
        f"{TABLE}; docs/model.md reading 13", "cells", POSITIVE)
    lambda_m: float = _param(
        0.0004615, "λ_l^m", "MPa", "Lamé parameter of the blood cells",
        f"{TABLE}; docs/model.md reading 13", "cells", POSITIVE)

    # ---- damage and nonlocal regularization -----------------------------------------
    cd0_over_beta: float = _param(
        0.0289, "c_d0/β_d", "mm²", "normalised initial regularization parameter of Ȳ_eqv",
        f"{TABLE} (0.02 in the plate example, Sec. 4.1); docs/model.md reading 15", "damage",
        NON_NEGATIVE)
    h: float = _param(
        1e-10, "h", "-", "coupling modulus between local and nonlocal driving force",
        f"{TABLE}; docs/model.md reading 15", "damage", POSITIVE)
    d_cri: float = _param(
        0.8, "d_cri", "-", "critical damage value (d̃ = d/d_cri)",
        f"{TABLE}", "damage", OPEN_UNIT)
    b_S: float = _param(
        0.07, "b^S", "-", "damage development (resistance evolution) parameter",
        f"{TABLE} (2.5 in the plate example, Sec. 4.1)", "damage", POSITIVE)
    Y0_fib: float = _param(
        0.0020, "Y_0^fib", "MPa", "initial damage resistance of the fibrin fibres",
        f"{TABLE}; docs/model.md reading 7", "damage", POSITIVE)
    Y0_m: float = _param(
        0.00025, "Y_0^m", "MPa", "initial damage resistance of the blood cells",
        f"{TABLE}; docs/model.md reading 7", "damage", POSITIVE)
    varpi: float = _param(
        0.2, "ϖ", "-", "weight of the blood-cell contribution to Y_eqv",
        f"{TABLE}; equ:equivalent_driving_force", "damage", NON_NEGATIVE)
    hbar: float = _param(
        1.1, "ħ", "-", "exponent of the volume fractions in Y_eqv",
        f"{TABLE}; equ:equivalent_driving_force", "damage", ANY)
    hbar_TC: float = _param(
        0.0, "ħ_TC^fib", "-", "damage switch H_TC^fib of compressed fibrin (Λ_0 < 1)",
        f"{TABLE}; docs/model.md reading 9", "damage", CLOSED_UNIT)

    # ---- constants fixed in the text -------------------------------------------------
    Lambda_cri: float = _param(
        0.605, "Λ_cri^fib", "-", "compression-buckling switch of fibrin fibres (H_TCA)",
        "Fig. 6 caption; docs/model.md readings 4, 5", "constants", OPEN_UNIT)
    R_TC: float = _param(
        0.174, "R_TC", "-", "buckling / compression stiffness ratio (H_TCA = R_TC)",
        "Fig. 6 caption; docs/model.md reading 5", "constants", UNIT_LEFT_OPEN)
    t_min: float = _param(
        0.005, "t_min", "-", "minimum of the interaction evolution function t(d̃)",
        "Fig. 3 caption; equ:modified_Sigmoid_1_sim_sym", "constants", UNIT_LEFT_OPEN)
    a_t: float = _param(
        15.0, "a_t", "-", "slope parameter of the interaction evolution function t(d̃)",
        "Fig. 3 caption; equ:modified_Sigmoid_1_sim_sym", "constants", POSITIVE)
    eta_F: float = _param(
        8.9e-10, "η^F", "MPa·s", "dynamic viscosity of the fluid",
        "text after equ:permeability (printed 'MPa'); unit per docs/model.md reading 11",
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
        "docs/model.md reading 3", "options", SWELLING_CHOICES)
    switch_stretch: str = _param(
        "dry", "Λ_0 (switches)", "-",
        "fibre stretch of the compression switches H, H_TC, H_TCA: 'as_formed' = 8-chain "
        "stretch (λ_sw/λ_sw0) √(I1/3) from the stress-free state; 'dry' = λ_sw √(I1/3) = r/r_0 "
        "from the dry length (never < 1 with swelling = 'reference'); 'principal' = affine "
        "fibres along the principal stretches (compressed when none exceeds 1, buckled below "
        "Λ_cri)",
        "equ:stretch_fibrin; Fig. 6; docs/model.md readings 4, 9, 17; docs/model.md", "options",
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

    # ---- softening control (not in the paper; docs/parameters.md) ----
    tau_d: float = _param(
        0.0, "τ_d", "s",
        "relaxation time of the viscous (Duvaut–Lions) damage law "
        "ḋ = ⟨d(Ȳ) − d⟩/τ_d; 0 = the paper's rate-independent law",
        "not in the paper: softening control of snap-back (docs/parameters.md)",
        "softening_control", NON_NEGATIVE)
    f_res: float = _param(
        0.0, "f_res", "-",
        "residual stiffness: points with f = 1 − d/d_cri < f_res are broken (a crack) and keep "
        "only a soft solid of r_res f_res × the intact moduli (and J > J_cp); 0 = off",
        "not in the paper: softening control of full damage (docs/parameters.md)",
        "softening_control", UNIT_RIGHT_OPEN)
    residual_ratio: float = _param(
        1.0, "r_res", "-",
        "stiffness of the residual solid of broken points relative to f_res: its moduli are "
        "r_res f_res × the constituents' linear moduli; it bridges an opened crack with a "
        "stress ~ r_res f_res μ λ that grows with the opening stretch λ",
        "not in the paper: softening control of full damage (docs/parameters.md)",
        "softening_control", UNIT_LEFT_OPEN)
    residual_convex: bool = _param(
        False, "U_r", "-",
        "volumetric energy of the residual solid: λ_r (J − 1 − ln J) (true: polyconvex, "
        "elliptic at every stretch) or λ_r ln²J/2 (false: loses ellipticity once a broken "
        "cell opens beyond J ≈ 5.5 in uniaxial stretch)",
        "not in the paper: softening control of full damage (docs/parameters.md)",
        "softening_control", None)
    tau_drain: float = _param(
        0.0, "τ_drain", "s",
        "drainage time of broken points: the pore pressure of a point with drainage weight s "
        "(the breaking weight, or earlier with m_drain > 1) relaxes towards the ambient "
        "pressure 0 of the open crack, a fluid exchange s p/(τ_drain μ_r) per unit volume "
        "and time (μ_r the residual solid's shear modulus); needs f_res > 0; 0 = off",
        "not in the paper: softening control of full damage (docs/parameters.md)",
        "softening_control", NON_NEGATIVE)
    drain_onset: float = _param(
        1.0, "m_drain", "-",
        "onset of the drainage of broken points (τ_drain): points drain with a weight that "
        "rises smoothly from 0 at "
        "f = 2 m_drain f_res to 1 at f = f_res/2; 1 = the breaking weight (only breaking "
        "points drain), larger values let nearly broken points drain too",
        "not in the paper: softening control of full damage (docs/parameters.md)",
        "softening_control", AT_LEAST_ONE)
    crack_storage: float = _param(
        0.0, "s_crack", "-",
        "storage of broken points: the pore pressure of a point with drainage weight s (as "
        "for τ_drain) changes over a step with a compliance s_crack s/μ_r, a term "
        "s_crack s (p − p_n)/μ_r per unit volume in the volume balance that, unlike the "
        "drainage, does not fade as the time step is cut; needs f_res > 0; 0 = off",
        "not in the paper: softening control of full damage (docs/parameters.md)",
        "softening_control", NON_NEGATIVE)
    permeability_cap: float = _param(
        0.0, "J_k", "-",
        "cap of the permeability's growth in opened cells: k is taken at the smoothed "
        "min(J, J_k), J/(1 + (J/J_k)^4)^(1/4), so that a crack opened to J ≫ J_k keeps "
        "k ≈ k(J_k) instead of growing like J^2.2; it lowers k by 1.2/J_k^4 at J = 1 "
        "(J_k = 5: by 0.19 % at J = 1, 2.3 % at J = 2); 0 = off, else ≥ 2",
        "not in the paper: softening control of full damage (docs/parameters.md)",
        "softening_control", NON_NEGATIVE)

    # ---- validation ------------------------------------------------------------------
    def __post_init__(self) -> None:
        for f in fields(self):
            info = f.metadata["info"]
            value = check_type(f.name, getattr(self, f.name), f.type, info)
            object.__setattr__(self, f.name, value)
            check_allowed(f.name, value, info)
        check_consistency(self, J_CP_TOLERANCE)

    # ---- derived, read-only ----------------------------------------------------------
    @property
    def E_fm_bar(self) -> float:
        """Ē_fm = (Ē_fm/(n μ^fib)) · n · μ^fib, modulus of the monomers of the network [MPa]."""
        return self.E_fm_ratio * self.n_monomer * self.mu_fib

    @property
    def n_m(self) -> float:
        """n^m = 1 − n^fib, volume fraction of blood cells in the solid [-] (docs/model.md
        reading 13)."""
        return 1.0 - self.n_fib

    @property
    def lambda_sw0(self) -> float:
        """λ_sw0 = n_0S^(−1/3), swelling stretch at the reference state [-] (docs/model.md
        reading 3)."""
        return self.n_0S ** (-1.0 / 3.0)

    # ---- construction and variation --------------------------------------------------
    def replace(self, **overrides: Any) -> "ClotParameters":
        """A copy with some fields replaced; values must already have the field's type."""
        check_names(overrides, _FIELD_NAMES, _DERIVED_INFO)
        return dataclasses.replace(self, **overrides)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "ClotParameters":
        """A copy with fields replaced; string values are parsed to the field's type.

        ``{"n_fib": "0.15", "evolving_regularization": "false"}`` as from ``--set``;
        non-string values are taken as they are (and validated).
        """
        check_names(overrides, _FIELD_NAMES, _DERIVED_INFO)
        parsed = {k: parse_value(k, v, _TYPE_OF_FIELD[k], _INFO_OF_FIELD[k])
                  if isinstance(v, str) else v for k, v in overrides.items()}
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
        from .presets import DEFAULT_PRESET, PRESETS, preset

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

    # ---- TOML (clot_fenicsx.parameters.toml_io) --------------------------------------
    def to_toml_string(self) -> str:
        """Flat TOML table of all fields, one commented ``name = value`` line each."""
        from .toml_io import to_toml_string

        return to_toml_string(self)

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
        from .toml_io import read_toml_string

        return cls.from_dict(read_toml_string(text), base=base)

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

    # ---- documentation ---------------------------------------------------------------
    def fields_table(self, *, derived: bool = True) -> list["ParameterRow"]:
        """One row per field (and per derived quantity if ``derived``); the command line
        prints them with ``format_table`` of ``clot_fenicsx/commands/params.py``."""
        names = _FIELD_NAMES + (DERIVED if derived else ())
        rows = []
        for name in names:
            info = PARAMETER_INFO[name]
            rows.append(ParameterRow(name, info.symbol, getattr(self, name), info.unit,
                                     info.meaning, info.source, info.group))
        return rows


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
        "docs/model.md reading 13", "derived"),
    "lambda_sw0": ParameterInfo(
        "λ_sw0", "-", "swelling stretch at the reference state, n_0S^(−1/3)",
        "equ:swelling_stretch; docs/model.md readings 3, 4", "derived"),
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
        raise ParameterError(unknown_message([name], _FIELD_NAMES, _DERIVED_INFO),
                             name) from None
