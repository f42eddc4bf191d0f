# %% [markdown]
# # Single-edge cracked clot at six loading rates (Fig. 19; fields of Figs. 20-22)
#
# **Model.** The full clot model, table parameters, middle fibrin content (n^fib = 0.35).
# Plane strain, thickness 6.5 mm; mm, MPa, s, N.
#
# **Geometry and boundary conditions.** As ``demos/sent_fibrin.py``: single-edge cracked
# specimen held by two rigid frictionless pins; the load pin moves in y at 1/3, 1/6, 1/20,
# 1/40, 1/80 and 1/200 mm/s; all faces impermeable.
#
# **Paper figure.** Fig. 19: force-displacement curves and the maximum force and critical
# displacement u_c (displacement at the maximum force) against the rate -- two stages, u_c
# rising as the rate falls to ~1/40 mm/s, then falling. Figs. 20-22: pore pressure, fluid
# fraction, fluid velocity per rate. ``--quick``: coarse mesh, c_d0/beta_d = 0.64 mm^2, three
# rates (1/3, 1/40, 1/200 mm/s). ``--rates 1/3,1/40`` runs a subset.
#
#     .venv/bin/python demos/sent_rates.py --quick
#     mpirun -n 2 .venv/bin/python demos/sent_rates.py --quick

# %%
import argparse
import logging

from mpi4py import MPI

from clot_fenicsx.studies import sent

parser = argparse.ArgumentParser(description="loading-rate study (Fig. 19)")
parser.add_argument("--quick", action="store_true", help="coarse CI-sized variant")
parser.add_argument("--out", default="results/sent-rates")
parser.add_argument("--rates", default=None, help="a subset, e.g. 1/3,1/40,1/200 (mm/s)")
args = parser.parse_args()
logging.basicConfig(level=logging.WARNING)
logging.getLogger("clot_fenicsx.studies").setLevel(
    logging.INFO if MPI.COMM_WORLD.rank == 0 else logging.ERROR)

# %% [markdown]
# ## Run the six rates

# %%
summary = sent.run_rates(quick=args.quick, out=args.out, rates=args.rates)
res = summary["results"]

# %% [markdown]
# ## Results: maximum force and critical displacement against the rate

# %%
if MPI.COMM_WORLD.rank == 0:
    for r, f, u in zip(res["rates_mm_per_s"], res["peak_force_N"],
                       res["critical_displacement_mm"]):
        print(f"rate {r:.4g} mm/s: F_max = {f:.4g} N at u_c = {u:.3g} mm")
    for c in summary["claims"]:
        print(f"[{c['holds']}] {c['figure']}: {c['paper']} -- {c['measured']}")

# %% [markdown]
# ## Checks
#
# The run completed for every rate and gives a force maximum for each; the two-stage trend
# of the paper is reported (not asserted: see report.md for whether it is reproduced).

# %%
assert len(res["peak_force_N"]) == len(res["rates_mm_per_s"])
assert all(f > 0 for f in res["peak_force_N"])
