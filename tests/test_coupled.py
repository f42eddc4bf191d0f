r"""Verification of the coupled (u, p, Ybar) solver with the clot model (``ClotModel``, preset
"middle"), through ``CoupledProblem`` and ``Simulation`` as a user would run them.

* rest: no load, stress-free reference state: u, p, Ybar and the internal variables stay
  exactly at their initial values for 10 steps;
* homogeneous plane-strain block in uniaxial tension (rollers left/bottom, right face moved,
  top free) against the material-point driver (``clot_fenicsx.material_point``) at the same
  stretches and times: (a) impermeable all round (undrained, J = 1), (b) a 0.05 mm block
  drained on its free faces, slow enough for p ~ 0 (drained); axial P11 = reaction / height;
* damage never decreases at any quadrature point in a load-unload cycle of a notched strip;
* Newton's quadratic convergence on a one-step 15 % stretch of the notched strip;
* the same force-displacement curve on 1 and 2 ranks (run under ``mpirun -n 2``);
* a 3D box with rollers on the z faces (plane strain) gives the 2D block's force.

All problems share one compiled form per dimension (same model, same elements): the mesh
and the boundary conditions do not enter the generated code.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest
from helpers import (
    SubField,
    global_max,
    global_min,
    notched_half_strip,
    tagged_box,
    tagged_rectangle,
)
from mpi4py import MPI

from clot_fenicsx.boundary import BoundaryConditionError, Displacement, Drained
from clot_fenicsx.constitutive import ClotModel
from clot_fenicsx.material_point import run_uniaxial
from clot_fenicsx.parameters import preset
from clot_fenicsx.simulation import CoupledProblem, OutputOptions, Simulation, TimeStepping

PARAMS = preset("middle")
WORLD = MPI.COMM_WORLD

# uniaxial tension of the block: stretch rate (1/s), final stretch, steps
RATE, STRETCH, STEPS = 0.01, 1.3, 10


def clot():
    return ClotModel(PARAMS)


# --- rest ----------------------------------------------------------------------------------------

def _rest(params):
    msh, tags, groups = tagged_rectangle(WORLD, 1.0, 1.0, 2, 2)
    conditions = [Displacement("left", 0), Displacement("bottom", 1), Drained("top")]
    pb = CoupledProblem(msh, tags, groups, ClotModel(params), conditions, prefix="rest_")
    initial = pb.state.snapshot()
    records = Simulation(pb, TimeStepping(t_end=10.0, dt=1.0)).run()
    assert len(records) == 10
    w_max = global_max(WORLD, np.abs(pb.w.x.array))
    iv_change = max(global_max(WORLD, np.abs(pb.state.current[k].x.array - initial[k]))
                    for k in initial)
    return w_max, iv_change


def test_rest_state():
    w_max, iv_change = _rest(PARAMS)
    assert w_max < 1e-14, f"max |(u, p, Ybar)| = {w_max:.3e} at rest"
    assert iv_change < 1e-14, f"internal variables moved by {iv_change:.3e} at rest"


@pytest.mark.ci_lane("host")
@pytest.mark.skip_in_parallel
def test_rest_state_current_swelling():
    w_max, iv_change = _rest(PARAMS.replace(swelling="current"))
    assert w_max < 1e-14 and iv_change < 1e-14


# --- homogeneous block vs the material-point driver ---------------------------------------------

def _block(case, comm=WORLD, dim=2):
    """Plane-strain uniaxial tension of a block; returns (axial P11 per step, problem)."""
    a = 1.0 if case == "undrained" else 0.05  # mm
    if dim == 2:
        msh, tags, groups = tagged_rectangle(comm, a, a, 2, 2)
        rollers = []
    else:
        msh, tags, groups = tagged_box(comm, a, a, a / 2, (2, 1, 1))
        rollers = [Displacement("back", 2), Displacement("front", 2)]
    conditions = [Displacement("left", 0), Displacement("bottom", 1),
                  Displacement("right", 0, rate=RATE * a)] + rollers
    if case == "drained":
        conditions += [Drained("right"), Drained("top")]
    pb = CoupledProblem(msh, tags, groups, clot(), conditions, prefix=f"block{dim}d_")
    t_end = (STRETCH - 1.0) / RATE
    records = Simulation(pb, TimeStepping(t_end=t_end, dt=t_end / STEPS)).run()
    depth = 1.0 if dim == 2 else a / 2
    return np.array([r.force for r in records]) / (a * depth), pb, records


@pytest.fixture(scope="module")
def undrained_block():
    return _block("undrained")


@pytest.mark.parametrize("case", ["undrained", "drained"])
def test_block_matches_material_point(case, undrained_block):
    P11, pb, records = undrained_block if case == "undrained" else _block(case)
    ref = run_uniaxial(PARAMS, case, RATE, STRETCH, steps=STEPS)
    assert len(records) == STEPS
    assert np.allclose([r.t for r in records], ref["t"][1:], rtol=1e-12)
    diff = np.max(np.abs(P11 - ref["P11"][1:])) / np.max(np.abs(ref["P11"]))
    print(f"block vs material point, {case}: max |P11 - P11_mp| / max P11 = {diff:.2e}, "
          f"final d = {ref['d'][-1]:.4f}")
    assert diff < 1e-3
    # the same damage and, undrained, the same pore pressure (p = T_E,22 of the driver)
    d_fe = pb.state.get("d")[: pb.layout.num_owned_cells * pb.layout.points_per_cell]
    assert global_max(WORLD, np.abs(d_fe - ref["d"][-1])) < 1e-6 + 1e-3 * ref["d"][-1]
    p = SubField(pb.W.sub(1), pb.w).values()
    if case == "undrained":
        assert ref["d"][-1] > 0.0  # the comparison includes the onset of damage
        assert global_max(WORLD, np.abs(p - ref["p"][-1])) < 1e-6 * abs(ref["p"][-1])
    else:
        assert global_max(WORLD, np.abs(p)) < 1e-3 * ref["P11"][-1]


# --- load paths ----------------------------------------------------------------------------------

@pytest.mark.skip_in_parallel
def test_displacement_path():
    c = Displacement("top", 1, path=[(0, 0), (4, 2.0), (8, 0)])
    assert [c.value(t) for t in (0, 1, 4, 6, 8, 9)] == pytest.approx([0, 0.5, 2, 1, 0, 0])
    assert c.is_loading and not Displacement("top", 1, path=((0, 0), (1, 0))).is_loading
    assert Displacement("top", 1, rate=0.5, target=1.0).value(3.0) == 1.0  # unchanged API
    with pytest.raises(BoundaryConditionError, match="increasing"):
        Displacement("top", 1, path=((0, 0), (0, 1)))
    with pytest.raises(BoundaryConditionError, match="either path or rate"):
        Displacement("top", 1, rate=1.0, path=((0, 0), (1, 1)))


# --- damage irreversibility ------------------------------------------------------------------

class RecordingSimulation(Simulation):
    """A Simulation that keeps the damage at the owned quadrature points of every step."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.d_history = []
        pb = self.problem
        self._n = pb.layout.num_owned_cells * pb.layout.points_per_cell

    def accept(self, *args, **kwargs):
        rec = super().accept(*args, **kwargs)
        self.d_history.append(self.problem.state.get("d")[: self._n].copy())
        return rec


