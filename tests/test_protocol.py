"""The material-model contract (``clot_fenicsx.constitutive.protocol.MaterialModel``):

* both models satisfy the runtime-checkable protocol, and every member is really implemented
  with the protocol's call signature (not just present);
* the internal variables and their initial values;
* ``initial_moduli`` against finite differences of the stress: the clot's (intact,
  instantaneous) moduli from the material-point driver at dt = 0 (no viscous flow, no monomer
  unfolding), the neo-Hookean's from its UFL stress;
* ``MaterialPoint`` with the demos' softening control (``cases.model_parameters``:
  viscous damage, residual solid) well past the stress maximum;
* the neo-Hookean solid has no return map, and a coupled problem with it runs.

One-cell COMM_SELF material points and a small coupled problem: valid serially and under
``mpirun -n 2``.
"""

from __future__ import annotations

import inspect

import numpy as np
import pytest
import ufl
from mpi4py import MPI

from clot_fenicsx.constitutive import (
    ClotModel,
    InternalVariable,
    MaterialModel,
    NeoHookeanSolid,
)
from clot_fenicsx.constitutive.evaluate import evaluate_scalar
from clot_fenicsx.parameters import SOFTENING_CONTROL, preset

MIDDLE = preset("middle")
CONTROLLED = MIDDLE.with_overrides(SOFTENING_CONTROL)


def models():
    return {
        "clot": ClotModel(MIDDLE),
        "clot_softening_control": ClotModel(CONTROLLED),
        "clot_current_swelling": ClotModel(MIDDLE.replace(swelling="current")),
        "neo_hookean": NeoHookeanSolid(mu=0.01, lmbda=0.02, k=1.0, cd0_over_beta=0.04),
    }


def protocol_members():
    """(methods, properties, data attributes) declared by MaterialModel."""
    methods, properties = {}, []
    for name, value in vars(MaterialModel).items():
        if name.startswith("_"):
            continue
        if isinstance(value, property):
            properties.append(name)
        elif inspect.isfunction(value):
            methods[name] = inspect.signature(value)
    data = [n for n in MaterialModel.__annotations__ if not n.startswith("_")]
    return methods, properties, data


def _shape(sig):
    """Names, kinds and whether each parameter has a default (annotations aside)."""
    return [(p.name, p.kind, p.default is inspect.Parameter.empty)
            for p in sig.parameters.values()]


@pytest.mark.parametrize("name", list(models()))
def test_model_implements_the_protocol(name):
    model = models()[name]
    assert isinstance(model, MaterialModel)
    methods, properties, data = protocol_members()
    assert {"material_state", "nonlocal_source", "initial_moduli", "make_return_map",
            "regularization", "permeability_of"} <= set(methods)
    assert {"critical_damage", "nonlocal_length"} <= set(properties)
    for member, sig in methods.items():
        impl = inspect.getattr_static(type(model), member)
        assert inspect.isfunction(impl), f"{name}.{member} is not a method"
        assert _shape(inspect.signature(impl)) == _shape(sig), (
            f"{name}.{member}{inspect.signature(impl)} differs from the protocol's {sig}")
        assert impl is not getattr(MaterialModel, member)  # not inherited: implemented
    for member in properties:
        assert isinstance(inspect.getattr_static(type(model), member), property), member
    assert isinstance(model.internal_variables, tuple)
    assert all(isinstance(iv, InternalVariable) for iv in model.internal_variables)
    assert 0.0 < model.n_0S < 1.0
    assert model.nonlocal_length >= 0.0
    mu0, lam0 = model.initial_moduli()
    assert mu0 > 0.0 and lam0 > -2.0 / 3.0 * mu0  # positive definite small-strain energy
    d_cri = model.critical_damage
    assert d_cri is None or 0.0 < d_cri <= 1.0
    assert isinstance(model.parameter_dict(), dict) and model.parameter_dict()


def test_an_incomplete_model_is_not_a_material_model():
    class NoSource:  # everything but nonlocal_source
        pass

    solid = NeoHookeanSolid(mu=0.01, lmbda=0.02, k=1.0)
    for member in dir(solid):
        if not member.startswith("_") and member != "nonlocal_source":
            setattr(NoSource, member, getattr(type(solid), member, getattr(solid, member)))
    assert not isinstance(NoSource(), MaterialModel)


