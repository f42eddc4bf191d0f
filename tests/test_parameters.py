"""Tests of clot_fenicsx.parameters and the ``params`` CLI command.

Expected values are typed in from the paper (table:parameter_whole_blood_clot, text of
Sec. 3) and docs/model.md, not taken from the code. Cheap and MPI-safe: every file is
written to pytest's per-process ``tmp_path``.
"""

import argparse
import copy
import dataclasses
import math
import pathlib
import pickle
import tomllib

import pytest

from clot_fenicsx.commands import params as params_cmd
from clot_fenicsx.parameters import (
    PARAMETER_INFO,
    PRESETS,
    ClotParameters,
    ParameterError,
    preset,
)

# --------------------------------------------------------------------------------------
# Expected values: mm, MPa, s; 1 g/cm³ = 1e-9 t/mm³
# --------------------------------------------------------------------------------------

TABLE_VALUES = {
    "rho_SR": 1.4e-9,
    "rho_FR": 1.0e-9,
    "n_0S": 0.526,
    "mu_fib": 0.0123,
    "lambda_fib": 0.0185,
    "mu_e_fib": 0.0101,
    "lambda_e_fib": 0.0151,
    "n_monomer": 216,
    "phi_fib": 0.1058,
    "E_fm_ratio": 3.0,
    "H_fm": 0.01,
    "J_cp": 0.526,
    "mu_m": 0.0003077,
    "lambda_m": 0.0004615,
    "cd0_over_beta": 0.0289,
    "h": 1e-10,
    "d_cri": 0.8,
    "b_S": 0.07,
    "Y0_fib": 0.0020,
    "Y0_m": 0.00025,
    "varpi": 0.2,
    "hbar": 1.1,
    "hbar_TC": 0.0,
    "Lambda_cri": 0.605,
    "R_TC": 0.174,
    "t_min": 0.005,
    "a_t": 15.0,
    "eta_F": 8.9e-10,
    "D_fib": 500e-6,
    "D_m": 8e-3,
    "swelling": "reference",
    "switch_stretch": "dry",
    "evolving_regularization": True,
    # options and softening controls not in the paper (docs/parameters.md)
    "degrade_compaction": True,
    "tau_d": 0.0,
    "f_res": 0.0,
    "residual_ratio": 1.0,
    "residual_convex": False,
    "tau_drain": 0.0,
    "drain_onset": 1.0,
    "crack_storage": 0.0,
    "permeability_cap": 0.0,
}
N_FIB = {"low": 0.15, "middle": 0.35, "high": 0.643}
FIELD_NAMES = [f.name for f in dataclasses.fields(ClotParameters)]

REPO = pathlib.Path(__file__).resolve().parents[1]


def expected(name: str) -> dict:
    return {**TABLE_VALUES, "n_fib": N_FIB[name]}


def assert_names(exc: pytest.ExceptionInfo, *fragments: str) -> None:
    msg = str(exc.value)
    for fragment in fragments:
        assert fragment in msg, f"{fragment!r} not in message {msg!r}"


# --------------------------------------------------------------------------------------
# Values
# --------------------------------------------------------------------------------------


def test_expected_table_covers_every_field():
    assert set(expected("middle")) == set(FIELD_NAMES)


@pytest.mark.parametrize("name", ["low", "middle", "high"])
def test_preset_values(name):
    p = preset(name)
    assert PRESETS[name] is p
    exp = expected(name)
    for field_name in FIELD_NAMES:
        value = getattr(p, field_name)
        assert value == exp[field_name], field_name
        assert type(value) is type(exp[field_name]), field_name


@pytest.mark.parametrize("name", ["low", "middle", "high"])
def test_derived_values(name):
    p = preset(name)
    assert p.E_fm_bar == pytest.approx(3 * 216 * 0.0123, rel=1e-14)
    assert p.E_fm_bar == pytest.approx(7.9704, rel=1e-12)
    assert p.n_m == pytest.approx(1.0 - N_FIB[name], rel=1e-14)
    assert p.lambda_sw0 == pytest.approx(0.526 ** (-1 / 3), rel=1e-14)
    assert p.lambda_sw0 == pytest.approx(1.2388, abs=1e-4)  # docs/model.md reading 4: 1.239


