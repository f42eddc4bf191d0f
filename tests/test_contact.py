r"""Rigid frictionless pins (``clot_fenicsx.contact.RigidPin``), serially and under
``mpirun -n 2``.

Plate: [0, 10] x [0, 20] mm with a hole of R = 2 mm centred at (5, 14), bottom edge fixed,
pulled by a pin in the hole that moves in +y (NeoHookeanSolid mu = 1 MPa, lambda = 10 MPa,
permeability so large and faces drained that p ~ 0: a plain hyperelastic solid).

* (a) small pin travel delta = 0.01 mm (0.5 % of R): the pin force matches the reaction of
  the equivalent prescribed-displacement problem of a frictionless pin, u . n0 = delta n0_y
  on the upper half of the hole with the tangential displacement free (linear elasticity,
  Lagrange multiplier; written out below, independent of contact.py), to 0.2 %. It is not
  exact: the pin touches only ~10-170 degrees of the hole (the sides near the equator lift
  off), and the penalty lets it penetrate by ~1e-3 delta. The pin force equals the reaction
  of the fixed edge to round-off (global equilibrium with the same quadrature). The
  component-wise prescribed displacement u = (0, delta) on the upper half (a bonded, sticking
  pin) is ~40 % stiffer: that is not the frictionless contact of the paper.
* (b) a pin with clearance (R_pin < R_hole): exactly zero force and zero displacement until
  it has travelled the clearance; ``target`` stops it (the history follows min(v t, target)).
* (c) the penetration at the quadrature points decreases as 1/epsilon (epsilon * penetration
  = the contact pressure is constant) and the force converges.
* (d) frictionless: the single-edge cracked specimen (asymmetric: the crack is on one side)
  held by two pins only, no Dirichlet condition on u: the pins' y forces balance, and their
  x forces vanish, because each frictionless pin force passes through its pin's centre (a
  sticking pin could carry a moment and with it an x force pair).
* the full ClotModel on the same two-pin specimen at the paper's grip speed (10 mm/min).
* the smoothed penalty (the default): C1, the plain ramp outside |g| < delta; it lets the
  first step of a finer single-edge mesh converge where the plain penalty stagnates.
(a) and (c) test the plain penalty (``smoothing=0``), (a) also the default's offset from it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from petsc4py import PETSc

from clot_fenicsx import compat
from clot_fenicsx.boundary import BoundaryConditionError, Displacement, Drained
from clot_fenicsx.constitutive import ClotModel, NeoHookeanSolid
from clot_fenicsx.contact import (
    DEFAULT_PENALTY_FACTOR,
    RigidPin,
    penalty_pressure,
    reference_modulus,
)
from clot_fenicsx.parameters import preset
from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping
from meshes import single_edge_crack
from meshes.common import (
    BoundaryPath,
    MeshSizes,
    RefinementBox,
    add_physical_groups,
    build_specimen,
    size_field,
)

WORLD = MPI.COMM_WORLD

# plate with a hole (mm) and its material (MPa; k in mm^2/(MPa s))
W, H, R = 10.0, 20.0, 2.0
CENTRE = (5.0, 14.0)
MU, LMBDA = 1.0, 10.0
HOLE = ("hole_upper", "hole_lower")


def neo_hooke():
    return NeoHookeanSolid(mu=MU, lmbda=LMBDA, k=1e4)


@pytest.fixture(scope="module")
def plate():
    """The plate, h = 0.5 mm (28 facets on the hole); the hole is two groups: its upper half
    (y >= 14) and its lower half."""
    sizes = MeshSizes(h_min=0.5, h_max=0.5, h_hole=0.5)
    box = RefinementBox(0.0, W, 0.0, H)

    def draw(gmsh):
        geo = gmsh.model.geo
        outer = (BoundaryPath(geo, (0.0, 0.0)).line_to((W, 0.0), "bottom")
                 .line_to((W, H), "right").line_to((0.0, H), "top").line_to((0.0, 0.0), "left"))
        cx, cy = CENTRE
        hole = (BoundaryPath(geo, (cx + R, cy))
                .arc_to((cx, cy + R), CENTRE, "hole_upper")
                .arc_to((cx - R, cy), CENTRE, "hole_upper")
                .arc_to((cx, cy - R), CENTRE, "hole_lower")
                .arc_to((cx + R, cy), CENTRE, "hole_lower"))
        surface = geo.addPlaneSurface([outer.close(), hole.close()])
        geo.synchronize()
        boundary = outer.groups() | hole.groups()
        groups = add_physical_groups(gmsh, boundary, "plate", [surface])
        size_field(gmsh, sizes, box)
        return groups

    return build_specimen(WORLD, "plate_with_pin_hole", draw, None, sizes, box)


FIXED = [Displacement("bottom", 0), Displacement("bottom", 1),
         Drained("left"), Drained("right"), Drained("top")]


def pin_problem(plate, pin, prefix):
    return CoupledProblem(plate.mesh, plate.facet_tags, plate.boundary_groups, neo_hooke(),
                          FIXED, reaction=pin, extra_terms=[pin], prefix=prefix)


def run(pb, t_end, dt):
    return Simulation(pb, TimeStepping(t_end=t_end, dt=dt)).run()


def edge_reaction(pb, group, component):
    """Reaction of a Dirichlet group: the residual's action on its dofs (summed over ranks)."""
    dofs = pb._owned(pb._locate(pb.forms.ds.subdomain_data(), group, component))
    b = pb.solver.residual_vector()
    local = float(np.sum(b.array[dofs]))
    b.destroy()
    return WORLD.allreduce(local, op=MPI.SUM)


