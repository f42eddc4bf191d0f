r"""Continuing a demo that was stopped (``clot-fenicsx demo NAME --resume``; docs/run.md,
"Demos that run for hours").

A demo runs its cases one after the other. Each case writes checkpoints into
``cases/<case>/checkpoint/`` (:mod:`clot_fenicsx.checkpoint`, every ``--checkpoint-minutes``
and on SIGTERM / SIGINT), and, once it has ended, a record ``cases/<case>/result.json``: its
``CaseResult.summary()`` and the fingerprint of what it ran (the case's parameters, mesh,
time stepping, stop tests, solver options, the package version). Resumed, the demo

* takes a case with a record as finished: its curve and snapshots are read back (the mesh
  is rebuilt for the analysis, nothing is solved), after checking that the record's
  fingerprint is the one the case has now;
* continues the case with a checkpoint and no record from its checkpoint;
* runs the others, then analyses all cases together as an uninterrupted run would.

A demo started without ``--resume`` removes the records and checkpoints of an earlier run in
its folder first, so that a later ``--resume`` never mixes two runs.
"""

from __future__ import annotations

import json
import logging
import shutil
from pathlib import Path

from ..cases import Case, CaseResult
from ..checkpoint import CheckpointError, fingerprint_differences, latest_checkpoint, text_hash

__all__ = ["RECORD", "clear_earlier_run", "finished_result", "has_checkpoint",
           "resumable_cases", "run_fingerprint", "write_record"]

log = logging.getLogger("clot_fenicsx.studies")

#: the record of a finished case, in its folder cases/<case>/
RECORD = "result.json"

#: the Case fields, besides the parameters and the time stepping, that change what a case
#: computes or records (its callables, specimen and setup, are fixed by the demo's code)
_RUN_FIELDS = ("u_stop", "stop_drop", "stop_at_separation", "snapshots", "snapshot_peak",
               "snapshot_initial", "every", "output_fields", "petsc_options", "problem_options")


def run_fingerprint(demo: str, quick: bool, case: Case) -> dict:
    """The demo's entries of a case's fingerprint (beside those of
    :func:`clot_fenicsx.driver.case_fingerprint`)."""
    fields = {k: getattr(case, k) for k in _RUN_FIELDS}
    return {"demo": demo, "quick": bool(quick),
            "case_options": text_hash(json.dumps(fields, sort_keys=True, default=repr))}


def _case_dir(out, name: str) -> Path:
    return Path(out) / "cases" / name


def has_checkpoint(out, name: str) -> bool:
    return latest_checkpoint(_case_dir(out, name)) is not None


def resumable_cases(out) -> list[str]:
    """Names of the cases in the demo folder ``out`` with a record or a checkpoint."""
    root = Path(out) / "cases"
    if not root.is_dir():
        return []
    return sorted(p.name for p in root.iterdir()
                  if (p / RECORD).is_file() or latest_checkpoint(p) is not None)


def clear_earlier_run(out) -> None:
    """Remove the records and checkpoints of an earlier run in ``out`` (rank 0 only)."""
    root = Path(out) / "cases"
    if not root.is_dir():
        return
    for case_dir in root.iterdir():
        (case_dir / RECORD).unlink(missing_ok=True)
        for name in ("checkpoint", "checkpoint.old", "checkpoint.tmp"):
            if (case_dir / name).is_dir():
                shutil.rmtree(case_dir / name)


def write_record(out, result: CaseResult, fingerprint: dict) -> None:
    """The record of the finished case ``result`` (rank 0 only)."""
    from ..io import jsonable

    path = _case_dir(out, result.name) / RECORD
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(jsonable({"summary": result.summary(),
                                        "fingerprint": fingerprint}), indent=2))
    tmp.replace(path)


def finished_result(case: Case, out, comm, extra: dict) -> CaseResult | None:
    """The result of ``case`` from its record in ``out`` (None: no record). Refuses, with a
    :class:`CheckpointError` naming what differs, a record of another parameter set, mesh,
    time stepping, set of case options or package version. Collective."""
    from ..driver import case_fingerprint
    from .common import read_case_result

    path = _case_dir(out, case.name) / RECORD
    record = None
    if comm.rank == 0 and path.is_file():
        record = json.loads(path.read_text())
    record = comm.bcast(record, root=0)
    if record is None:
        return None
    specimen = case.specimen(comm)
    now = case_fingerprint(case, case.model(), specimen, extra)
    differences = fingerprint_differences(record["fingerprint"], now, "record")
    if differences:
        raise CheckpointError(f"case {case.name} in {out} was finished with other settings "
                              f"({'; '.join(differences)}); run the demo without --resume, "
                              "or with another --out")
    result = None
    if comm.rank == 0:
        result = read_case_result(out, case.name, record["summary"], path)
    result = comm.bcast(result, root=0)
    result.specimen = specimen
    log.info("case %s: finished in an earlier run (%s, %d steps), read from %s", case.name,
             result.status, result.steps, path)
    return result
