"""Research script, not part of the package: a demo run with the softening control's viscous
damage time tau_d scaled by TAU_SCALE (docs/full-runs.md, plate-hole, "The plate study with
tau_d / 8"). The rest of the command line is that of ``clot-fenicsx``:

    TAU_SCALE=0.125 mpirun -n 2 .venv/bin/python scripts/experiments/softening_tau.py \
        demo plate-hole --out out/plate-tau8

Each case's summary.json records the tau_d it ran with (its "parameters"); the report's
general remark on the softening control prints the scaled values but still states the
reference rule (0.1 s at 0.5 mm/s).
"""

import os
import sys

from clot_fenicsx import cli, parameters

parameters.SOFTENING_CONTROL["tau_d"] *= float(os.environ.get("TAU_SCALE", "1"))

if __name__ == "__main__":
    sys.exit(cli.main(sys.argv[1:]))