def bilateral_normal_reference(plate, delta):
    """Reaction (N/mm) of the linear-elastic plate whose upper hole half gets the normal
    displacement of a frictionless pin moved by (0, delta): u . n0 = delta n0_y there, the
    tangential displacement free, bottom fixed. n0 = (X - c)/|X - c|. The constraint is
    imposed by a Lagrange multiplier lambda (P1, zero off the upper half): find (u, lambda)
    with int sigma(u) : eps(v) - int lambda n0 . v ds = 0 and int q (u . n0 - delta n0_y) ds
    = 0; lambda is the normal pressure on the specimen and the force int lambda n0_y ds."""
    msh, ft = plate.mesh, plate.facet_tags
    cell = msh.ufl_cell()
    Wm = compat.function_space(msh, compat.mixed_element([compat.vector_element(cell, 2),
                                                          compat.scalar_element(cell, 1)]))
    (u, lam), (v, q) = ufl.TrialFunctions(Wm), ufl.TestFunctions(Wm)
    X = ufl.SpatialCoordinate(msh)
    n0 = (X - ufl.as_vector(CENTRE)) / ufl.sqrt(ufl.dot(X - ufl.as_vector(CENTRE),
                                                        X - ufl.as_vector(CENTRE)))

    def eps(w):
        return ufl.sym(ufl.grad(w))

    def sigma(w):
        return 2.0 * MU * eps(w) + LMBDA * ufl.tr(eps(w)) * ufl.Identity(2)

    meta = {"quadrature_degree": 2}
    dx = ufl.Measure("dx", domain=msh, metadata=meta)
    ds = ufl.Measure("ds", domain=msh, subdomain_data=ft, metadata=meta)(plate.tag("hole_upper"))
    a = (ufl.inner(sigma(u), eps(v)) * dx - lam * ufl.dot(n0, v) * ds
         - q * ufl.dot(u, n0) * ds)
    L = -q * delta * n0[1] * ds
    fdim = msh.topology.dim - 1
    Vu, _ = Wm.sub(0).collapse()
    bottom = plate.facets("bottom")
    bc_u = fem.dirichletbc(fem.Function(Vu),
                           fem.locate_dofs_topological((Wm.sub(0), Vu), fdim, bottom), Wm.sub(0))
    Q, q_to_w = Wm.sub(1).collapse()
    on = fem.locate_dofs_topological((Wm.sub(1), Q), fdim, plate.facets("hole_upper"))[1]
    n_local = Q.dofmap.index_map.size_local + Q.dofmap.index_map.num_ghosts
    off = np.setdiff1d(np.arange(n_local, dtype=np.int32), on)
    bc_q = fem.dirichletbc(fem.Function(Q), [np.asarray(q_to_w, dtype=np.int32)[off], off],
                           Wm.sub(1))
    bcs = [bc_u, bc_q]
    a_form, L_form = compat.form(a, name="bilateral_a"), compat.form(L, name="bilateral_L")
    A = fem_petsc.assemble_matrix(a_form, bcs=bcs)
    A.assemble()
    b = fem_petsc.assemble_vector(L_form)
    compat.apply_lifting(b, [a_form], [bcs])
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    compat.set_bc(b, bcs)
    ksp = PETSc.KSP().create(msh.comm)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    w = fem.Function(Wm)
    ksp.solve(b, compat.petsc_vector(w))
    w.x.scatter_forward()
    force = fem.assemble_scalar(compat.form(ufl.split(w)[1] * n0[1] * ds, name="bilateral_F"))
    for obj in (ksp, A, b):
        obj.destroy()
    return msh.comm.allreduce(force, op=MPI.SUM)