def test_dt_is_an_explicit_keyword():
    """No hidden time step: ``dt`` is keyword-only and required by material_state, and the
    clot's damage law takes it explicitly (no state remembered between calls)."""
    for model in models().values():
        p = inspect.signature(type(model).material_state).parameters["dt"]
        assert p.kind is inspect.Parameter.KEYWORD_ONLY and p.default is inspect.Parameter.empty
    clot = ClotModel(CONTROLLED)
    assert not hasattr(clot, "_time_step")
    p = inspect.signature(clot.damage_from_driving_force).parameters["dt"]
    assert p.kind is inspect.Parameter.KEYWORD_ONLY and p.default is inspect.Parameter.empty


def test_internal_variables_and_initial_values():
    clot = ClotModel(MIDDLE)
    ivs = {iv.name: iv for iv in clot.internal_variables}
    assert set(ivs) == {"Cv_inv", "lam_fm", "d"}
    np.testing.assert_array_equal(ivs["Cv_inv"].initial_value(), np.eye(3))
    assert ivs["lam_fm"].initial_value() == 1.0 and ivs["d"].initial_value() == 0.0
    assert ivs["Cv_inv"].initial_value(4).shape == (4, 3, 3)
    assert NeoHookeanSolid(mu=1.0, lmbda=1.0, k=1.0).internal_variables == ()
    with pytest.raises(ValueError, match="initial"):
        InternalVariable("x", (), "two", "not an initial value")


# ------------------------------------------------------------------ initial moduli
@pytest.mark.parametrize("params", [MIDDLE, CONTROLLED, MIDDLE.replace(swelling="current")],
                         ids=["middle", "softening_control", "current_swelling"])
def test_clot_initial_moduli_are_the_small_strain_stiffness(point, params):
    """Central differences of the effective Cauchy stress of the material point at dt = 0
    (the viscous branch and lambda_fm do not move: the instantaneous response), d = 0 (Y_eqv
    < 1 at these strains): confined strain F = diag(1 +- h, 1, 1) gives T11' = lambda_0 + 2
    mu_0, T22' = lambda_0; simple shear F = I +- h e1 (x) e2 gives T12' = mu_0."""
    model = ClotModel(params)
    mu0, lam0 = model.initial_moduli()
    mp = point(params)
    h = 1e-5

    def stress(F):
        mp.reset()
        vals = mp.solve(F, 0.0)
        assert vals.d == 0.0 and vals.lam_fm == 1.0
        return vals.T_E

    E11 = np.zeros((3, 3))
    E11[0, 0] = 1.0
    E12 = np.zeros((3, 3))
    E12[0, 1] = 1.0
    dT = (stress(np.eye(3) + h * E11) - stress(np.eye(3) - h * E11)) / (2 * h)
    dS = (stress(np.eye(3) + h * E12) - stress(np.eye(3) - h * E12)) / (2 * h)
    print(f"mu_0 {mu0:.6g}, lambda_0 {lam0:.6g} MPa; finite differences: T11' {dT[0, 0]:.6g}, "
          f"T22' {dT[1, 1]:.6g}, T12' {dS[0, 1]:.6g}")
    assert dT[0, 0] == pytest.approx(lam0 + 2.0 * mu0, rel=1e-6)
    assert dT[1, 1] == pytest.approx(lam0, rel=1e-6)
    assert dT[2, 2] == pytest.approx(lam0, rel=1e-6)
    assert dS[0, 1] == pytest.approx(mu0, rel=1e-6)
    assert dS[1, 0] == pytest.approx(mu0, rel=1e-6)
    assert stress(np.eye(3)) == pytest.approx(np.zeros((3, 3)), abs=1e-15)  # stress-free
    # the instantaneous moduli include the viscous branch: above the equilibrium linear
    # combination of the constituents' constants, which the residual solid uses
    assert mu0 > params.n_fib * params.n_0S * (params.mu_fib + params.mu_e_fib)


def test_neo_hookean_initial_moduli_are_the_small_strain_stiffness():
    model = NeoHookeanSolid(mu=0.013, lmbda=0.031, k=1.0)
    mu0, lam0 = model.initial_moduli()
    h = 1e-6

    def P(F):
        s = model.material_state(ufl.as_matrix(F.tolist()), None, {}, {}, dt=None)
        Pe = model.effective_first_piola(s)
        return np.array([[evaluate_scalar(Pe[i, j]) for j in range(3)] for i in range(3)])

    E11 = np.zeros((3, 3))
    E11[0, 0] = 1.0
    E12 = np.zeros((3, 3))
    E12[0, 1] = 1.0
    dT = (P(np.eye(3) + h * E11) - P(np.eye(3) - h * E11)) / (2 * h)
    dS = (P(np.eye(3) + h * E12) - P(np.eye(3) - h * E12)) / (2 * h)
    assert dT[0, 0] == pytest.approx(lam0 + 2 * mu0, rel=1e-8)
    assert dT[1, 1] == pytest.approx(lam0, rel=1e-8)
    assert dS[0, 1] == pytest.approx(mu0, rel=1e-8)