def test_default_is_middle_and_presets_differ_only_in_n_fib():
    assert ClotParameters() == preset("middle")
    assert tuple(PRESETS) == ("low", "middle", "high")
    low, high = preset("low").to_dict(), preset("high").to_dict()
    assert {k for k in low if low[k] != high[k]} == {"n_fib"}


@pytest.mark.parametrize("name, k_expected", [("low", 22.1), ("middle", 13.4), ("high", 9.4)])
def test_units_reproduce_reference_permeability(name, k_expected):
    """docs/model.md reading 11: k(n_F = 1 - n_0S) in mm²/(MPa·s) from equ:permeability.

    Checks the units of eta_F (MPa·s) and of the diameters (mm) together.
    """
    p = preset(name)
    n_s = p.n_0S  # 1 - n_F at the reference state
    d_eqv = 2.0 / (1.0 / ((p.n_fib * n_s) ** (-1 / 3) * p.D_fib)
                   + 1.0 / ((p.n_m * n_s) ** (-1 / 3) * p.D_m))
    k = d_eqv**2 / (64.0 * n_s**1.5 * (1.0 + 56.0 * n_s**3) * p.eta_F)
    assert k == pytest.approx(k_expected, abs=0.05)


def test_immutable_and_slotted():
    p = ClotParameters()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.mu_fib = 1.0
    assert not hasattr(p, "__dict__")
    for name in ("E_fm_bar", "not_a_field"):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(p, name, 1.0)
    with pytest.raises(dataclasses.FrozenInstanceError):
        del p.mu_fib
    assert p == ClotParameters()


def test_copy_and_pickle():
    p = preset("high").replace(swelling="current")
    assert copy.copy(p) == p and copy.deepcopy(p) == p
    q = pickle.loads(pickle.dumps(p))  # e.g. to send to other MPI ranks
    assert q == p and hash(q) == hash(p)


def test_keyword_only_construction():
    with pytest.raises(TypeError):
        ClotParameters(1.4e-9)  # positional arguments are not allowed


# --------------------------------------------------------------------------------------
# Overrides, dict and TOML
# --------------------------------------------------------------------------------------


def test_replace_by_name():
    p = preset("low").replace(b_S=2.5, cd0_over_beta=0.02, swelling="current")
    assert (p.b_S, p.cd0_over_beta, p.swelling, p.n_fib) == (2.5, 0.02, "current", 0.15)
    assert preset("low").b_S == 0.07  # original unchanged


def test_int_accepted_for_float_and_converted():
    p = ClotParameters().replace(a_t=20, mu_fib=1)
    assert p.a_t == 20.0 and type(p.a_t) is float
    assert type(p.mu_fib) is float


def test_with_overrides_parses_strings():
    p = ClotParameters().with_overrides({
        "n_fib": "0.15", "n_monomer": "100", "mu_fib": " 1e-2 ",
        "swelling": "current", "evolving_regularization": "false", "hbar": 1.0})
    assert p.n_fib == 0.15 and p.n_monomer == 100 and type(p.n_monomer) is int
    assert p.mu_fib == 0.01 and p.swelling == "current"
    assert p.evolving_regularization is False and p.hbar == 1.0


@pytest.mark.parametrize("text, value", [
    ("true", True), ("false", False), ("1", True), ("0", False),
    ("True", True), ("FALSE", False)])
def test_with_overrides_bool(text, value):
    p = ClotParameters().with_overrides({"evolving_regularization": text})
    assert p.evolving_regularization is value


def test_parse_assignments():
    assert params_cmd.parse_assignments(["a=1", " b = x=y "]) == {"a": "1", "b": "x=y"}
    with pytest.raises(ParameterError) as exc:
        params_cmd.parse_assignments(["mu_fib"])
    assert_names(exc, "NAME=VALUE", "'mu_fib'")
    with pytest.raises(ParameterError) as exc:
        params_cmd.parse_assignments(["mu_fib=1", "mu_fib=2"])
    assert_names(exc, "mu_fib", "twice")


