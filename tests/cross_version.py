"""Cross-version record: a small fixed set of results, written by each dolfinx version that runs
the suite, and the comparison of two such files.

Used by ``tests/test_cross_version.py`` (which writes this run's file and compares it with any
file of another dolfinx version found beside it) and by CI after both lanes have run::

    .venv/bin/python tests/cross_version.py compare A.json B.json

The record holds

* ``material_point``: the undrained plane-strain uniaxial curve of the ``middle`` preset at one
  material point (``run_uniaxial``, stretch rate 1/400 1/s to lambda = 2, 100 steps);
* ``terzaghi``: the errors of the Terzaghi column against the series solution (the numbers of
  ``tests/test_terzaghi.py``) and its reaction-force history;
* ``notched_strip``: the force history of a quick coupled run of the 5 x 5 mm notched half strip
  (10 x 10 cells, ``SOFTENING_CONTROL``), the first six steps of ``test_softening``'s run.

Agreement of a quantity is normwise: max_k |a_k - b_k| / max(max_k |b_k|, floor) (so a curve
passing through zero is compared at the scale of the curve). Required: 1e-8 for the material
point, 1e-6 for the coupled histories (``TOLERANCES``). The floor is 0 except for the Terzaghi
pressure errors (``FLOORS``): they are fractions of the load p0, and the first step's is
round-off (~4e-13 p0 on both versions), so they are compared on the scale of p0 (floor 1): a
difference of 1e-6 means 1e-6 p0 in the pressure.
"""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np

#: required normwise relative agreement of each group of the record
TOLERANCES = {"material_point": 1e-8, "terzaghi": 1e-6, "notched_strip": 1e-6}

#: (group, quantity) -> the scale below which differences are not made relative (see above)
FLOORS = {("terzaghi", "p_error"): 1.0, ("terzaghi", "first_step_error"): 1.0}

#: environment variable naming the directory of the records (default <repo>/.cross-version)
DIR_ENV = "CLOT_FENICSX_XVERSION_DIR"
ROOT = Path(__file__).resolve().parents[1]


def record_dir() -> Path:
    return Path(os.environ.get(DIR_ENV) or ROOT / ".cross-version")


def versions() -> dict:
    """Versions of the stack that produced a record."""
    import basix
    import dolfinx
    import ffcx
    import petsc4py
    import ufl

    release = ""
    try:
        for line in Path("/etc/os-release").read_text().splitlines():
            if line.startswith("PRETTY_NAME="):
                release = line.split("=", 1)[1].strip('"')
    except OSError:
        pass
    return {"dolfinx": dolfinx.__version__, "basix": basix.__version__,
            "ffcx": ffcx.__version__, "ufl": ufl.__version__, "numpy": np.__version__,
            "petsc4py": petsc4py.__version__, "python": sys.version.split()[0], "os": release}


def record_path(directory: Path | None = None) -> Path:
    import dolfinx

    return (directory or record_dir()) / f"dolfinx-{dolfinx.__version__}.json"


# --- the record ---------------------------------------------------------------------------------

def material_point_curve() -> dict:
    from clot_fenicsx.material_point import run_uniaxial
    from clot_fenicsx.parameters import preset

    r = run_uniaxial(preset("middle"), "undrained", 1.0 / 400.0, 2.0, 100)
    return {k: np.asarray(r[k], dtype=float).tolist()
            for k in ("lam", "lam2", "T11", "P11", "p", "lambda_fm", "d", "Y_eqv")}


def terzaghi_errors() -> dict:
    from test_terzaghi import T_CHECK, run_consolidation

    results, first, forces = run_consolidation()
    return {"T": list(T_CHECK),
            "p_error": [results[T][0] for T in T_CHECK],
            "U_h": [results[T][1] for T in T_CHECK],
            "first_step_error": [first],
            "force": forces.tolist()}


def notched_strip_history(steps: int = 6) -> dict:
    from helpers import notched_half_strip
    from mpi4py import MPI

    from clot_fenicsx.boundary import Displacement
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.parameters import SOFTENING_CONTROL, preset
    from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

    params = preset("middle").with_overrides(SOFTENING_CONTROL)
    msh, tags, groups = notched_half_strip(MPI.COMM_SELF, W=5.0, H=5.0, notch=1.0, nx=10, ny=10)
    conditions = [Displacement("ligament", 1), Displacement("left", 0),
                  Displacement("top", 1, rate=0.5)]
    pb = CoupledProblem(msh, tags, groups, ClotModel(params), conditions, thickness=6.5,
                        prefix="xversion_")
    sim = Simulation(pb, TimeStepping(t_end=0.5 * steps, dt=0.5, dt_max=0.5))
    sim.run()
    sim.close()
    return {"u": [r.displacement for r in sim.records], "force": [r.force for r in sim.records],
            "snes_iterations": [r.snes_iterations for r in sim.records]}


def make_record() -> dict:
    return {"versions": versions(), "material_point": material_point_curve(),
            "terzaghi": terzaghi_errors(), "notched_strip": notched_strip_history()}


def write(record: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(record, indent=1) + "\n")
    tmp.replace(path)


# --- comparison ---------------------------------------------------------------------------------

#: recorded for information, not compared (iteration counts may differ between versions)
NOT_COMPARED = {"snes_iterations"}


def compare(a: dict, b: dict) -> list[tuple[str, str, float, float]]:
    """[(group, quantity, normwise relative difference, tolerance)] of every compared array;
    raises ValueError when the records do not have the same quantities and lengths."""
    rows = []
    for group, tol in TOLERANCES.items():
        if group not in a or group not in b:
            raise ValueError(f"group {group!r} missing from a record")
        if set(a[group]) != set(b[group]):
            raise ValueError(f"{group}: quantities {sorted(a[group])} vs {sorted(b[group])}")
        for name in sorted(a[group]):
            if name in NOT_COMPARED:
                continue
            x, y = np.asarray(a[group][name], float), np.asarray(b[group][name], float)
            if x.shape != y.shape:
                raise ValueError(f"{group}.{name}: shapes {x.shape} vs {y.shape}")
            if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
                raise ValueError(f"{group}.{name}: not finite")
            scale = max(float(np.max(np.abs(y))) if y.size else 0.0,
                        FLOORS.get((group, name), 0.0))
            diff = float(np.max(np.abs(x - y))) if x.size else 0.0
            rel = diff / scale if scale > 0 else (0.0 if diff == 0 else math.inf)
            rows.append((group, name, rel, tol))
    return rows


def report(rows, label_a: str, label_b: str) -> tuple[list[str], bool]:
    lines = [f"cross-version comparison: {label_a} vs {label_b} "
             "(normwise relative difference | tolerance)"]
    ok = True
    for group, name, rel, tol in rows:
        good = rel <= tol
        ok &= good
        lines.append(f"  {group + '.' + name:<28s} {rel:10.3e} | {tol:.0e}  "
                     f"{'ok' if good else 'TOO LARGE'}")
    return lines, ok


def main(argv: list[str]) -> int:
    if len(argv) != 3 or argv[0] != "compare":
        print("usage: cross_version.py compare A.json B.json", file=sys.stderr)
        return 2
    a, b = (json.loads(Path(p).read_text()) for p in argv[1:])
    label = lambda r: f"dolfinx {r['versions']['dolfinx']} ({r['versions']['os']})"  # noqa: E731
    try:
        rows = compare(a, b)
    except ValueError as exc:
        print(f"cross-version comparison: records differ in layout: {exc}", file=sys.stderr)
        return 1
    lines, ok = report(rows, label(a), label(b))
    print("\n".join(lines))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
