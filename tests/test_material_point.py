"""The material-point driver (clot_fenicsx.material_point), its CLI command and plot, and the
trends of the paper's parametric studies at a homogeneous point.

One-cell COMM_SELF mesh: valid serially and under ``mpirun -n 2``. The parametric studies and
the CLI/plot tests are serial only (``skip_in_parallel``: on 2 ranks they would only repeat
the same single-point computation on each rank).
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from clot_fenicsx.material_point import (
    CSV_COLUMNS,
    default_steps,
    peak,
    run_uniaxial,
    write_csv,
)
from clot_fenicsx.parameters import preset

NO_DAMAGE = {"Y0_fib": 1e3, "Y0_m": 1e3}  # thresholds never reached: isolates the elasticity
FROZEN_MONOMERS = {"H_fm": 1e15}  # lambda_fm cannot evolve: the freely jointed chain




def run(point, params, case="undrained", rate=1 / 400, lam_max=1.1, steps=10):
    return run_uniaxial(params, case, rate, lam_max, steps, point=point(params))


def value_at(r, key, lam):
    i = int(np.argmin(np.abs(r["lam"] - lam)))
    assert abs(r["lam"][i] - lam) < 1e-12
    return r[key][i]


# ------------------------------------------------------------------ load cases
def test_undrained_kinematics_and_stresses(point):
    """J = 1, lambda2 = 1/lambda; p = T_E,22 (zero lateral total stress); T11 = T_E,11 - p;
    P11 = lambda2 T11; row 0 is the rest state."""
    p = preset("middle")
    r = run(point, p, lam_max=1.5, steps=10)
    assert np.allclose(r["J"], 1.0, atol=1e-14) and np.allclose(r["lam2"] * r["lam"], 1.0)
    assert np.allclose(r["p"], r["T_E"][:, 1, 1], rtol=0, atol=0)
    assert np.allclose(r["T11"], r["T_E"][:, 0, 0] - r["p"], rtol=1e-14, atol=1e-18)
    assert np.allclose(r["P11"], r["lam2"] * r["T11"], rtol=1e-14, atol=1e-18)
    assert r["t"][0] == 0.0 and r["lam"][0] == 1.0 and abs(r["T11"][0]) < 1e-14
    assert np.all(np.diff(r["T11"]) > 0)  # stiffening part, no damage yet at lambda < 1.3
    assert np.all(r["p"][1:] < 0)  # tension sucks fluid: negative pore pressure


def test_drained_lateral_stress_free(point):
    """p = 0 and T_E,22 = 0 to round-off; the clot swells (J > 1, draws fluid in) and
    contracts laterally less than at J = 1."""
    p = preset("middle")
    r = run(point, p, case="drained", lam_max=1.5, steps=10)
    assert np.all(r["p"] == 0.0)
    assert np.max(np.abs(r["T_E"][:, 1, 1])) < 1e-11 * p.mu_fib
    assert np.all(r["J"][1:] > 1.0) and np.all(np.diff(r["J"]) > 0)
    assert np.all(r["lam2"][1:] > 1.0 / r["lam"][1:]) and np.all(r["lam2"][1:] < 1.0)
    assert np.allclose(r["T11"], r["T_E"][:, 0, 0], rtol=0, atol=0)


def test_csv_file(point, tmp_path):
    """The CSV has exactly the columns t,lam,lam2,J,T11,P11,lambda_fm,d,Y_eqv and round-trips."""
    p = preset("middle")
    r = run(point, p, lam_max=1.2, steps=4)
    path = tmp_path / "mp.csv"
    write_csv(r, path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS == ("t", "lam", "lam2", "J", "T11", "P11",
                                             "lambda_fm", "d", "Y_eqv")
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (5, 9)
    for j, c in enumerate(CSV_COLUMNS):
        assert np.allclose(data[:, j], r[c], rtol=1e-9, atol=1e-18), c


def test_default_steps():
    assert default_steps(3.0) == 400 and default_steps(1.001) == 1


# ------------------------------------------------------------------ trends before damage
@pytest.mark.ci_lane("host")
@pytest.mark.skip_in_parallel
def test_trends_before_damage(point):
    """At lambda = 1.1 (d = 0): more fibrin -> stiffer; faster -> stiffer (viscous overstress
    of the fibrin network); undrained (J = 1) stiffer than drained."""
    T = {}
    for name in ("low", "middle", "high"):
        r = run(point, preset(name))
        assert value_at(r, "d", 1.1) == 0.0
        T[name] = value_at(r, "T11", 1.1)
    assert 0 < T["low"] < T["middle"] < T["high"]
    p = preset("middle")
    slow, fast = run(point, p, rate=1 / 2000), run(point, p, rate=1 / 30)
    assert value_at(fast, "T11", 1.1) > 1.2 * value_at(slow, "T11", 1.1)
    for rate in (1 / 2000, 1 / 30):
        und = run(point, p, "undrained", rate)
        dra = run(point, p, "drained", rate)
        assert value_at(und, "T11", 1.1) > 1.2 * value_at(dra, "T11", 1.1)


@pytest.mark.skip_in_parallel
def test_peak_is_caused_by_damage(point):
    """Middle preset, undrained, 1/30 1/s: T11 passes a maximum (softening) with d > 0 there;
    without damage the response keeps stiffening."""
    p = preset("middle")
    r = run(point, p, rate=1 / 30, lam_max=3.0, steps=100)
    T_peak, lam_peak, i = peak(r)
    assert 0 < i < len(r["t"]) - 1 and 1.5 < lam_peak < 2.5
    assert r["d"][i] > 0.1 and r["T11"][-1] < 0.9 * T_peak
    intact = run(point, p.replace(**NO_DAMAGE), rate=1 / 30, lam_max=3.0, steps=100)
    assert np.all(np.diff(intact["T11"]) > 0) and np.all(intact["d"] == 0)


# ------------------------------------------------------------------ unfolding (Figs. 7, 8)
N_SMALL = 9  # locking stretch sqrt(n) = 3 reached at lambda ~ 4: unfolding matters


@pytest.mark.ci_lane("chroot")
@pytest.mark.skip_in_parallel
def test_rigid_monomer_limit_is_freely_jointed_chain(point):
    """Fig. 8 trend: as E_fm -> infinity, lambda_fm -> 1 and the stress rises to the freely
    jointed chain (lambda_fm = 1) stress; softer monomers unfold more and soften the fibre."""
    base = preset("middle").replace(n_monomer=N_SMALL, **NO_DAMAGE)
    lam = 3.5
    fjc = run(point, base.replace(**FROZEN_MONOMERS), lam_max=lam, steps=100)
    assert np.all(fjc["lambda_fm"] == 1.0)
    T_fjc = value_at(fjc, "T11", lam)
    res = [run(point, base.replace(E_fm_ratio=E), lam_max=lam, steps=100)
           for E in (3.0, 30.0, 3000.0)]
    lam_fm = [value_at(r, "lambda_fm", lam) for r in res]
    T = [value_at(r, "T11", lam) for r in res]
    assert lam_fm[0] > lam_fm[1] > lam_fm[2] > 1.0 and lam_fm[2] - 1.0 < 5e-3
    assert T[0] < T[1] < T[2] < T_fjc
    assert abs(T[2] - T_fjc) < 0.03 * T_fjc
    assert T[0] < 0.5 * T_fjc  # unfolding removes most of the locking stiffening


@pytest.mark.ci_lane("chroot")
@pytest.mark.skip_in_parallel
def test_larger_monomer_count_delays_stiffening(point):
    """Fig. 7 trend: with rigid monomers (FJC) a fibre of fewer monomers locks earlier (stress
    and stiffening grow faster); with unfolding (E_fm ratio 3) fewer monomers unfold more."""
    stiffening, T, lam_fm = [], [], []
    for n in (N_SMALL, 16, 36):
        base = preset("middle").replace(n_monomer=n, **NO_DAMAGE)
        fjc = run(point, base.replace(**FROZEN_MONOMERS), lam_max=4.0, steps=60)
        T.append(value_at(fjc, "T11", 3.5))
        stiffening.append((value_at(fjc, "T11", 4.0) - value_at(fjc, "T11", 3.5))
                          / (value_at(fjc, "T11", 2.5) - value_at(fjc, "T11", 2.0)))
        unf = run(point, base, lam_max=4.0, steps=60)
        lam_fm.append(value_at(unf, "lambda_fm", 4.0))
    assert T[0] > T[1] > T[2]
    assert stiffening[0] > stiffening[1] > stiffening[2]
    assert lam_fm[0] > lam_fm[1] > lam_fm[2] > 1.0


# ------------------------------------------------------------------ CLI and plot
@pytest.mark.skip_in_parallel
def test_cli_material_point(tmp_path, capsys):
    from clot_fenicsx.cli import main

    out, png = tmp_path / "u.csv", tmp_path / "u.png"
    rc = main(["material-point", "--preset", "middle", "--case", "undrained",
               "--stretch-rate", "0.0333", "--stretch-max", "2.5", "--steps", "60",
               "--out", str(out), "--plot", str(png)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "peak T11" in text
    with open(out, newline="") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == list(CSV_COLUMNS) and len(rows) == 62
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


@pytest.mark.skip_in_parallel
@pytest.mark.parametrize("argv", [
    ["--stretch-rate", "0", "--stretch-max", "2"],
    ["--stretch-rate", "0.01", "--stretch-max", "1"],
    ["--stretch-rate", "0.01", "--stretch-max", "-0.5"],
    ["--stretch-rate", "0.01", "--stretch-max", "2", "--steps", "0"],
    ["--stretch-rate", "0.01", "--stretch-max", "2", "--set", "n_fib=1.5"],
    ["--stretch-rate", "0.01", "--stretch-max", "2", "--set", "no_such=1"],
    ["--stretch-rate", "0.01", "--stretch-max", "2", "--case", "wet"],
])
def test_cli_bad_values_exit_2(argv, capsys):
    from clot_fenicsx.cli import main

    try:
        rc = main(["material-point", *argv])
    except SystemExit as exc:  # argparse errors
        rc = exc.code
    assert rc == 2
    assert "error" in capsys.readouterr().err


@pytest.mark.skip_in_parallel
def test_plot_several_curves(point, tmp_path):
    from clot_fenicsx.curve_plots import plot_uniaxial

    p = preset("middle")
    a = run(point, p, rate=1 / 30, lam_max=1.5, steps=10)
    b = run(point, p, case="drained", rate=1 / 30, lam_max=1.5, steps=10)
    path = tmp_path / "two.png"
    plot_uniaxial([("undrained", a), ("drained", b)], path, title="test")
    assert path.read_bytes()[:4] == b"\x89PNG"


def test_viscous_damage_follows_its_law(point):
    """With tau_d > 0 (the softening control) the point's damage obeys, step by step,
    d_{n+1} = d_n + dt/(tau_d + dt) <d_inf(Y_{n+1}) - d_n>, d_inf = d_cri (1 - exp(-b <Y - 1>)),
    and lags behind d_inf (the material point passes its time step to the law)."""
    from clot_fenicsx.material_point import run_uniaxial
    from clot_fenicsx.parameters import preset

    p = preset("middle").replace(tau_d=2.0)
    r = run_uniaxial(p, "undrained", 0.01, 4.0, point=point(p))
    t, d, Y = np.asarray(r["t"]), np.asarray(r["d"]), np.asarray(r["Y_eqv"])
    dt = np.diff(t)
    theta = dt / (p.tau_d + dt)
    d_inf = p.d_cri * (1.0 - np.exp(-p.b_S * np.maximum(Y[1:] - 1.0, 0.0)))
    assert d[-1] > 0.3  # the law is exercised well into damage
    np.testing.assert_allclose(d[1:], d[:-1] + theta * np.maximum(d_inf - d[:-1], 0.0),
                               rtol=0, atol=1e-8)
    assert np.all(d[1:] <= d_inf + 1e-12) and np.max(d_inf - d[1:]) > 1e-3  # it lags
