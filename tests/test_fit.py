"""clot-fenicsx fit: recovery of known parameters from synthetic curves, the correlation
warning of an unidentifiable pair, the same fit on 1 and 2 ranks, and the data file's
errors (each with its file and line)."""

import argparse
import json

import numpy as np
import pytest
from mpi4py import MPI

from clot_fenicsx.fit import (
    EXAMPLE_PARAMETERS,
    FitInput,
    FitInputError,
    example_curves,
    fit,
    read_fit_input,
)
from clot_fenicsx.parameters import ClotParameters, preset

# coarse curves (one model step per point) so that a fit takes seconds; the data come from
# the same discretisation, so the recovery measures the optimiser and the statistics
STRETCH_INCREMENT = 0.04
POINTS = 50


def _fit_input(curves, names, factors, lower=None, upper=None):
    truth = preset("middle")
    start = truth.replace(**{n: getattr(truth, n) * f for n, f in zip(names, factors)})
    lo = np.array([0.0] * len(names)) if lower is None else np.asarray(lower)
    hi = np.array([np.inf] * len(names)) if upper is None else np.asarray(upper)
    return FitInput(path=None, start=start, names=tuple(names), lower=lo, upper=hi,
                    log=np.ones(len(names), bool), curves=curves, max_evaluations=60,
                    stretch_increment=STRETCH_INCREMENT)


@pytest.fixture(scope="module")
def synthetic():
    # two rates undrained and one drained, 1 % multiplicative noise with a fixed seed
    curves = example_curves(points=POINTS, stretch_increment=STRETCH_INCREMENT, seed=3)
    names = list(EXAMPLE_PARAMETERS)
    factors = [1.3, 0.7, 1.3, 0.7]  # 30 % away from the truth
    return _fit_input(curves, names, factors)


@pytest.mark.ci_lane("host")
@pytest.mark.skip_in_parallel  # the 1-vs-2-rank check is the one-parameter fit below
def test_fit_recovers_the_parameters_of_synthetic_curves(synthetic, comm):
    result = fit(synthetic, comm)
    truth = preset("middle")
    assert result.optimizer["status"] > 0
    for j, n in enumerate(result.names):
        true, got, se = getattr(truth, n), result.values[n], result.stats.std_error[j]
        assert abs(got / true - 1.0) < 0.03, (n, got, true)
        assert abs(got - true) < 2.0 * se + 1e-3 * true, (n, got, true, se)
        assert 0 < se < 0.05 * true  # the data determine every parameter
    # the residual variance is that of the 1 % noise: RMS error ~ 1 % of the stress
    for name, rel in result.rms_relative.items():
        assert 0.002 < rel < 0.02, (name, rel)
    assert not [w for w in result.warnings if "correlate" in w or "bound" in w]


@pytest.mark.ci_lane("chroot")
@pytest.mark.skipif(MPI.COMM_WORLD.size == 1, reason="compares a distributed fit with a serial one")
def test_the_same_fit_on_one_and_two_ranks(synthetic, comm):
    # one parameter from 20 % away: the distributed fit and the same fit serially on each
    # rank give the same numbers (the four-parameter fit above is serial only, for time)
    one = _fit_input(synthetic.curves, ["mu_fib"], [0.8])
    result = fit(one, comm)
    serial = fit(one, MPI.COMM_SELF)
    assert result.values["mu_fib"] == pytest.approx(preset("middle").mu_fib, rel=0.03)
    assert serial.values["mu_fib"] == pytest.approx(result.values["mu_fib"], rel=1e-10)
    assert serial.evaluations == result.evaluations
    np.testing.assert_allclose(serial.stats.std_error, result.stats.std_error, rtol=1e-8)


@pytest.mark.ci_lane("chroot")
def test_a_parameter_held_at_its_bound_is_reported(synthetic, comm):
    truth = preset("middle")
    one = _fit_input(synthetic.curves, ["mu_fib"], [0.8], upper=[0.9 * truth.mu_fib])
    result = fit(one, comm)
    assert result.values["mu_fib"] == pytest.approx(0.9 * truth.mu_fib, rel=1e-6)
    assert any("mu_fib is at its upper bound" in w for w in result.warnings), result.warnings


@pytest.mark.ci_lane("chroot")
def test_unidentifiable_pair_is_reported(comm, mpi_tmp_path):
    # loaded much faster than the network relaxes (phi/mu_e ~ 10 s, test 0.3 s), the
    # equilibrium and the non-equilibrium fibrin moduli act as one elastic modulus: only
    # their sum is determined (fit through the command, which writes the outputs)
    from clot_fenicsx.commands.fit import run

    curves = example_curves(points=20, stretch_max=1.3, stretch_increment=0.015,
                            curves=(("fast", "undrained", 1.0),), seed=5)
    lines = ['start = "middle"', 'parameters = ["mu_fib", "mu_e_fib"]',
             "stretch_increment = 0.015", "max_evaluations = 30", "",
             "[initial]", "mu_fib = 0.014", "mu_e_fib = 0.008"]
    c = curves[0]
    lines += ["", "[[curve]]", 'name = "fast"', 'condition = "undrained"',
              "stretch_rate = 1.0",
              "stretch = [" + ", ".join(f"{x:.10g}" for x in c.stretch) + "]",
              "stress = [" + ", ".join(f"{x:.10g}" for x in c.stress) + "]"]
    data = mpi_tmp_path / "pair.toml"
    if comm.rank == 0:
        data.write_text("\n".join(lines) + "\n")
    comm.Barrier()
    out = mpi_tmp_path / "out"
    args = argparse.Namespace(data=str(data), example=False, out=str(out), overwrite=False,
                              no_plots=False)
    assert run(args) in (0, 1)
    comm.Barrier()
    summary = json.loads((out / "fit.json").read_text())
    corr = summary["correlation"]["matrix"][0][1]
    assert abs(corr) > 0.95
    assert any("mu_fib and mu_e_fib correlate" in w for w in summary["warnings"])
    fitted = ClotParameters.from_toml(out / "parameters.toml")
    assert fitted.mu_fib == pytest.approx(summary["parameters"]["mu_fib"]["value"])
    assert fitted.n_fib == preset("middle").n_fib
    assert (out / "figures" / "fast.png").stat().st_size > 1000