# --- (a) pin force vs the prescribed-displacement equivalents -----------------------------------

DELTA = 0.01  # mm, pin travel of the small-deformation comparison


@pytest.fixture(scope="module")
def small_pull(plate):
    pin = RigidPin(HOLE, CENTRE, R, velocity=(0.0, DELTA), smoothing=0.0)  # plain penalty
    pb = pin_problem(plate, pin, "pin_a_")
    records = run(pb, 1.0, 1.0)
    return pin, pb, records


def test_pin_force_matches_frictionless_prescribed_displacement(plate, small_pull):
    pin, pb, records = small_pull
    F_pin = pin.force(pb)
    F_ref = bilateral_normal_reference(plate, DELTA)
    ratio = F_pin / F_ref
    L_c = pin.contact_length(pb)
    print(f"pin force {F_pin:.6g} N/mm vs u.n prescribed on the half circle {F_ref:.6g}: "
          f"ratio {ratio:.4f}; contact length {L_c:.3f} mm of pi R = {math.pi * R:.3f}; "
          f"penetration {pin.penetration(pb):.2e} mm ({records[-1].snes_iterations} Newton "
          "iterations)")
    assert records[-1].force == pytest.approx(F_pin, rel=1e-14)  # reaction= uses the pin
    assert records[-1].displacement == pytest.approx(DELTA, rel=1e-14)
    # a little softer: contact on less than the half circle, penalty penetration
    assert 0.98 < ratio < 1.0
    assert 0.8 * math.pi * R < L_c < math.pi * R
    # global equilibrium: pin force = reaction of the fixed edge (same quadrature, exact)
    assert F_pin + edge_reaction(pb, "bottom", 1) == pytest.approx(0.0, abs=1e-10 * F_pin)
    fx, fy = pin.force_vector(pb)
    assert fy == F_pin and abs(fx) < 1e-3 * fy  # the plate is symmetric about x = 5
    # the default smoothed penalty: a little stiffer (it pushes from g < delta on, also where
    # the sides of the hole lift off); measured (dolfinx 0.5): 1.0028 x the plain penalty's
    # force, 1.0012 x the frictionless reference (the plain one 0.9984)
    smooth = RigidPin(HOLE, CENTRE, R, velocity=(0.0, DELTA))
    pb_s = pin_problem(plate, smooth, "pin_a_smooth_")
    run(pb_s, 1.0, 1.0)
    print(f"with smoothing {smooth.smoothing}: force / plain penalty's = "
          f"{smooth.force(pb_s) / F_pin:.6f}")
    assert 1.0 < smooth.force(pb_s) / F_pin < 1.003


def test_bonded_half_circle_is_not_the_frictionless_pin(plate, small_pull):
    """u = (0, delta) on the upper half circle is a sticking pin: stiffer by ~40 %."""
    pin, pb, _ = small_pull
    bonded = [Displacement("hole_upper", 0), Displacement("hole_upper", 1, rate=DELTA)]
    pb_b = CoupledProblem(plate.mesh, plate.facet_tags, plate.boundary_groups, neo_hooke(),
                          FIXED + bonded, reaction=("hole_upper", 1), prefix="pin_bonded_")
    run(pb_b, 1.0, 1.0)
    ratio = pin.force(pb) / pb_b.reaction_force()
    print(f"pin force / bonded half-circle reaction = {ratio:.4f}")
    assert ratio < 0.8


# --- (b) clearance and target --------------------------------------------------------------------

