"""Research script, not part of the package: how far the softening control's regularisations
move the plate-hole results at the paper's resolution (docs/full-runs.md, plate-hole, "τ_d is not
small at this resolution").

Runs one mesh-ladder case of ``clot-fenicsx demo plate-hole`` (paper resolution; MESH =
coarse / moderate / fine, default moderate; QUICK=1: the quick demo's ladder, MESH = h0.3 /
h0.2 / h0.15, default h0.15) to separation with parameter overrides, e.g.

    PARAMS=tau_d=0.0208 OUT=out/plate-taud .venv/bin/python scripts/experiments/plate_halving.py

and prints its peak (discrete and refined by the parabola through the maximum and its two
neighbours), the separation displacement and the wall time; writes OUT/summary.json.
"""

import dataclasses
import json
import os
from pathlib import Path

from mpi4py import MPI

from clot_fenicsx import driver
from clot_fenicsx.postprocess import refined_peak
from clot_fenicsx.studies import plate_hole

env = os.environ.get


def main():
    quick = env("QUICK") == "1"
    case = plate_hole.ladder_case(env("MESH", "h0.15" if quick else "moderate"), quick=quick)
    over = {}
    for kv in filter(None, env("PARAMS", "").split(",")):
        k, v = kv.split("=", 1)
        over[k] = float(v)
    case = dataclasses.replace(case, params=case.params.replace(**over))
    out = Path(env("OUT", "out/plate-halving"))
    r = driver.run_case(case, out, MPI.COMM_WORLD)
    if MPI.COMM_WORLD.rank == 0:
        u_c, f_max = refined_peak(r.curve["u"], r.curve["F"])
        s = r.summary()
        s.update(refined_peak_N=f_max, refined_u_c_mm=u_c)
        (out / "summary.json").write_text(json.dumps(s, indent=1, default=str))
        print(f"{case.name} {over}: status {r.status}; peak {s.get('peak_force_N'):.6f} N at "
              f"{s.get('critical_displacement_mm'):.4f} mm (refined {f_max:.6f} at {u_c:.4f}); "
              f"end u {s['last_displacement_mm']:.4f} mm, F/F_max {s['force_end_over_max']:.3f}; "
              f"tau_d {r.params.get('tau_d')}, f_res {r.params.get('f_res')}; "
              f"wall {r.wall_time:.0f} s", flush=True)


if __name__ == "__main__":
    main()