def test_damage_never_decreases(mpi_tmp_path):
    """Load to 20 % stretch of the half strip and back to 0 (Displacement path): d at every
    quadrature point is non-decreasing while the driving force falls on unloading."""
    msh, tags, groups = notched_half_strip(WORLD, nx=8, ny=8)
    path = ((0.0, 0.0), (4.0, 2.0), (8.0, 0.0))  # (s, mm) on a 10 mm half height
    conditions = [Displacement("ligament", 1), Displacement("left", 0),
                  Displacement("top", 1, path=path), Drained("top")]
    pb = CoupledProblem(msh, tags, groups, clot(), conditions, thickness=6.5, prefix="cycle_")
    sim = RecordingSimulation(pb, TimeStepping(t_end=8.0, dt=1.0),
                              OutputOptions(directory=str(mpi_tmp_path), every=4))
    records = sim.run()
    assert [r.displacement for r in records] == pytest.approx(
        [0.5, 1.0, 1.5, 2.0, 1.5, 1.0, 0.5, 0.0])
    D = np.array(sim.d_history)
    dmax = global_max(WORLD, D[-1])
    assert 0.02 < dmax < 0.5, f"max damage {dmax}: the cycle must damage, but not heavily"
    assert global_min(WORLD, np.diff(D, axis=0)) >= 0.0
    # irreversibility was exercised: at the end d(Ybar) < d where the material is damaged
    ybar_now = pb.layout.evaluator(pb.forms.Ybar)()[: D.shape[1]]
    d_of_ybar = pb.model.damage.damage_from_driving_force(ybar_now, 0.0 * ybar_now)
    assert global_max(WORLD, D[-1] - d_of_ybar) > 0.5 * dmax
    # output: CSV rows as the records, damage field (cell averages) written at the end
    rows = list(csv.DictReader(open(mpi_tmp_path / "history.csv"))) if WORLD.rank == 0 else []
    rows = WORLD.bcast(rows, root=0)
    assert [float(r["force"]) for r in rows] == pytest.approx([r.force for r in records],
                                                              rel=1e-9)
    dg0 = sim.final_fields["damage"].x.array
    assert 0.0 < global_max(WORLD, dg0) <= dmax + 1e-12