def test_contact_penalty_and_bench_baseline_use_the_initial_moduli():
    from clot_fenicsx import bench
    from clot_fenicsx.contact import reference_modulus

    for model in models().values():
        mu, lm = model.initial_moduli()
        assert reference_modulus(model) == pytest.approx(mu * (3 * lm + 2 * mu) / (lm + mu),
                                                         rel=1e-14)
    clot = ClotModel(MIDDLE)
    base = bench.baseline_model(clot)
    assert base.initial_moduli() == clot.initial_moduli()
    assert base.n_0S == clot.n_0S
    assert base.nonlocal_length == pytest.approx(clot.nonlocal_length, rel=1e-14)
    assert base.k == pytest.approx(float(clot.permeability_of(1.0)), rel=1e-14)


# ------------------------------------------------------------------ softening control
def test_material_point_with_the_demos_softening_control(point):
    """The demos' softening control (``cases.model_parameters``, tau_d scaled to the load rate)
    at a material point, undrained tension well past the stress maximum: the stress stays
    finite and softens to a fraction of its maximum, the damage never decreases, stays below
    d_cri and obeys the viscous law step by step."""
    from clot_fenicsx.cases import model_parameters
    from clot_fenicsx.material_point import peak, run_uniaxial

    rate = 0.05  # 1/s
    p = model_parameters(MIDDLE, True, rate)
    assert p.tau_d > 0 and p.f_res > 0 and not p.degrade_compaction
    r = run_uniaxial(p, "undrained", rate, 4.0, steps=300, point=point(p))
    t, d, Y, T = (np.asarray(r[k]) for k in ("t", "d", "Y_eqv", "T11"))
    assert np.all(np.isfinite(T)) and np.all(np.isfinite(r["T_E"]))
    assert np.all(np.diff(d) >= 0.0)
    assert np.all(d < p.d_cri)
    dt = np.diff(t)
    d_inf = p.d_cri * (1.0 - np.exp(-p.b_S * np.maximum(Y[1:] - 1.0, 0.0)))
    np.testing.assert_allclose(d[1:], d[:-1] + dt / (p.tau_d + dt) * np.maximum(d_inf - d[:-1],
                                                                                0.0),
                               rtol=0, atol=1e-8)
    T_max, lam_max, i = peak(r)
    print(f"peak T11 {T_max:.4g} MPa at lambda {lam_max:.4g}; last T11 {T[-1]:.3g} MPa, "
          f"d/d_cri {d[-1] / p.d_cri:.6f}")
    assert i < len(T) - 1  # the maximum is passed
    # softened well past the maximum (measured: d = 0.98 d_cri, T11 = 0.13 of the peak)
    assert d[-1] > 0.95 * p.d_cri
    assert 0.0 < T[-1] < 0.25 * T_max


# ------------------------------------------------------------------ no internal variables
def test_neo_hookean_has_no_return_map_and_a_coupled_problem_runs():
    from helpers import tagged_rectangle

    from clot_fenicsx.boundary import Displacement, Drained
    from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

    model = NeoHookeanSolid(mu=0.01, lmbda=0.02, k=1e-2)
    assert model.make_return_map(None, None, None, None) is None
    msh, tags, groups = tagged_rectangle(MPI.COMM_WORLD, 1.0, 1.0, 4, 4)
    conditions = [Displacement("bottom", 1), Displacement("left", 0),
                  Displacement("top", 1, rate=0.01), Drained("top")]
    pb = CoupledProblem(msh, tags, groups, model, conditions, prefix="protocol_nh_")
    assert pb.return_map is None and pb.state is None
    records = Simulation(pb, TimeStepping(t_end=2.0, dt=1.0)).run()
    assert len(records) == 2 and all(r.snes_iterations >= 1 for r in records)
    assert np.isfinite(records[-1].force) and records[-1].force != 0.0
    # with the clot model the factory gives its return map
    from clot_fenicsx.return_map import ClotReturnMap

    clot = CoupledProblem(msh, tags, groups, ClotModel(MIDDLE), conditions, prefix="protocol_c_")
    assert isinstance(clot.return_map, ClotReturnMap)
    pb.solver.destroy()
    clot.solver.destroy()
