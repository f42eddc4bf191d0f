"""``clot-fenicsx run / init / check`` (docs/run.md): case files, bad input, progress,
checkpoints and --resume.

* every example of ``init`` passes ``check``; the notched strip run from its case file gives
  the same force history as the same problem built with the Python API (demos/notched_strip.py);
* every bad input of issue 12 exits 2 with a one-line message naming the key, the value and
  what is allowed, and writes nothing;
* a run killed with SIGTERM mid-way and continued with ``--resume`` reproduces the history of
  an uninterrupted run (1e-10 relative), serially and on 2 ranks (subprocesses: serial lane);
  resuming with a changed case file or another number of ranks is refused;
* a simulation that fails exits 1 and keeps its results; the progress reporter is
  rate-limited and its line carries step, time, percentage, dt, iterations, force, damage.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from clot_fenicsx.casefile import EXAMPLES, CaseFileError, apply_overrides, example_text
from clot_fenicsx.cli import main
from clot_fenicsx.io import read_history

WORLD = MPI.COMM_WORLD
ROOT = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-m", "clot_fenicsx.cli"]

#: the strip example with small steps: 40 accepted steps of 0.05 s (load 0.025 mm each)
SMALL_STEPS = ["--set", "time.t_end=2.0", "--set", "time.dt=0.05", "--set", "time.dt_max=0.05",
               "--set", "output.checkpoint_every=7", "--set", "output.every=0"]
N_STEPS = 40


def _case_file(tmp, text=None, name="strip.toml") -> Path:
    path = Path(tmp) / name
    if WORLD.rank == 0:
        path.write_text(example_text("strip") if text is None else text)
    WORLD.barrier()
    return path


# --------------------------------------------------------------------------- examples

@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_pass_check(name, mpi_tmp_path, capsys):
    path = _case_file(mpi_tmp_path, example_text(name), f"{name}.toml")
    assert main(["check", str(path)]) == 0
    if WORLD.rank == 0:
        assert "ok" in capsys.readouterr().out


def test_set_overrides_reach_nested_keys():
    doc = {"time": {"dt": 1.0}, "bc": [{"type": "drained", "group": "a"}]}
    apply_overrides(doc, ["time.dt=0.5", "model.parameters.tau_d=0.05", "bc.1.group=\"b\"",
                          "output.snapshots=[1, 2]"])
    assert doc["time"]["dt"] == 0.5 and doc["model"]["parameters"]["tau_d"] == 0.05
    assert doc["bc"][0]["group"] == "b" and doc["output"]["snapshots"] == [1, 2]
    with pytest.raises(CaseFileError, match="entries 1..1"):
        apply_overrides(doc, ["bc.2.group=\"c\""])


def test_strip_case_file_equals_python_api(mpi_tmp_path):
    """The case file builds the problem of demos/notched_strip.py: same force history."""
    from clot_fenicsx import compat
    from clot_fenicsx.boundary import Displacement, Drained, Impermeable, tag_boundary
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.parameters import preset
    from clot_fenicsx.simulation import CoupledProblem, Simulation, TimeStepping

    path = _case_file(mpi_tmp_path)
    out = mpi_tmp_path / "strip"
    log = mpi_tmp_path / "strip.log"
    assert main(["run", str(path), "--out", str(out), "--log", str(log)]) == 0
    hist = read_history(out / "history.csv")[0] if WORLD.rank == 0 else None
    hist = WORLD.bcast(hist, root=0)
    if WORLD.rank == 0:  # --log: the progress lines (rank 0 only) also go to the file
        text = log.read_text()
        assert "[strip] started at step 0" in text and "[strip] step 1 " in text
        assert "[strip] completed after 5 steps" in text

    msh = compat.rectangle(WORLD, (0.0, 0.0), (10.0, 10.0), 20, 20)
    tags, groups = tag_boundary(msh, {
        "ligament": lambda x: np.isclose(x[1], 0.0) & (x[0] >= 2.0 - 1e-9),
        "notch": lambda x: np.isclose(x[1], 0.0) & (x[0] <= 2.0 + 1e-9),
        "top": lambda x: np.isclose(x[1], 10.0),
        "left": lambda x: np.isclose(x[0], 0.0),
        "right": lambda x: np.isclose(x[0], 10.0)})
    conditions = [Displacement("ligament", 1), Displacement("top", 0),
                  Displacement("top", 1, rate=0.5, target=2.0),
                  Drained("notch"), Drained("left"), Drained("right"),
                  Impermeable("top"), Impermeable("ligament")]
    problem = CoupledProblem(msh, tags, groups, ClotModel(preset("middle")), conditions,
                             thickness=6.5, prefix="api_strip_")
    sim = Simulation(problem, TimeStepping(t_end=4.0, dt=0.5, dt_max=1.0))
    sim.run()
    api = sim.history()
    problem.solver.destroy()
    assert len(api["t"]) == len(hist["t"]) >= 4
    np.testing.assert_allclose(hist["t"], api["t"], rtol=1e-12)
    np.testing.assert_allclose(hist["force"], api["force"], rtol=1e-8)
    assert hist["force"][-1] > 0.2  # N: the strip carries load (0.247 N at 2 mm)


# --------------------------------------------------------------------------- bad input

STRIP = example_text("strip")
BAD_INPUTS = {
    # name: (case-file text, --set assignments, words the message must contain)
    "unknown section": (STRIP + "\n[tme]\nt_end = 1.0\n", [],
                        ["unknown section 'tme'", "did you mean 'time'"]),
    "unknown key": (STRIP, ["time.t_ed=3"], ["unknown key in [time] 't_ed'",
                                             "did you mean 't_end'"]),
    "renamed key": (STRIP.replace("softening_control =", "regularise ="), [],
                    ["'regularise'", "renamed 'softening_control'"]),
    "wrong type": (STRIP, ['time.dt="fast"'], ["[time] key 'dt'", "expected a number"]),
    "out of range": (STRIP, ["time.growth=0.5"], ["[time] key 'growth' = 0.5", ">= 1"]),
    "parameter out of range": (STRIP, ["model.parameters.n_fib=2.0"], ["[model]", "n_fib"]),
    "unknown parameter": (STRIP, ["model.parameters.n_fibre=0.3"], ["[model]", "n_fibre"]),
    "t_end <= 0": (STRIP, ["time.t_end=0"], ["[time] key 't_end' = 0", "must be > 0"]),
    "missing mesh file": (STRIP.replace('builder = "notched_strip"', 'file = "nope.msh"')
                          .replace("cells = 20", ""), [], ["nope.msh", "does not exist"]),
    "missing group": (STRIP, ['bc.1.group="ligamnt"'],
                      ["'ligamnt'", "left, ligament, notch, right, top"]),
    "same component twice": (STRIP + '\n[[bc]]\ntype = "displacement"\ngroup = "top"\n'
                             'component = 0\n', [],
                             ["both fix component 0 on group 'top'"]),
    "zero rate with target": (STRIP, ["bc.3.rate=0"], ["target = 2.0", "rate = 0",
                                                       "never reached"]),
    "unknown bc type": (STRIP.replace('type = "drained"', 'type = "drainned"'), [],
                        ["'drainned'", "did you mean 'drained'"]),
    "TOML syntax": (STRIP.replace("t_end = 4.0", "t_end = = 4.0"), [],
                    ["TOML syntax error", "line"]),
    "unknown linear solver": (STRIP, ['solver.linear_solver="umfpack"'],
                              ["linear_solver = 'umfpack'", "mumps"]),
    "pin smoothing out of range": (example_text("sent"), ["bc.1.smoothing=2.0"],
                                   ["'smoothing' = 2.0", "must lie in [0, 1]"]),
}


@pytest.mark.parametrize("name", sorted(BAD_INPUTS))
def test_bad_case_file_exits_2_and_writes_nothing(name, mpi_tmp_path, capsys):
    text, sets, words = BAD_INPUTS[name]
    path = _case_file(mpi_tmp_path, text, "bad.toml")
    out = mpi_tmp_path / "never"
    args = ["run", str(path), "--out", str(out), "-q"]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    assert not out.exists()
    if WORLD.rank == 0:
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1, err
        for w in words:
            assert w in err, (w, err)


def test_unwritable_and_non_empty_output_refused(mpi_tmp_path, capsys):
    path = _case_file(mpi_tmp_path)
    assert main(["run", str(path), "--out", "/proc/clot-fenicsx-x", "-q"]) == 2
    if WORLD.rank == 0:
        assert "/proc/clot-fenicsx-x cannot be written" in capsys.readouterr().err
    full = mpi_tmp_path / "full"
    if WORLD.rank == 0:
        full.mkdir()
        (full / "old.csv").write_text("1\n")
    WORLD.barrier()
    assert main(["run", str(path), "--out", str(full), "-q"]) == 2
    if WORLD.rank == 0:
        assert "is not empty; use --overwrite" in capsys.readouterr().err
    assert main(["run", str(path), "--out", str(full), "--resume", "-q"]) == 2
    if WORLD.rank == 0:
        assert "holds no checkpoint" in capsys.readouterr().err
    assert (full / "old.csv").is_file()  # nothing of it touched


def test_failed_simulation_exits_1_and_keeps_results(mpi_tmp_path, capsys):
    # two steps to 0.1 mm, then the grip jumps to 20 mm in 0.01 s and dt may not be cut
    jump = STRIP.replace("rate = 0.5\ntarget = 2.0",
                         "path = [[0.0, 0.0], [1.0, 0.1], [1.01, 20.0]]")
    assert jump != STRIP
    path = _case_file(mpi_tmp_path, jump, "jump.toml")
    out = mpi_tmp_path / "failed"
    rc = main(["run", str(path), "--out", str(out), "-q", "--set", "time.dt_min=0.5",
               "--set", "time.t_end=2.0"])
    assert rc == 1
    if WORLD.rank == 0:
        summary = json.loads((out / "summary.json").read_text())
        assert summary["status"] == "solver failed" and summary["steps"] == 2
        assert "step 3 at t = 1.01 s" in summary["failure"]
        assert "step 3 at t = 1.01 s" in capsys.readouterr().err
        hist, meta = read_history(out / "history.csv")
        np.testing.assert_allclose(hist["displacement"], [0.05, 0.1])
        assert meta["clot_fenicsx"] and meta["ranks"] == str(WORLD.size)
        assert json.loads(meta["parameters"])["n_fib"] == 0.35


# --------------------------------------------------------------------------- checkpoints

def _env():
    """The environment for a child mpirun: without this process's own MPI singleton's."""
    env = {k: v for k, v in os.environ.items()
           if not (k.startswith(("OMPI_", "PMIX_", "PRTE_")) and "ALLOW_RUN_AS_ROOT" not in k)}
    env.setdefault("OMP_NUM_THREADS", "1")
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _launcher(ranks):
    return ["mpirun", "-n", str(ranks)] if ranks > 1 else []


def _run(ranks, path, out, *extra, timeout=600):
    return subprocess.run(_launcher(ranks) + CLI + ["run", str(path), "--out", str(out),
                                                    "-q", *SMALL_STEPS, *extra],
                          env=_env(), capture_output=True, text=True, timeout=timeout)


def _ranks_of(pid: int, ranks: int) -> list[int]:
    """The rank processes: ``pid`` itself (serial) or the children of mpirun ``pid``."""
    if ranks == 1:
        return [pid]
    children = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:  # the process ended meanwhile
            continue
        if int(fields[1]) == pid:  # the parent's pid
            children.append(int(stat.parent.name))
    assert len(children) == ranks, children
    return children


def _rows(path) -> int:
    try:
        return sum(1 for line in open(path) if line[:1].isdigit())
    except FileNotFoundError:
        return 0


@pytest.mark.ci_lane("host")
@pytest.mark.skip_in_parallel  # launches its own ranks
@pytest.mark.parametrize("ranks", [1, 2])
def test_sigterm_and_resume_reproduce_the_uninterrupted_run(ranks, tmp_path):
    path = _case_file(tmp_path)
    full, part = tmp_path / "full", tmp_path / "part"
    ref = _run(ranks, path, full)
    assert ref.returncode == 0, ref.stderr
    # the same run, stopped by SIGTERM to every rank (as a batch system does) after 10 of
    # its 40 steps (mpirun itself would pass SIGTERM on only after odls_base_sigkill_timeout)
    proc = subprocess.Popen(_launcher(ranks) + CLI + ["run", str(path), "--out", str(part),
                                                      "-q", *SMALL_STEPS],
                            env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    deadline = time.monotonic() + 300
    while _rows(part / "history.csv") < 10 and proc.poll() is None:
        assert time.monotonic() < deadline
        time.sleep(0.02)
    for pid in _ranks_of(proc.pid, ranks):
        os.kill(pid, signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode != 0, "the run ended before it could be stopped"
    assert "stopped by SIGTERM" in err and (part / "checkpoint" / "meta.json").is_file(), err
    stopped_at = json.loads((part / "checkpoint" / "meta.json").read_text())["step"]
    assert 10 <= stopped_at < N_STEPS
    assert _rows(part / "history.csv") == stopped_at
    assert not (part / "summary.json").exists()

    # a changed case file, or another number of ranks, is refused
    other = _run(ranks, path, part, "--resume", "--set", "time.growth=1.4")
    assert other.returncode == 2 and "case_file" in other.stderr, other.stderr
    other = _run(3 - ranks, path, part, "--resume")
    assert other.returncode != 0
    assert f"written on {ranks} MPI rank(s)" in other.stderr, other.stderr

    res = _run(ranks, path, part, "--resume")
    assert res.returncode == 0, res.stderr
    a, b = read_history(full / "history.csv")[0], read_history(part / "history.csv")[0]
    assert len(a["t"]) == len(b["t"]) == N_STEPS
    for key in ("t", "dt", "displacement", "force", "snes_iterations", "stagger_passes"):
        np.testing.assert_allclose(b[key], a[key], rtol=1e-10, atol=0, err_msg=key)
    sa = json.loads((full / "summary.json").read_text())
    sb = json.loads((part / "summary.json").read_text())
    assert sb["resumed"] and sb["steps"] == sa["steps"]
    assert sb["peak_force_N"] == pytest.approx(sa["peak_force_N"], rel=1e-10)
    assert sb["checkpoints"]["count"] >= 1 and sb["checkpoints"]["bytes_each"] > 0
    assert (part / "fields.1.xdmf").is_file() or not (full / "fields.xdmf").exists()


def test_latest_checkpoint_survives_a_kill_during_the_swap(tmp_path):
    from clot_fenicsx.checkpoint import latest_checkpoint

    assert latest_checkpoint(tmp_path) is None
    (tmp_path / "checkpoint.old").mkdir()
    (tmp_path / "checkpoint.old" / "meta.json").write_text("{}")
    (tmp_path / "checkpoint.tmp").mkdir()  # incomplete: no meta.json
    assert latest_checkpoint(tmp_path) == tmp_path / "checkpoint.old"
    (tmp_path / "checkpoint").mkdir()
    assert latest_checkpoint(tmp_path) == tmp_path / "checkpoint.old"  # still incomplete
    (tmp_path / "checkpoint" / "meta.json").write_text("{}")
    assert latest_checkpoint(tmp_path) == tmp_path / "checkpoint"


# --------------------------------------------------------------------------- progress

def test_progress_lines_are_rate_limited_and_complete(caplog):
    import logging

    from clot_fenicsx.progress import Progress
    from clot_fenicsx.simulation import StepRecord

    now = [0.0]
    p = Progress("c", t_end=10.0, comm=MPI.COMM_SELF, interval=5.0, clock=lambda: now[0])
    p.start()
    with caplog.at_level(logging.INFO, logger="clot_fenicsx.progress"):
        for step in range(1, 11):
            now[0] = 2.0 * step  # 2 s of wall time per step of 1 s
            p.step(StepRecord(step, float(step), 1.0, 0.1 * step, 0.5, 4, 2, 2.0), 0.25, 1.0)
    assert p.lines == 4  # at 2 s, then every 5 s at most: 8, 14, 20
    line = p.line(StepRecord(5, 5.0, 1.0, 0.5, 0.5, 4, 2, 2.0), 0.25, 1.0)
    for text in ("step 5", "t 5/10 s (50 %)", "u 0.5 mm", "dt 1 s", "SNES 4 in 2 passes",
                 "F 0.5 N", "d_max 0.250"):
        assert text in line, line
    # 5 s simulated in 20 s of wall time since the start: 20 s left to t_end = 10 s
    assert line.endswith("elapsed 20s  left ~20s"), line
    early = Progress("c", t_end=10.0, comm=MPI.COMM_SELF, clock=lambda: now[0],
                     stops_early=True)
    early.start()
    now[0] += 10.0
    assert early.line(StepRecord(5, 5.0, 1.0, 0.5, 0.5, 4, 2, 2.0), 0.25, 1.0).endswith(
        "left <= ~10s")  # a case that may stop before t_end: an upper bound
    assert "\r" not in caplog.text


# --------------------------------------------------------------------------- docs, mesh files

def test_docs_show_every_key_and_every_example():
    from clot_fenicsx.casefile.schema import BC_TYPES, SECTIONS

    doc = (ROOT / "docs" / "run.md").read_text()
    for name in EXAMPLES:
        assert example_text(name) in doc, f"docs/run.md lacks the current {name} example"
    keys = {k for section in SECTIONS.values() for k in section}
    keys |= {k for kind in BC_TYPES.values() for k in kind} | set(BC_TYPES)
    missing = sorted(k for k in keys if f"`{k}`" not in doc and f"`{k} =" not in doc
                     and f".{k}]`" not in doc)
    assert not missing, f"docs/run.md does not document {missing}"


def test_case_with_a_gmsh_file(mpi_tmp_path):
    """[mesh] file: a gmsh rectangle with named boundary groups, held at the bottom and
    pulled at the top: the force grows with the displacement."""
    msh = mpi_tmp_path / "block.msh"
    if WORLD.rank == 0:
        import gmsh

        gmsh.initialize(readConfigFiles=False)
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.model.add("block")
            geo = gmsh.model.geo
            p = [geo.addPoint(x, y, 0, 1.0) for x, y in ((0, 0), (4, 0), (4, 4), (0, 4))]
            lines = [geo.addLine(p[i], p[(i + 1) % 4]) for i in range(4)]
            geo.addPlaneSurface([geo.addCurveLoop(lines)])
            geo.synchronize()
            for name, line in zip(("bottom", "right", "top", "left"), lines):
                gmsh.model.setPhysicalName(1, gmsh.model.addPhysicalGroup(1, [line]), name)
            gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, [1]), "block")
            gmsh.model.mesh.generate(2)
            gmsh.write(str(msh))
        finally:
            gmsh.finalize()
    text = """