def test_no_force_before_contact_and_target_stop(plate):
    clearance, speed, target = 0.1, 0.05, 0.15  # mm, mm/s, mm
    pin = RigidPin(HOLE, CENTRE, R - clearance, velocity=(0.0, speed), target=target)
    assert pin.stop_time == pytest.approx(3.0)
    pb = pin_problem(plate, pin, "pin_b_")
    sim = Simulation(pb, TimeStepping(t_end=4.0, dt=0.5))
    u_max = []
    for t in np.arange(0.5, 4.01, 0.5):  # the loop of Simulation.run, step by step
        its, passes = sim.try_step(t, 0.5)
        u_max.append(WORLD.allreduce(float(np.max(np.abs(pb.w.x.array), initial=0.0)),
                                     op=MPI.MAX))
        sim.accept(len(sim.records) + 1, t, 0.5, its, passes, 0.0)
    h = sim.history()
    assert h["displacement"] == pytest.approx(np.minimum(speed * h["t"], target), rel=1e-14)
    free = speed * h["t"] <= clearance + 1e-12
    delta = pin.smoothing * reference_modulus(neo_hooke()) / pin.penalty_value(pb)
    print("t, travel, force:", [(t, round(d, 3), f) for t, d, f in
                                zip(h["t"], h["displacement"], h["force"])],
          f"smoothing width delta {delta:.2e} mm")
    # (the smoothed penalty pushes from g < delta on; at t = 2 s the gap is 0 only at the top
    # of the hole, and the force there is still exactly 0: no quadrature point has g < delta)
    assert free.sum() == 4 and np.all(h["force"][free] == 0.0)
    assert np.all(np.asarray(u_max)[free] == 0.0)
    touching = ~free
    assert np.all(h["force"][touching] > 0.0)
    assert h["force"][touching][1] > 2.0 * h["force"][touching][0]  # t = 2.5, 3 s
    # stopped at the target from t = 3 s on: the elastic plate stays where it is (to the
    # Newton tolerance of the step that got there)
    stopped = h["t"] >= 3.0 - 1e-12
    assert h["force"][stopped] == pytest.approx(h["force"][stopped][0], rel=1e-5)


# --- (c) penetration ~ 1/epsilon -----------------------------------------------------------------

def test_penetration_decreases_as_one_over_penalty(plate, small_pull):
    results = []
    for kappa in (10.0, DEFAULT_PENALTY_FACTOR, 1000.0):
        if kappa == DEFAULT_PENALTY_FACTOR:
            pin, pb, _ = small_pull
        else:
            pin = RigidPin(HOLE, CENTRE, R, velocity=(0.0, DELTA), penalty_factor=kappa,
                           smoothing=0.0)  # the plain penalty, as small_pull's
            pb = pin_problem(plate, pin, f"pin_c{int(kappa)}_")
            run(pb, 1.0, 1.0)
        results.append((pin.penalty_value(pb), pin.penetration(pb), pin.force(pb),
                        pin.penetration(pb, at="nodes")))
    eps, pen, force, pen_nodes = (np.array(c) for c in zip(*results))
    print(f"kappa 10/100/1000, travel {DELTA} mm: epsilon", eps, "penetration (quadrature "
          "points)", pen, "eps*pen", eps * pen, "force", force, "penetration (nodes)", pen_nodes)
    assert eps[1] / eps[0] == pytest.approx(10.0) and eps[2] / eps[1] == pytest.approx(10.0)
    # the default: epsilon = kappa E_ref / h with h the mean facet length of the hole
    E_ref = reference_modulus(neo_hooke())
    assert E_ref == pytest.approx(MU * (3 * LMBDA + 2 * MU) / (LMBDA + MU))
    h_mean = DEFAULT_PENALTY_FACTOR * E_ref / eps[1]
    assert 0.35 < h_mean < 0.5  # the mesh size on the hole, 0.5 mm (chords a bit shorter)
    # epsilon * penetration is the peak contact pressure: ~ constant, so penetration ~ 1/eps
    assert np.all(np.diff(pen) < 0)
    assert np.ptp(eps * pen) < 0.15 * np.mean(eps * pen)
    assert pen[1] < 1e-3 * DELTA  # the default kappa = 100
    assert abs(force[1] - force[2]) < 1e-3 * force[2]  # the force has converged
    assert np.all(force[:-1] < force[1:])  # a stiffer penalty, a stiffer pin
    assert np.all(pen_nodes >= pen)  # the P2 trace bulges between quadrature points


# --- (d) two pins hold the specimen; frictionless -----------------------------------------------

@pytest.fixture(scope="module")
def cracked_specimen():
    return single_edge_crack.build(WORLD, **single_edge_crack.RESOLUTIONS["quick"].as_kwargs())


def two_pins(spec, speed):
    d = spec.dimensions
    load = RigidPin("load_hole", d.load_hole_centre, d.pin_radius, velocity=(0.0, speed))
    fixture = RigidPin("fixture_hole", d.fixture_hole_centre, d.pin_radius)
    return load, fixture


