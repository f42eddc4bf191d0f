# %% [markdown]
# # Notched plane-strain strip in tension
#
# A short tour of the Python API of clot-fenicsx: build a problem from a dolfinx mesh with
# named facet tags, a parameter set and boundary conditions; run it; read the
# force-displacement history and the final fields.
#
# **Model.** The full clot model of the paper (Sections 2-3): finite-strain
# poro-visco-hyperelastic mixture, fibrin 8-chain network with monomer unfolding and viscous
# flow, blood cells, fluid flow by Darcy's law with the extended-Davies permeability, and
# gradient-enhanced damage (unknowns u (P2), p (P1), Ybar (P1)); preset ``middle``
# (n^fib = 0.35), plane strain, thickness 6.5 mm. Units mm, MPa, s, N.
#
# **Geometry.** A strip 10 mm wide and 20 mm high with an edge notch of 2 mm at mid-height,
# modelled by its upper half [0, 10] x [0, 10] (symmetry about y = 0); the notch is the free
# part 0 <= x < 2 of the symmetry line (a sharp, zero-width crack).
#
# **Boundary conditions.**
# * ligament (y = 0, x >= 2): symmetry, u_y = 0, impermeable (zero flux by symmetry);
# * notch faces (y = 0, x < 2), left and right edges: traction free, drained (p = 0: the
#   strip is immersed);
# * top (y = 10): clamped grip, u_x = 0, u_y = 0.5 mm/s * t up to 2 mm (20 % nominal strain of
#   the half height), impermeable.
#
# This example stops before the force peak: the damage grows at the notch tip but does not
# yet localise into a crack.
#
# Run it serially or in parallel (rank 0 writes the CSV and prints):
#
#     .venv/bin/python demos/notched_strip.py
#     mpirun -n 2 .venv/bin/python demos/notched_strip.py
#
# Output in ``out/notched_strip/``: ``history.csv`` (step, t, dt, displacement, force,
# snes_iterations, stagger_passes, wall_time) and ``fields.xdmf`` (u, p, Ybar, fluid
# fraction, void ratio, Darcy velocity, J, Cauchy stress, damage, lambda_fm; open in ParaView).

# %%
from __future__ import annotations

import argparse
import time

import numpy as np
from mpi4py import MPI

from clot_fenicsx import compat
from clot_fenicsx.boundary import Displacement, Drained, Impermeable, tag_boundary
from clot_fenicsx.constitutive import ClotModel
from clot_fenicsx.parameters import preset
from clot_fenicsx.simulation import CoupledProblem, OutputOptions, Simulation, TimeStepping

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0] if __doc__ else None)
parser.add_argument("--cells", type=int, default=20, help="cells per side of the half strip")
parser.add_argument("--displacement", type=float, default=2.0, help="final grip displacement, mm")
parser.add_argument("--out", default="out/notched_strip", help="output directory")
args = parser.parse_args()

comm = MPI.COMM_WORLD


def say(*lines):
    """Print on rank 0 only."""
    if comm.rank == 0:
        print(*lines, sep="\n", flush=True)

# %% [markdown]
# ## Mesh and named boundary groups
#
# Any dolfinx mesh works (e.g. from gmsh through ``compat.model_to_mesh``, or the specimen
# builders of ``meshes/``). Boundary conditions refer to facet groups by name: a ``groups``
# dict maps each name to its tag in ``facet_tags``.

# %%
W, H, NOTCH = 10.0, 10.0, 2.0  # mm
msh = compat.rectangle(comm, (0.0, 0.0), (W, H), args.cells, args.cells)
# name -> which boundary facets: a facet is selected when both its vertices (coordinates x)
# satisfy the predicate; a facet selected twice (at a corner, at the notch tip) keeps the first
facet_tags, groups = tag_boundary(msh, {
    "ligament": lambda x: np.isclose(x[1], 0.0) & (x[0] >= NOTCH - 1e-9),
    "notch": lambda x: np.isclose(x[1], 0.0) & (x[0] <= NOTCH + 1e-9),
    "top": lambda x: np.isclose(x[1], H),
    "left": lambda x: np.isclose(x[0], 0.0),
    "right": lambda x: np.isclose(x[0], W),
})

