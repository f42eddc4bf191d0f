"""pytest set-up shared by the whole suite, serially and under ``mpirun -n 2``.

Under MPI with more than one rank:

* ranks other than 0 are silent (their terminal reporter writes to /dev/null; stderr is kept);
* every phase (setup, call, teardown) of every test is gathered over all ranks: a test that
  fails on any rank is reported as failed on rank 0 (with the other ranks' tracebacks) and
  makes every rank exit non-zero; a test skipped on some rank only is skipped on all. Because
  a failed or skipped setup is made uniform too, all ranks run the same phases in the same
  order, so the gathering is collective and cannot deadlock on a one-rank skip or error;
* collection is compared across ranks: a collection error on any rank stops all ranks;
* ``skip_in_parallel`` tests are skipped (on all ranks alike);
* garbage is collected after each test, so collective PETSc destructors run on all ranks.

Serially and in parallel: a test marked ``ci_lane("host")`` or ``ci_lane("chroot")`` is one of
the heavy tests that CI runs in one of its two lanes only (``.ci/run``, which sets
``CLOT_FENICSX_CI_LANE``): it is skipped when that variable names the other lane, and runs
whenever the variable is unset (a developer's ``bash scripts/test.sh`` runs every test).

Fixtures: ``comm`` (MPI.COMM_WORLD), ``mpi_tmp_path`` (one temporary directory for all
ranks, made by rank 0). At the end of the session rank 0 prints the recorded JIT compile
times (:data:`clot_fenicsx.jit.compile_timer`), slowest first.
"""

from __future__ import annotations

import gc
import os
import types
from pathlib import Path

import pytest
from mpi4py import MPI

COMM = MPI.COMM_WORLD
RANK = COMM.rank
SIZE = COMM.size

_SEVERITY = {"passed": 0, "skipped": 1, "failed": 2}
_collection_errors: list[tuple[str, str]] = []


# --- silence ranks != 0 -----------------------------------------------------------------------

@pytest.hookimpl(trylast=True)
def pytest_configure(config):
    if SIZE > 1 and RANK != 0:
        reporter = config.pluginmanager.get_plugin("terminalreporter")
        if reporter is not None:
            from _pytest.config import create_terminal_writer

            devnull = open(os.devnull, "w")  # closed at the end of the session
            config.add_cleanup(devnull.close)
            # The reporter stays registered (assertion rewriting and others use its writer).
            reporter._tw = create_terminal_writer(config, devnull)


def pytest_report_header(config):
    library = MPI.Get_library_version().splitlines()[0].split(",")[0]
    return f"MPI: {SIZE} rank{'s' if SIZE > 1 else ''} ({library})"


# --- collection -------------------------------------------------------------------------------

#: the CI lanes of ``.ci/run``; ``CLOT_FENICSX_CI_LANE`` names the one this run is
CI_LANES = ("host", "chroot")
CI_LANE_VARIABLE = "CLOT_FENICSX_CI_LANE"


def ci_lane_of(item) -> str | None:
    """The lane a ``ci_lane`` test is given to, or None for a test of every lane."""
    marker = item.get_closest_marker("ci_lane")
    if marker is None:
        return None
    lane = marker.args[0] if len(marker.args) == 1 and not marker.kwargs else None
    if lane not in CI_LANES:
        raise pytest.UsageError(f"{item.nodeid}: ci_lane{marker.args!r}: give one lane, one of "
                                f"{', '.join(CI_LANES)}")
    return lane


def pytest_collection_modifyitems(config, items):
    this_lane = os.environ.get(CI_LANE_VARIABLE) or None
    if this_lane is not None and this_lane not in CI_LANES:
        raise pytest.UsageError(f"{CI_LANE_VARIABLE}={this_lane!r}: unknown CI lane; use one of "
                                f"{', '.join(CI_LANES)}, or leave it unset to run every test")
    for item in items:
        lane = ci_lane_of(item)
        if this_lane is not None and lane is not None and lane != this_lane:
            item.add_marker(pytest.mark.skip(
                reason=f"ci_lane: CI runs this heavy test in its {lane} lane"))
    if SIZE > 1:
        skip = pytest.mark.skip(reason=f"skip_in_parallel: serial only (running on {SIZE} ranks)")
        for item in items:
            if item.get_closest_marker("skip_in_parallel"):
                item.add_marker(skip)


def pytest_collectreport(report):
    if report.failed:
        _collection_errors.append((report.nodeid, report.longreprtext))