def test_dict_round_trip():
    p = preset("high").replace(evolving_regularization=False, swelling="current")
    d = p.to_dict()
    assert list(d) == FIELD_NAMES
    assert ClotParameters.from_dict(d) == p


def test_from_dict_partial_uses_middle_or_preset_key():
    assert ClotParameters.from_dict({"b_S": 2.5}) == preset("middle").replace(b_S=2.5)
    p = ClotParameters.from_dict({"preset": "low", "b_S": 2.5})
    assert p == preset("low").replace(b_S=2.5)
    p = ClotParameters.from_dict({"b_S": 2.5}, base=preset("high"))
    assert p == preset("high").replace(b_S=2.5)


@pytest.mark.parametrize("name", ["low", "middle", "high"])
def test_toml_round_trip(tmp_path, name):
    p = preset(name).replace(evolving_regularization=False, swelling="current", h=1e-10)
    path = tmp_path / f"{name}.toml"
    p.to_toml(path)
    data = tomllib.loads(path.read_text(encoding="utf-8"))
    assert list(data) == FIELD_NAMES  # flat, complete, derived quantities only in comments
    assert ClotParameters.from_toml(path) == p


def test_toml_values_are_written_by_tomli_w():
    tomli_w = pytest.importorskip("tomli_w")
    p = preset("high")
    lines = [line for line in p.to_toml_string().splitlines() if line and line[0] != "#"]
    assert len(lines) == len(FIELD_NAMES)
    for name, line in zip(FIELD_NAMES, lines):
        assert line.startswith(tomli_w.dumps({name: getattr(p, name)}).strip() + " "), line


def test_toml_with_preset_key(tmp_path):
    path = tmp_path / "low.toml"
    path.write_text('preset = "low"\nmu_fib = 0.02\nevolving_regularization = false\n')
    p = ClotParameters.from_toml(path)
    assert p == preset("low").replace(mu_fib=0.02, evolving_regularization=False)


def test_toml_nested_table_rejected(tmp_path):
    path = tmp_path / "nested.toml"
    path.write_text("[fibrin]\nmu_fib = 0.02\n")
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_toml(path)
    assert_names(exc, "[fibrin]", "flat", str(path))


