"""Research script, not part of the package: a demo run with the softening control's viscous
damage time tau_d scaled by TAU_SCALE (docs/full-runs.md, plate-hole, "The plate study with
tau_d / 8"). The rest of the command line is that of ``clot-fenicsx``:

    TAU_SCALE=0.125 mpirun -n 2 .venv/bin/python scripts/experiments/softening_tau.py \
        demo plate-hole --out out/plate-tau8

TAU_SCALE multiplies the package's tau_d (``parameters.SOFTENING_CONTROL``): 0.0125 s at
0.5 mm/s since 2026-12-25. The runs of docs/full-runs.md made with TAU_SCALE=0.125 before that
date scaled the earlier 0.1 s, and equal today's default (TAU_SCALE=1). Each case's
summary.json records the tau_d it ran with (its "parameters"), and the report prints the
scaled reference value.
"""

import os
import sys

from clot_fenicsx import cli, parameters

parameters.SOFTENING_CONTROL["tau_d"] *= float(os.environ.get("TAU_SCALE", "1"))

if __name__ == "__main__":
    sys.exit(cli.main(sys.argv[1:]))