# --- bad input ----------------------------------------------------------------------------

GOOD_CURVE = """
[[curve]]
name = "c"
condition = "undrained"
stretch_rate = 0.01
file = "c.csv"
stretch_column = "stretch"
stress_column = "P [kPa]"
stress_unit = "kPa"
"""


def _write(tmp_path, toml, csv="stretch,P [kPa]\n1.1,1.0\n1.2,2.0\n1.3,2.5\n"):
    (tmp_path / "c.csv").write_text(csv)
    path = tmp_path / "data.toml"
    path.write_text(toml)
    return path


def _error(tmp_path, toml, csv=None):
    path = _write(tmp_path, toml, *([] if csv is None else [csv]))
    with pytest.raises(FitInputError) as info:
        read_fit_input(path)
    return str(info.value)


def test_good_input_reads(tmp_path):
    timed = GOOD_CURVE.replace("stretch_rate = 0.01", 'time_column = "t"').replace(
        'name = "c"', 'name = "timed"')
    fit_input = read_fit_input(_write(
        tmp_path, 'parameters = ["mu_fib"]\n' + GOOD_CURVE + timed,
        csv="t,stretch,P [kPa]\n5,1.1,1.0\n10,1.2,2.0\n20,1.3,2.5\n"))
    c, timed = fit_input.curves
    np.testing.assert_allclose(c.stress, [1e-3, 2e-3, 2.5e-3])
    np.testing.assert_allclose(c.time, [10.0, 20.0, 30.0])
    np.testing.assert_allclose(timed.time, [5.0, 10.0, 20.0])
    assert fit_input.lower[0] == 0.0 and fit_input.log[0]


@pytest.mark.parametrize("toml, csv, expected", [
    ('parameters = ["mu_fibb"]\n' + GOOD_CURVE, None,
     r"data.toml:1: unknown parameter 'mu_fibb' \(did you mean 'mu_fib'"),
    ('parameters = ["mu_fib"]\n' + GOOD_CURVE, "stretch,P\n1.1,1\n",
     r"c.csv:1: no column 'P \[kPa\]'"),
    ('parameters = ["mu_fib"]\n' + GOOD_CURVE, "stretch,P [kPa]\n1.1,1\n1.2,x\n1.3,2\n",
     r"c.csv:3: column 'P \[kPa\]' = 'x' is not a number"),
    ('parameters = ["mu_fib"]\n' + GOOD_CURVE, "stretch,P [kPa]\n1.1,1\n1.3,2\n1.2,3\n",
     r"c.csv:4: .*stretch 1.2 after 1.3: the stretch must increase"),
    ('parameters = ["mu_fib"]\n[bounds]\nmu_fib = [-1.0, 1.0]\n' + GOOD_CURVE, None,
     r"data.toml:3: bounds of 'mu_fib' = \[-1.0, 1.0\] are outside its allowed range > 0"),
    ('parameters = ["mu_fib"]\n' + GOOD_CURVE.replace("0.01", "0.0"), None,
     r"data.toml:6: curve 'c': stretch_rate = 0.0 must be a number > 0"),
    ('parameters = ["Y0_fib"]\n' + GOOD_CURVE, None,
     r"data.toml:1: 'Y0_fib' is a damage parameter: .*softening branch"),
    ('parameters = ["swelling"]\n' + GOOD_CURVE, None,
     r"data.toml:1: parameter 'swelling' is an option"),
    ('parameters = ["mu_fib"]\n' + GOOD_CURVE.replace("undrained", "wet"), None,
     r"data.toml:5: curve 'c': condition = 'wet'; allowed: 'undrained', 'drained'"),
])
def test_bad_input_names_file_and_line(tmp_path, toml, csv, expected):
    import re

    message = _error(tmp_path, toml, csv)
    assert re.search(expected, message), message


@pytest.mark.ci_lane("host")
def test_example_data_file_reads_and_holds_the_truth(tmp_path):
    from clot_fenicsx.fit import example_toml

    path = tmp_path / "data.toml"
    path.write_text(example_toml())
    fit_input = read_fit_input(path)
    assert fit_input.names == tuple(EXAMPLE_PARAMETERS)
    assert [c.stretch.size for c in fit_input.curves] == [200, 200, 200]
    truth = preset("middle")
    for n, factor in EXAMPLE_PARAMETERS.items():  # the start is 30 % off the truth
        assert getattr(fit_input.start, n) == pytest.approx(getattr(truth, n) * factor,
                                                            rel=1e-5)
    # the data are the truth's curves with 1 % noise: ~1 % scatter about the model
    from clot_fenicsx.fit import ModelCurves

    model = ModelCurves(fit_input, MPI.COMM_SELF)
    stress, failure = model.curve_stress(truth, 0)
    assert failure is None
    scatter = np.std(fit_input.curves[0].stress / stress - 1.0)
    assert 0.007 < scatter < 0.013