# %% [markdown]
# ## Model, boundary conditions, problem
#
# ``ClotModel(params)`` composes the energy terms from a validated parameter set
# (``clot_fenicsx.parameters``; ``preset(...).replace(...)`` to vary it). The conditions name
# groups; faces without a ``Drained`` condition are impermeable. The reaction force is that
# of the first moving ``Displacement`` (here the grip), times ``thickness``.

# %%
params = preset("middle")
model = ClotModel(params)
conditions = [
    Displacement("ligament", 1),  # symmetry plane
    Displacement("top", 0),  # clamped grip ...
    Displacement("top", 1, rate=0.5, target=args.displacement),  # ... pulled at 0.5 mm/s
    Drained("notch"), Drained("left"), Drained("right"),
    Impermeable("top"), Impermeable("ligament"),
]
t_setup = time.perf_counter()
problem = CoupledProblem(msh, facet_tags, groups, model, conditions, thickness=6.5)
t_setup = time.perf_counter() - t_setup

# %% [markdown]
# ## Run
#
# Backward-Euler steps of dt = 0.5 s (allowed to grow to 1 s after easy steps; halved on a
# failed solve). Each step repeats SNES solve of (u, p, Ybar) + local return map (viscous flow,
# monomer stretch, damage) until the internal variables settle (staggered passes).

# %%
t_end = args.displacement / 0.5
stepping = TimeStepping(t_end=t_end, dt=0.5, dt_max=1.0)
sim = Simulation(problem, stepping, OutputOptions(directory=args.out, every=2))
t_run = time.perf_counter()
records = sim.run()
t_run = time.perf_counter() - t_run

# %% [markdown]
# ## Results
#
# ``sim.history()`` gives the columns of the CSV as numpy arrays; ``sim.final_fields`` the
# last written output functions by name (DG0 cell averages of derived quantities).

# %%
hist = sim.history()
damage = sim.final_fields["damage"]
V = damage.function_space
n_owned = V.dofmap.index_map.size_local
centres = V.tabulate_dof_coordinates()[:n_owned]
local = (damage.x.array[:n_owned].max(initial=-1.0), comm.rank)
d_max, owner = comm.allreduce(local, op=MPI.MAXLOC)
where_max = comm.bcast(centres[np.argmax(damage.x.array[:n_owned])] if comm.rank == owner
                       else None, root=owner)
num_dofs = problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs

say(f"{comm.size} rank(s), {num_dofs} dofs; set-up {t_setup:.2f} s, run {t_run:.2f} s "
    f"({len(records)} steps)",
    f"{'step':>5} {'t (s)':>7} {'u (mm)':>8} {'force (N)':>10} {'SNES':>5} {'passes':>7} "
    f"{'wall (s)':>8}",
    *(f"{r.step:5d} {r.t:7.3f} {r.displacement:8.4f} {r.force:10.5f} {r.snes_iterations:5d} "
      f"{r.stagger_passes:7d} {r.wall_time:8.3f}" for r in records),
    f"max damage (cell average) {d_max:.4f} at ({where_max[0]:.2f}, {where_max[1]:.2f}) mm")

# %% [markdown]
# ## Checks
#
# The force rises monotonically (before the peak), and damage is largest at the notch tip.

# %%
assert np.all(np.diff(hist["force"]) > 0), hist["force"]
assert np.isclose(hist["displacement"][-1], args.displacement)
assert 0.0 < d_max < params.d_cri
assert np.hypot(where_max[0] - NOTCH, where_max[1]) < 3 * W / args.cells, where_max