def check_two_pin_equilibrium(load, fixture, pb):
    (fx_l, fy_l), (fx_f, fy_f) = load.force_vector(pb), fixture.force_vector(pb)
    print(f"load pin ({fx_l:.3e}, {fy_l:.6g}), fixture pin ({fx_f:.3e}, {fy_f:.6g}) N/mm")
    assert fy_l > 0.0
    # the solve stops at ||R|| <= 1e-8 x the reaction per unit thickness (reference_tol);
    # the net force is a sum of residual entries, which may exceed that norm a few times
    assert fy_l + fy_f == pytest.approx(0.0, abs=5e-8 * fy_l)
    # each frictionless pin's x force vanishes (by symmetry) at the exact solution; the
    # solver's tolerance leaves up to ~5e-7 of it in the soft asymmetric mode (a pin with
    # friction would carry O(0.1))
    assert abs(fx_l) < 2e-6 * fy_l and abs(fx_f) < 2e-6 * fy_l


def test_specimen_held_by_two_frictionless_pins(cracked_specimen):
    spec = cracked_specimen
    load, fixture = two_pins(spec, speed=0.1)
    model = NeoHookeanSolid(mu=0.01, lmbda=0.1, k=1e-2)  # MPa, mm^2/(MPa s)
    pb = CoupledProblem(spec.mesh, spec.facet_tags, spec.boundary_groups, model, [],
                        reaction=load, extra_terms=[load, fixture], thickness=spec.thickness,
                        prefix="pin_d_")
    records = run(pb, 1.0, 0.25)
    print("Newton iterations per step:", [r.snes_iterations for r in records])
    check_two_pin_equilibrium(load, fixture, pb)
    assert records[-1].displacement == pytest.approx(0.1)
    assert records[-1].force == pytest.approx(spec.thickness * load.force(pb), rel=1e-14)
    pen = max(load.penetration(pb), fixture.penetration(pb))
    print(f"epsilon {load.penalty_value(pb):.4g} MPa/mm, penetration {pen:.3e} mm")
    assert pen < 1e-3 * 0.1


@pytest.mark.ci_lane("host")
def test_clot_model_with_rigid_pins(cracked_specimen):
    """The full model: grips at 10 mm/min = 1/6 mm/s (paper Sec. 4.2), 0.5 mm in 3 steps."""
    spec = cracked_specimen
    load, fixture = two_pins(spec, speed=1.0 / 6.0)
    model = ClotModel(preset("middle"))
    pb = CoupledProblem(spec.mesh, spec.facet_tags, spec.boundary_groups, model, [],
                        reaction=load, extra_terms=[load, fixture], thickness=spec.thickness,
                        prefix="pin_clot_")
    records = run(pb, 3.0, 1.0)
    forces = np.array([r.force for r in records])
    print("ClotModel, two pins: force (N)", forces, "Newton iterations",
          [r.snes_iterations for r in records])
    assert np.all(np.diff(forces) > 0) and forces[0] > 0
    check_two_pin_equilibrium(load, fixture, pb)
    pen = max(load.penetration(pb), fixture.penetration(pb))
    print(f"epsilon {load.penalty_value(pb):.4g} MPa/mm, penetration {pen:.3e} mm "
          f"(nodes {load.penetration(pb, at='nodes'):.3e} mm)")
    assert pen < 1e-3 * 0.5


# --- input checks --------------------------------------------------------------------------------

@pytest.mark.skip_in_parallel
def test_rigid_pin_input_checks(plate):
    with pytest.raises(ValueError, match="radius"):
        RigidPin("hole_upper", CENTRE, -1.0)
    with pytest.raises(ValueError, match="centre"):
        RigidPin("hole_upper", (0.0,), 1.0)
    with pytest.raises(ValueError, match="target"):
        RigidPin("hole_upper", CENTRE, 1.0, target=-1.0)
    with pytest.raises(ValueError, match="interference"):
        RigidPin("hole_upper", CENTRE, 2.0, hole_radius=1.5)
    pin = RigidPin(HOLE, CENTRE, R, velocity=(0.0, 0.5), target=1.0)
    assert pin.travel(10.0) == (0.0, 1.0) and pin.displacement(1.0) == 0.5
    assert RigidPin(["hole_upper"], CENTRE, R).group == "hole_upper"

    def problem(p):
        return pin_problem(plate, p, "pin_bad_")

    with pytest.raises(BoundaryConditionError, match="hole_uper"):
        problem(RigidPin("hole_uper", CENTRE, R))
    with pytest.raises(ValueError, match="not on a circle"):
        problem(RigidPin(HOLE, (5.0, 14.1), R))
    with pytest.raises(ValueError, match="interference"):
        problem(RigidPin(HOLE, CENTRE, 1.01 * R))