[mesh]
file = "block.msh"
[[bc]]
type = "displacement"
group = "bottom"
component = 1
[[bc]]
type = "displacement"
group = ["bottom", "top"]
component = 0
[[bc]]
type = "displacement"
group = "top"
component = 1
rate = 0.1
[[bc]]
type = "drained"
group = ["left", "right"]
[time]
t_end = 2.0
dt = 1.0
[output]
every = 0
checkpoint_every = 0
checkpoint_minutes = 0
"""
    path = _case_file(mpi_tmp_path, text, "block.toml")
    assert main(["check", str(path)]) == 0
    bad = _case_file(mpi_tmp_path, text.replace('group = "top"', 'group = "lid"'), "b2.toml")
    assert main(["check", str(bad)]) == 2
    out = mpi_tmp_path / "block"
    assert main(["run", str(path), "--out", str(out), "-q"]) == 0
    if WORLD.rank == 0:
        hist, _ = read_history(out / "history.csv")
        np.testing.assert_allclose(hist["displacement"], [0.1, 0.2])
        assert 0 < hist["force"][0] < hist["force"][1]
        assert not (out / "checkpoint").exists()


def test_pin_keys_reach_the_pins():
    """[[bc]] type = "pin": penalty_factor and smoothing go to the RigidPin, the rest default."""
    from clot_fenicsx.casefile import loads
    from clot_fenicsx.casefile.build import _conditions
    from clot_fenicsx.contact import DEFAULT_PENALTY_FACTOR, DEFAULT_SMOOTHING

    case = loads(example_text("sent"), overrides=("bc.1.smoothing=0.0", "bc.1.penalty_factor=50"))
    _, pins = _conditions(case)
    assert (pins["load_hole"].smoothing, pins["load_hole"].penalty_factor) == (0.0, 50.0)
    assert (pins["fixture_hole"].smoothing, pins["fixture_hole"].penalty_factor) == (
        DEFAULT_SMOOTHING, DEFAULT_PENALTY_FACTOR)
