"""Research script, not part of the package: a demo run with the softening control's viscous
damage time tau_d scaled by TAU_SCALE (docs/full-runs.md, "How small are the softening
controls at this resolution"). The rest of the command line is that of ``clot-fenicsx``:

    TAU_SCALE=0.125 mpirun -n 2 .venv/bin/python scripts/experiments/softening_tau.py \
        demo plate-hole --out out/plate-tau8

Each case's summary.json records the tau_d it ran with (its "parameters"); the report's
general remark on the softening control still quotes the package's reference tau_d.
"""

import os
import sys

from clot_fenicsx import cli, parameters

parameters.SOFTENING_CONTROL["tau_d"] *= float(os.environ.get("TAU_SCALE", "1"))

if __name__ == "__main__":
    sys.exit(cli.main(sys.argv[1:]))