# --- smoothing of the penalty --------------------------------------------------------------------

def _pressure_of_gap(a, b, n, epsilon, delta):
    """{g: (p, dp/dg)} of penalty_pressure at the n + 1 gaps linspace(a, b) (the vertices of
    a 1D mesh whose x is the gap)."""
    from dolfinx import mesh as dmesh

    msh = dmesh.create_interval(MPI.COMM_SELF, n, [a, b])
    g = ufl.SpatialCoordinate(msh)[0]
    p = penalty_pressure(g, epsilon, fem.Constant(msh, delta))
    expr = compat.expression(ufl.as_vector([g, p, ufl.grad(p)[0]]), np.array([[0.0], [1.0]]))
    values = compat.evaluate_expression_on_cells(expr, mesh=msh).reshape(-1, 3)
    return {round(v[0] / delta, 6): (v[1], v[2]) for v in values}


@pytest.mark.skip_in_parallel
def test_smoothed_penalty_is_c1_and_exact_outside_its_width():
    """penalty_pressure: the ramp epsilon <-g> outside |g| < delta, inside a parabola that
    meets it with the same slope at both ends (C1), epsilon delta / 4 at g = 0."""
    eps, delta = 3.0, 1e-3
    at = _pressure_of_gap(-5e-3, 4e-3, 18, eps, delta)  # gaps in steps of delta / 2
    keys = sorted(at)
    p = np.array([at[k][0] for k in keys])
    g = np.array(keys) * delta
    assert at[-5.0] == pytest.approx((eps * 5e-3, -eps))  # the plain ramp
    assert at[-1.0] == pytest.approx((eps * delta, -eps))  # C1 where the parabola starts
    assert at[0.0] == pytest.approx((eps * delta / 4, -eps / 2))
    assert at[1.0][0] == pytest.approx(0.0, abs=1e-12) and at[1.0][1] == pytest.approx(
        0.0, abs=1e-9)
    assert at[4.0] == (0.0, 0.0)
    assert np.all(np.diff(p) <= 0)  # more penetration, more pressure
    assert np.all(p >= eps * np.maximum(-g, 0) - 1e-15)  # never below the plain penalty


@pytest.mark.ci_lane("chroot")
@pytest.mark.skip_in_parallel
def test_fitted_pins_take_the_first_step_on_a_finer_hole_mesh():
    """The single-edge specimen with h_min = 0.085 mm (53k DOFs), the full model, both pins
    fitted, the first 0.25 mm of grip travel at 10 mm/min in one step. With the plain penalty
    (smoothing = 0) Newton stagnates on the contact status of the points at the fixture
    hole's equator, where the gap is flat in the pull: every solve of step 1 fails, down to
    dt = 0.023 s after six cut-backs (|R| 1.5e-5 after 8 iterations; measured with dolfinx
    0.5). With the default smoothing it converges at dt = 1.5 s without a cut-back (24 Newton
    iterations over the staggered passes), F = 0.005447 N."""
    spec = single_edge_crack.build(WORLD, h_min=0.085, h_max=1.0)
    load, fixture = two_pins(spec, speed=1.0 / 6.0)
    pb = CoupledProblem(spec.mesh, spec.facet_tags, spec.boundary_groups,
                        ClotModel(preset("high")), [], reaction=load, extra_terms=[load, fixture],
                        thickness=spec.thickness, prefix="pin_fine_",
                        petsc_options={"snes_max_it": 8})
    records = run(pb, 1.5, 1.5)
    print("force", records[-1].force, "Newton iterations", records[-1].snes_iterations,
          "rejected attempts", records[-1].rejected_attempts)
    # (a Simulation that fails raises; cut-backs, up to the default six, change the viscous
    # path: the force is then within ~1 % of the one-step value)
    assert len(records) == 1 and records[0].t == 1.5
    assert records[0].force == pytest.approx(0.005447, rel=0.02)
    check_two_pin_equilibrium(load, fixture, pb)