def test_staggered_damage_coupling_reaches_the_implicit_solution():
    """damage_coupling="staggered" (d frozen in each solve, updated with Cv^-1 and lambda_fm)
    converges to the same steps as "implicit" (d(Ybar) inside the Newton solve): the same
    equations, solved another way; only the stagger tolerance separates them."""
    out = {}
    for coupling in ("implicit", "staggered"):
        msh, tags, groups = notched_half_strip(WORLD, nx=8, ny=8)
        conditions = [Displacement("ligament", 1), Displacement("left", 0),
                      Displacement("top", 1, rate=0.5), Drained("top")]
        pb = CoupledProblem(msh, tags, groups, clot(), conditions, thickness=6.5,
                            prefix=f"coupling_{coupling}_", damage_coupling=coupling,
                            stagger_tol=1e-9)
        records = Simulation(pb, TimeStepping(t_end=4.0, dt=1.0)).run()
        n = pb.layout.num_owned_cells * pb.layout.points_per_cell
        out[coupling] = (np.array([r.force for r in records]),
                         global_max(WORLD, pb.state.get("d")[:n]),
                         sum(r.stagger_passes for r in records))
        pb.solver.destroy()
    (f_i, d_i, passes_i), (f_s, d_s, passes_s) = out["implicit"], out["staggered"]
    print(f"implicit: d_max {d_i:.4g}, {passes_i} passes; staggered: d_max {d_s:.4g}, "
          f"{passes_s} passes; max force difference {np.max(np.abs(f_s / f_i - 1)):.2e}")
    assert d_i > 0.02  # damage is exercised
    np.testing.assert_allclose(f_s, f_i, rtol=1e-6)
    assert d_s == pytest.approx(d_i, rel=1e-5)
    assert passes_s >= passes_i  # the staggered coupling needs at least as many passes


# --- Newton ------------------------------------------------------------------------------------

def test_newton_quadratic():
    """One 15 % stretch step from rest of the notched half strip (damage starts at the notch
    tip): the SNES residual norms converge quadratically (consistent AD tangent)."""
    msh, tags, groups = notched_half_strip(WORLD, nx=8, ny=8)
    conditions = [Displacement("ligament", 1), Displacement("left", 0),
                  Displacement("top", 1, rate=1.5), Drained("top")]
    pb = CoupledProblem(msh, tags, groups, clot(), conditions, prefix="newton_")
    pb.forms.set_time(1.0, 1.0)
    pb.dirichlet.update(1.0)
    r = np.array(pb.solver.solve().residual_norms)
    # observed orders q_k = ln(r_k+1 / r_k) / ln(r_k / r_k-1), above the round-off floor
    # (~1e-13 r_0): r_k+1 >= 1e-11 r_0
    q = [np.log(r[k + 1] / r[k]) / np.log(r[k] / r[k - 1]) for k in range(1, len(r) - 1)
         if r[k + 1] >= 1e-11 * r[0]]
    rhat = r / r[0]
    C = [rhat[k + 1] / rhat[k] ** 2 for k in range(1, len(r) - 1) if r[k + 1] >= 1e-11 * r[0]]
    print(f"Newton: residual norms {r}, observed orders {np.round(q, 2)}, C {np.round(C, 2)}")
    assert len(r) - 1 <= 8
    assert q[-1] >= 1.8, f"last observed order {q[-1]:.2f} (norms {r})"
    assert C[-1] <= 10.0


# --- 1 vs 2 ranks --------------------------------------------------------------------------------

def _strip_curve(comm):
    msh, tags, groups = notched_half_strip(comm, nx=8, ny=8)
    conditions = [Displacement("ligament", 1), Displacement("left", 0),
                  Displacement("top", 1, rate=0.5), Drained("top")]
    pb = CoupledProblem(msh, tags, groups, clot(), conditions, thickness=6.5,
                        prefix=f"ranks{comm.size}_")
    records = Simulation(pb, TimeStepping(t_end=3.0, dt=1.0)).run()
    return np.array([[r.displacement, r.force] for r in records])