def pytest_collection_finish(session):
    if SIZE == 1:
        return
    gathered = COMM.allgather(([item.nodeid for item in session.items], _collection_errors))
    errors = [(rank, nodeid, text) for rank, (_, errs) in enumerate(gathered)
              for nodeid, text in errs]
    if errors:
        if RANK == 0:
            reporter = session.config.pluginmanager.get_plugin("terminalreporter")
            for rank, nodeid, text in errors:
                if rank != 0:
                    reporter.write_sep("_", f"collection error on rank {rank}: {nodeid}", red=True)
                    reporter.write_line(text)
        if not _collection_errors:
            session.testsfailed += 1  # makes pytest stop here, on every rank alike
        return
    if any(ids != gathered[0][0] for ids, _ in gathered):
        pytest.exit("the ranks collected different tests", returncode=pytest.ExitCode.INTERRUPTED)


# --- gather each test phase over the ranks ----------------------------------------------------

def _describe(report) -> tuple[str, str, str]:
    """(outcome, full text, one-line message) of a phase report, to send to the other ranks."""
    if report.outcome == "skipped":
        longrepr = report.longrepr
        reason = longrepr[2] if isinstance(longrepr, tuple) else str(longrepr)
        return report.outcome, reason, reason
    if report.outcome == "failed":
        text = report.longreprtext
        for title, content in report.sections:
            if content.strip():
                text += f"\n{'-' * 10} {title} {'-' * 10}\n{content}"
        crash = getattr(report.longrepr, "reprcrash", None)
        message = crash.message if crash is not None else text.strip().splitlines()[-1:]
        return report.outcome, text, message if isinstance(message, str) else "".join(message)
    return report.outcome, "", ""


class _FailedOnOtherRanks:
    """A report's ``longrepr`` for a phase that passed here but failed on other ranks."""

    def __init__(self, text: str, message: str):
        self.text = text
        self.reprcrash = types.SimpleNamespace(message=message)  # for the short summary

    def toterminal(self, tw) -> None:
        for line in self.text.splitlines():
            tw.line(line)

    def __str__(self) -> str:
        return self.text


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    if SIZE == 1:
        return
    report = outcome.get_result()
    everyone = COMM.allgather(_describe(report))
    worst = max(_SEVERITY[outcome] for outcome, _, _ in everyone)
    if worst == 0:
        return
    if worst == 2:
        failed = [(r, text, msg) for r, (o, text, msg) in enumerate(everyone)
                  if o == "failed" and r != RANK]
        text = "\n".join(f"{'=' * 20} failed on rank {r} ({call.when}) {'=' * 20}\n{t}"
                         for r, t, _ in failed)
        if report.outcome == "failed":
            if failed:
                report.sections.append(("failures on other ranks", text))
        else:
            report.outcome = "failed"
            report.longrepr = _FailedOnOtherRanks(
                text, "; ".join(f"[rank {r}] {msg}" for r, _, msg in failed))
    elif report.outcome == "passed":
        rank, reason = next((r, t) for r, (o, t, _) in enumerate(everyone) if o == "skipped")
        path, line = item.reportinfo()[:2]
        report.outcome = "skipped"
        report.longrepr = (os.fspath(path), (line or 0) + 1, f"on rank {rank}: {reason}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    yield
    if SIZE > 1:
        gc.collect()  # collective destructors (PETSc objects) on every rank, in step


# --- fixtures ---------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def point():
    """point(params) -> a ``MaterialPoint`` for these parameters, built (compiled) once per
    test module. A module may define its own ``point`` fixture instead (test_softening)."""
    from clot_fenicsx.material_point import MaterialPoint

    points = {}

    def get(params):
        if params not in points:
            points[params] = MaterialPoint(params)
        return points[params]

    yield get
    points.clear()


@pytest.fixture
def comm():
    """MPI.COMM_WORLD."""
    return COMM


@pytest.fixture
def mpi_tmp_path(request) -> Path:
    """A fresh temporary directory shared by all ranks (rank 0's ``tmp_path``)."""
    path, error = None, None
    if RANK == 0:
        try:
            path = str(request.getfixturevalue("tmp_path"))
        except Exception as exc:  # report on every rank instead of deadlocking in bcast
            error = repr(exc)
    path, error = COMM.bcast((path, error), root=0)
    if path is None:
        raise RuntimeError(f"mpi_tmp_path: rank 0 could not make the directory: {error}")
    yield Path(path)
    COMM.Barrier()


# --- summary ------------------------------------------------------------------------------------

def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if RANK != 0:
        return
    from clot_fenicsx.jit import cache_dir, compile_timer

    records = compile_timer.records()
    if not records:
        return
    compiled = [r for r in records if r.cache_hit is False]
    terminalreporter.write_sep(
        "-", f"JIT builds on rank 0, slowest first ({len(records)} builds in "
        f"{compile_timer.total():.2f} s; {len(compiled)} forms/expressions compiled, the rest "
        f"loaded from {cache_dir()})")
    for line in compile_timer.summary_lines(10):
        terminalreporter.write_line(line)


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config):
    if SIZE > 1:
        # Rank 0 prints the report last; without this, mpirun may kill it while it prints
        # because a silent rank already exited non-zero.
        COMM.Barrier()