def test_toml_syntax_error(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("mu_fib = = 1\n")
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_toml(path)
    assert_names(exc, "invalid TOML", str(path))


def test_fields_table_documents_every_parameter():
    rows = ClotParameters().fields_table()
    assert [r.name for r in rows] == FIELD_NAMES + ["E_fm_bar", "n_m", "lambda_sw0"]
    for r in rows:
        assert r.symbol and r.unit and r.meaning and r.source, r.name
        assert PARAMETER_INFO[r.name].unit == r.unit
    text = params_cmd.format_table(ClotParameters())
    for r in rows:
        assert r.name in text
    assert "7.9704" in text
    assert PARAMETER_INFO["H_fm"].unit == "MPa·s"  # docs/model.md reading 10
    assert PARAMETER_INFO["eta_F"].unit == "MPa·s"  # docs/model.md reading 11


def test_docs_list_every_parameter():
    text = (REPO / "docs" / "parameters.md").read_text(encoding="utf-8")
    for name in FIELD_NAMES + ["E_fm_bar", "n_m", "lambda_sw0"]:
        assert f"`{name}`" in text, name


# --------------------------------------------------------------------------------------
# Validation: one test per rule; the message names the parameter and the value
# --------------------------------------------------------------------------------------


def test_rule_unknown_key_from_dict():
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_dict({"mu_fibb": 0.01})
    assert_names(exc, "'mu_fibb'", "did you mean", "'mu_fib'")


def test_rule_unknown_key_from_toml(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text("lamda_fib = 0.02\n")
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_toml(path)
    assert_names(exc, "'lamda_fib'", "'lambda_fib'", str(path))


def test_rule_unknown_key_with_overrides_and_replace():
    with pytest.raises(ParameterError) as exc:
        ClotParameters().with_overrides({"Y0fib": "0.1"})
    assert_names(exc, "'Y0fib'", "'Y0_fib'")
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(completely_unrelated=1.0)
    assert_names(exc, "'completely_unrelated'", "known parameters", "mu_fib")


def test_rule_derived_quantities_cannot_be_set():
    with pytest.raises(ParameterError) as exc:
        ClotParameters().with_overrides({"E_fm_bar": "8.0"})
    assert_names(exc, "'E_fm_bar'", "derived", "E_fm_ratio")


def test_rule_wrong_type_string_for_float():
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_dict({"mu_fib": "0.01"})
    assert_names(exc, "mu_fib = '0.01'", "wrong type str", "real number")


def test_rule_wrong_type_float_for_int():
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(n_monomer=216.0)
    assert_names(exc, "n_monomer = 216.0", "wrong type float", "integer")


@pytest.mark.parametrize("name", ["mu_fib", "n_monomer", "n_fib"])
def test_rule_bool_rejected_for_numeric(name):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(**{name: True})
    assert_names(exc, f"{name} = True", "wrong type bool")


def test_rule_wrong_type_for_bool_and_str_options():
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(evolving_regularization=1)
    assert_names(exc, "evolving_regularization = 1", "wrong type int", "bool")
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(swelling=3)
    assert_names(exc, "swelling = 3", "wrong type int", "string")


@pytest.mark.parametrize("name, text, what", [
    ("mu_fib", "abc", "real number"),
    ("n_monomer", "2.5", "integer"),
    ("evolving_regularization", "maybe", "bool"),
])
def test_rule_unparsable_cli_string(name, text, what):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().with_overrides({name: text})
    assert_names(exc, f"{name} = {text!r}", "cannot be parsed", what)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_rule_non_finite(value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(phi_fib=value)
    assert_names(exc, f"phi_fib = {value!r}", "finite")


@pytest.mark.parametrize("value", [0.0, 1.0, 1.2, -0.1])
def test_rule_n_0S_in_open_unit_interval(value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(n_0S=value, J_cp=value)
    assert_names(exc, f"n_0S = {value!r}", "open interval (0, 1)")


@pytest.mark.parametrize("value", [0.0, 1.0, 1.2, -0.1])
def test_rule_n_fib_in_open_unit_interval(value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(n_fib=value)
    assert_names(exc, f"n_fib = {value!r}", "open interval (0, 1)")


def test_rule_J_cp_equals_n_0S():
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(J_cp=0.5)
    assert_names(exc, "J_cp = 0.5", "n_0S = 0.526", "set J_cp equal to n_0S")
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(n_0S=0.6)  # J_cp does not follow silently
    assert_names(exc, "J_cp = 0.526", "n_0S = 0.6", "set J_cp equal to n_0S")
    assert ClotParameters().replace(n_0S=0.6, J_cp=0.6).J_cp == 0.6
    assert ClotParameters().replace(J_cp=0.526 + 5e-13).J_cp == 0.526 + 5e-13  # tolerance


@pytest.mark.parametrize("name", [
    "mu_fib", "lambda_fib", "mu_e_fib", "lambda_e_fib", "mu_m", "lambda_m", "E_fm_ratio"])
@pytest.mark.parametrize("value", [0.0, -0.01])
def test_rule_moduli_positive(name, value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(**{name: value})
    assert_names(exc, f"{name} = {value!r}", "range > 0")


@pytest.mark.parametrize("name", ["phi_fib", "H_fm", "eta_F"])
@pytest.mark.parametrize("value", [0.0, -1.0])
def test_rule_viscosities_positive(name, value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(**{name: value})
    assert_names(exc, f"{name} = {value!r}", "range > 0", "MPa·s")


@pytest.mark.parametrize("name", ["D_fib", "D_m"])
@pytest.mark.parametrize("value", [0.0, -5e-4])
def test_rule_diameters_positive(name, value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(**{name: value})
    assert_names(exc, f"{name} = {value!r}", "range > 0", "mm")


@pytest.mark.parametrize("value", [0, -5])
def test_rule_n_monomer_at_least_one(value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(n_monomer=value)
    assert_names(exc, f"n_monomer = {value!r}", "range ≥ 1")


def test_rule_n_monomer_below_locking_stretch():
    # beta_0 = L^-1(lambda_sw0 / sqrt(n)) needs n > n_0S^(-2/3) = 1.535 for n_0S = 0.526
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(n_monomer=1)
    assert_names(exc, "n_monomer = 1", "n_0S = 0.526", "locking stretch", "1.53465")
    assert ClotParameters().replace(n_monomer=2).n_monomer == 2


@pytest.mark.parametrize("value", [0.0, 1.0, 1.5, -0.2])
def test_rule_d_cri_in_open_unit_interval(value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(d_cri=value)
    assert_names(exc, f"d_cri = {value!r}", "open interval (0, 1)")


@pytest.mark.parametrize("value", [0.0, -0.1, 1.01])
def test_rule_t_min_in_half_open_unit_interval(value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(t_min=value)
    assert_names(exc, f"t_min = {value!r}", "half-open interval (0, 1]")
    assert ClotParameters().replace(t_min=1.0).t_min == 1.0


@pytest.mark.parametrize("name, bad, allowed, fine", [
    ("b_S", 0.0, "range > 0", 2.5),
    ("Y0_fib", 0.0, "range > 0", 0.01),
    ("Y0_m", -1e-4, "range > 0", 0.01),
    ("cd0_over_beta", -0.01, "range ≥ 0", 0.0),
    ("h", 0.0, "range > 0", 1.0),
    ("varpi", -0.1, "range ≥ 0", 0.0),
    ("hbar_TC", -0.1, "closed interval [0, 1]", 0.0),
    ("hbar_TC", 1.1, "closed interval [0, 1]", 1.0),
    ("Lambda_cri", 0.0, "open interval (0, 1)", 0.5),
    ("Lambda_cri", 1.0, "open interval (0, 1)", 0.99),
    ("R_TC", 0.0, "half-open interval (0, 1]", 1.0),
    ("R_TC", 1.1, "half-open interval (0, 1]", 0.5),
    ("a_t", 0.0, "range > 0", 1.0),
    ("rho_SR", 0.0, "range > 0", 1.0e-9),
    ("rho_FR", -1.0e-9, "range > 0", 1.1e-9),
])
def test_rule_other_ranges(name, bad, allowed, fine):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(**{name: bad})
    assert_names(exc, f"{name} = {bad!r}", allowed)
    assert getattr(ClotParameters().replace(**{name: fine}), name) == fine


@pytest.mark.parametrize("value", ["Current", "deformed", ""])
def test_rule_swelling_choices(value):
    with pytest.raises(ParameterError) as exc:
        ClotParameters().replace(swelling=value)
    assert_names(exc, f"swelling = {value!r}", "'reference', 'current'")


def test_rule_unknown_preset():
    with pytest.raises(ParameterError) as exc:
        preset("medium")
    assert_names(exc, "'medium'", "'low', 'middle', 'high'")
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_dict({"preset": "medium"})
    assert_names(exc, "'medium'", "'low', 'middle', 'high'")


def test_rule_conflicting_presets():
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_dict({"preset": "high"}, base=preset("low"))
    assert_names(exc, "preset = 'high'", "conflicts")
    assert ClotParameters.from_dict({"preset": "low"}, base=preset("low")) == preset("low")


def test_parameter_error_is_value_error_with_attributes():
    with pytest.raises(ValueError) as exc:
        ClotParameters().replace(n_fib=1.2)
    assert isinstance(exc.value, ParameterError)
    assert (exc.value.name, exc.value.value) == ("n_fib", 1.2)


# --------------------------------------------------------------------------------------
# CLI: clot-fenicsx params
# --------------------------------------------------------------------------------------


def run_params(argv, capsys):
    args = params_cmd.build_parser().parse_args(argv)
    assert args.func is params_cmd.run
    code = params_cmd.run(args)
    out, err = capsys.readouterr()
    return code, out, err


def table_value(out: str, name: str) -> str:
    for line in out.splitlines():
        cols = line.split()
        if cols and cols[0] == name:
            return cols[1]
    raise AssertionError(f"{name} not in table:\n{out}")


def test_cli_default_prints_middle_table(capsys):
    code, out, err = run_params([], capsys)
    assert code == 0 and err == ""
    for name in FIELD_NAMES:
        assert table_value(out, name)
    assert table_value(out, "n_fib") == "0.35"
    assert table_value(out, "mu_fib") == "0.0123"
    assert table_value(out, "E_fm_bar") == "7.9704"


def test_cli_preset_set_and_out(tmp_path, capsys):
    out_file = tmp_path / "plate.toml"
    code, out, err = run_params(
        ["--preset", "low", "--set", "b_S=2.5", "cd0_over_beta=0.02",
         "--set", "evolving_regularization=0", "--out", str(out_file)], capsys)
    assert code == 0, err
    assert table_value(out, "n_fib") == "0.15" and table_value(out, "b_S") == "2.5"
    exp = preset("low").replace(b_S=2.5, cd0_over_beta=0.02, evolving_regularization=False)
    assert ClotParameters.from_toml(out_file) == exp


def test_cli_from_file(tmp_path, capsys):
    path = tmp_path / "in.toml"
    path.write_text('preset = "high"\nY0_fib = 0.003\n')
    code, out, _ = run_params(["--from", str(path), "--set", "Y0_m=0.0005"], capsys)
    assert code == 0
    assert table_value(out, "n_fib") == "0.643"
    assert table_value(out, "Y0_fib") == "0.003" and table_value(out, "Y0_m") == "0.0005"
    # a file without preset key takes --preset as its base
    path.write_text("Y0_fib = 0.003\n")
    code, out, _ = run_params(["--preset", "low", "--from", str(path)], capsys)
    assert code == 0 and table_value(out, "n_fib") == "0.15"


@pytest.mark.parametrize("argv, fragments", [
    (["--set", "n_fib=1.2"], ["n_fib = 1.2", "open interval (0, 1)"]),
    (["--set", "mu_fibb=0.1"], ["'mu_fibb'", "'mu_fib'"]),
    (["--set", "n_monomer=abc"], ["n_monomer = 'abc'", "integer"]),
    (["--set", "mu_fib"], ["NAME=VALUE"]),
    (["--set", "J_cp=0.4"], ["J_cp = 0.4", "set J_cp equal to n_0S"]),
])
def test_cli_invalid_value_exit_code_2(capsys, argv, fragments):
    code, out, err = run_params(argv, capsys)
    assert code == 2
    assert out == ""
    assert "Traceback" not in err and "error" in err
    for fragment in fragments:
        assert fragment in err


def test_cli_file_errors_exit_code_2(tmp_path, capsys):
    code, _, err = run_params(["--from", str(tmp_path / "missing.toml")], capsys)
    assert code == 2 and "missing.toml" in err
    path = tmp_path / "high.toml"
    path.write_text('preset = "high"\n')
    code, _, err = run_params(["--preset", "low", "--from", str(path)], capsys)
    assert code == 2 and "conflicts" in err


def test_cli_register_into_subparsers(capsys):
    parser = argparse.ArgumentParser(prog="clot-fenicsx")
    sub = parser.add_subparsers(dest="command", required=True)
    params_cmd.register(sub)
    args = parser.parse_args(["params", "--preset", "high", "--set", "swelling=current"])
    assert args.func is params_cmd.run
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert table_value(out, "n_fib") == "0.643" and table_value(out, "swelling") == "current"
    with pytest.raises(SystemExit):  # argparse rejects unknown presets itself
        parser.parse_args(["params", "--preset", "medium"])


def test_cli_run_with_minimal_namespace(capsys):
    assert params_cmd.run(argparse.Namespace(preset="low")) == 0
    assert table_value(capsys.readouterr().out, "n_fib") == "0.15"