@pytest.mark.skipif(WORLD.size == 1, reason="compares a run on COMM_WORLD with COMM_SELF")
def test_same_curve_on_one_and_two_ranks():
    distributed = _strip_curve(WORLD)
    serial = _strip_curve(MPI.COMM_SELF)
    diff = np.max(np.abs(distributed[:, 1] - serial[:, 1])) / np.max(np.abs(serial[:, 1]))
    diff = WORLD.allreduce(diff, op=MPI.MAX)
    print(f"1 vs {WORLD.size} ranks: max relative force difference {diff:.2e}")
    assert np.array_equal(distributed[:, 0], serial[:, 0])
    assert diff < 1e-6


# --- 3D ------------------------------------------------------------------------------------------

@pytest.mark.ci_lane("chroot")
def test_3d_plane_strain_block_matches_2d(undrained_block):
    P11_2d = undrained_block[0]
    P11_3d, _, _ = _block("undrained", dim=3)
    diff = np.max(np.abs(P11_3d - P11_2d)) / np.max(np.abs(P11_2d))
    print(f"3D vs 2D plane strain: max relative difference {diff:.2e}")
    assert diff < 1e-6


def test_tag_boundary_names_facets_and_gives_corners_the_first_name():
    """A 4 x 4 unit square: 4 facets per side; the corner facets' owner is the first
    predicate; the facet counts summed over ranks are exact."""
    from clot_fenicsx import compat
    from clot_fenicsx.boundary import tag_boundary

    msh = compat.rectangle(WORLD, (0.0, 0.0), (1.0, 1.0), 4, 4)
    tags, groups = tag_boundary(msh, {
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "left": lambda x: np.isclose(x[0], 0.0),
        "top": lambda x: np.isclose(x[1], 1.0),
        "left_half_of_bottom": lambda x: np.isclose(x[1], 0.0) & (x[0] < 0.5),
    })
    assert groups == {"bottom": 1, "left": 2, "top": 3, "left_half_of_bottom": 4}
    owned = msh.topology.index_map(1).size_local
    local = tags.values[tags.indices < owned]
    counts = [WORLD.allreduce(int(np.sum(local == t)), op=MPI.SUM) for t in (1, 2, 3, 4)]
    # every facet has one tag: bottom keeps all 4 facets (a facet touching a corner is still
    # a bottom facet; the predicates select facets, not vertices), the later
    # left_half_of_bottom gets none
    assert counts == [4, 4, 4, 0]
    assert len(np.unique(tags.indices)) == len(tags.indices)


# --- a step that cannot be solved ---------------------------------------------------------------

def test_failure_message_names_step_load_and_where(mpi_tmp_path):
    """A run that cannot go on stops with SimulationError naming step, time, load, the solver's
    reason and where the last iterate failed (largest residual, min J, max d/d_cri), and keeps
    what was accepted: here Newton gets one iteration per solve, so the second step fails."""
    from clot_fenicsx.simulation import SimulationError

    msh, tags, groups = tagged_rectangle(WORLD, 1.0, 1.0, 2, 2)
    conditions = [Displacement("left", 0), Displacement("bottom", 1),
                  Displacement("right", 0, path=[(0.0, 0.0), (1.0, 1e-9), (2.0, 0.3)])]
    pb = CoupledProblem(msh, tags, groups, clot(), conditions, prefix="fail_",
                        petsc_options={"snes_max_it": 1}, stagger_forcing=None)
    sim = Simulation(pb, TimeStepping(t_end=2.0, dt=1.0, max_cutbacks=4),
                     OutputOptions(directory=str(mpi_tmp_path), every=0))
    with pytest.raises(SimulationError) as info:
        sim.run()
    msg = str(info.value)
    import re

    m = re.search(r"step 2 at t = ([0-9.e+-]+) s \(load-point displacement ([0-9.e+-]+)\)", msg)
    assert m, msg
    t_fail, u_fail = float(m.group(1)), float(m.group(2))
    assert 1.0 < t_fail <= 2.0 and u_fail == pytest.approx(0.3 * (t_fail - 1.0), rel=1e-5)
    assert "DIVERGED_MAX_IT" in msg and "largest residual: " in msg and " at (" in msg
    assert "min J = " in msg and "J/J_cp = " in msg and "max d/d_cri = " in msg
    assert "results up to t = 1 s (step 1) are kept" in msg
    assert len(sim.records) == 1
    if WORLD.rank == 0:
        rows = list(csv.DictReader(open(mpi_tmp_path / "history.csv")))
        assert len(rows) == 1 and float(rows[0]["t"]) == 1.0
