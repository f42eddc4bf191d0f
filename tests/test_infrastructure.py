"""Tests of the project's infrastructure: CLI, JIT options, environment, test command."""

import argparse
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import clot_fenicsx
from clot_fenicsx import cli, jit
from clot_fenicsx.commands import COMMANDS

ROOT = Path(__file__).resolve().parent.parent


def run(*args, **kwargs):
    env = {k: v for k, v in os.environ.items() if not k.startswith(("OMPI_", "PMIX_"))}
    env.update(kwargs.pop("env", {}))
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=300, **kwargs)


# --- command line -----------------------------------------------------------------------------

def registered_commands(parser) -> list[str]:
    (subparsers,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return list(subparsers.choices)


def test_every_listed_module_registers_a_command():
    names = registered_commands(cli.build_parser())
    assert len(names) >= len(COMMANDS) >= 1
    assert "params" in names


def test_help_lists_every_command(capsys):
    names = registered_commands(cli.build_parser())
    with pytest.raises(SystemExit) as exc:
        cli.main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert "usage: clot-fenicsx" in out and "mm, MPa, s" in out
    assert all(name in out for name in names)


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"clot-fenicsx {clot_fenicsx.__version__}"
    assert clot_fenicsx.__version__ == "0.1.0"


def test_no_command_prints_help_and_fails(capsys):
    assert cli.main([]) == 2
    assert "usage: clot-fenicsx" in capsys.readouterr().err


def test_listed_command_module_must_exist(monkeypatch):
    monkeypatch.setattr(cli, "COMMANDS", ("no_such_command",))
    with pytest.raises(cli.CommandModuleError, match="no_such_command"):
        cli.build_parser()


@pytest.mark.skip_in_parallel
def test_console_script_help():
    script = Path(sys.executable).parent / "clot-fenicsx"
    assert script.exists(), "run scripts/setup.sh (editable install makes the console script)"
    result = run(str(script), "--help")
    assert result.returncode == 0, result.stderr
    assert all(name in result.stdout for name in registered_commands(cli.build_parser()))


@pytest.mark.skip_in_parallel
def test_package_import_does_not_import_dolfinx():
    code = ("import sys, clot_fenicsx, clot_fenicsx.jit, clot_fenicsx.cli; "
            "heavy = [m for m in ('dolfinx', 'petsc4py', 'mpi4py', 'ufl') if m in sys.modules]; "
            "assert not heavy, heavy")
    result = run(sys.executable, "-c", code)
    assert result.returncode == 0, result.stderr


# --- JIT options --------------------------------------------------------------------------------

def test_cache_dir_is_in_the_repo_and_git_ignored(monkeypatch):
    monkeypatch.delenv(jit.CACHE_ENV, raising=False)
    assert jit.repo_root() == ROOT
    assert jit.cache_dir() == ROOT / ".jit-cache"
    assert jit.jit_options()["cache_dir"] == str(ROOT / ".jit-cache")
    monkeypatch.setenv(jit.CACHE_ENV, "/tmp/elsewhere")
    assert jit.jit_options()["cache_dir"] == "/tmp/elsewhere"
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git work tree")
    result = run("git", "check-ignore", "-q", str(ROOT / ".jit-cache" / "libffcx_forms_x.c"),
                 cwd=ROOT)
    assert result.returncode == 0, ".jit-cache/ is not git-ignored"


def test_every_rank_uses_the_same_cache(comm):
    assert len(set(comm.allgather(str(jit.cache_dir())))) == 1


def test_jit_options_are_dolfinx_and_ffcx_options():
    import numpy as np

    from clot_fenicsx import compat

    options = jit.jit_options()
    assert set(options) == set(compat.dolfinx_jit_defaults())
    assert options["cffi_extra_compile_args"] == ["-O2", "-g0", "-fno-math-errno"]
    assert jit.jit_options() is not jit.jit_options()  # dolfinx may write into it
    fc = compat.form_compiler_options()
    assert set(fc) <= set(compat.ffcx_default_options())
    assert compat.form_compiler_options() is not fc
    # float64 kernels, spelled "double" by FFCx 0.5 and as the numpy type later
    assert fc == {"scalar_type": "double" if compat.DOLFINX_VERSION < (0, 6) else np.float64}


def test_compat_makes_the_project_options_dolfinx_defaults():
    from clot_fenicsx import compat  # importing it installs the defaults

    merged = compat.merged_jit_options()
    assert merged["cache_dir"] == Path(jit.cache_dir())
    assert merged["cffi_extra_compile_args"] == list(jit.COMPILE_ARGS)


def test_compile_timer_records_slowest_first(monkeypatch):
    # a fake clock: the blocks take 0.25 s and 2.0 s whatever the machine's load (a real
    # clock made this test fail when the process was descheduled in the short block)
    ticks = iter([10.0, 10.25, 20.0, 22.0])
    monkeypatch.setattr(jit.time, "perf_counter", lambda: next(ticks))
    timer = jit.CompileTimer()
    with timer.measure("small", "form") as rec:
        rec.cache_hit = True
    with timer.measure("big", "expression"):
        pass
    monkeypatch.undo()
    assert [r.seconds for r in timer.records()] == [0.25, 2.0]
    assert [r.name for r in timer.records()] == ["small", "big"]
    assert [r.name for r in timer.slowest()] == ["big", "small"]
    assert timer.records()[0].cache_hit is True and timer.records()[1].cache_hit is None
    assert timer.total() == pytest.approx(sum(r.seconds for r in timer.records()))
    assert "big" in timer.summary_lines(1)[0]
    timer.clear()
    assert timer.records() == []


# --- environment --------------------------------------------------------------------------------

def test_fenicsx_stack_comes_from_the_base_python():
    """numpy, mpi4py, petsc4py and dolfinx are the base Python's (Debian's /usr/lib, or the
    FEniCSx environment of ``setup.sh --no-apt``), never wheels inside the venv."""
    import dolfinx
    import mpi4py
    import numpy
    import petsc4py

    assert sys.prefix != sys.base_prefix, "tests should run in the project's .venv"
    for module in (numpy, mpi4py, petsc4py, dolfinx):
        assert not module.__file__.startswith(sys.prefix + os.sep), (module.__name__,
                                                                    module.__file__)
    if (ROOT / ".venv" / "pyvenv.cfg").is_file() and sys.base_prefix == "/usr":
        for module in (numpy, mpi4py, petsc4py, dolfinx):  # Debian's packages
            assert module.__file__.startswith("/usr/lib/"), (module.__name__, module.__file__)


@pytest.mark.skip_in_parallel
def test_test_command_fails_when_no_test_is_collected():
    # --ignore-glob leaves no test module: both runs collect nothing, quickly
    result = run("bash", str(ROOT / "scripts" / "test.sh"), "--ignore-glob=tests/test_*.py")
    assert result.returncode == 1
    output = result.stdout + result.stderr
    assert "[test] serial: FAILED (no tests collected)" in output
    assert "[test] mpirun -n 2: FAILED (no tests collected)" in output


@pytest.mark.skip_in_parallel
def test_sources_pass_ruff():
    """The lint configuration of pyproject.toml holds for every source folder."""
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.skip("ruff is not installed (it comes with the 'test' extra)")
    run = subprocess.run([ruff, "check", "--output-format", "concise", "clot_fenicsx", "meshes",
                          "demos", "tests"], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr


# --- CI lanes -----------------------------------------------------------------------------------

class _Item:
    """The part of a pytest item that tests/conftest.py's lane selection reads."""

    def __init__(self, lane=None):
        self.nodeid = f"t.py::test_{lane}"
        self.added = []
        self._marker = None if lane is None else pytest.mark.ci_lane(lane).mark

    def get_closest_marker(self, name):
        if name == "skip_in_parallel":
            return None
        return self._marker if name == "ci_lane" else None

    def add_marker(self, marker):
        self.added.append(marker.mark if hasattr(marker, "mark") else marker)


def _skipped(items):
    return [any(m.name == "skip" for m in item.added) for item in items]


@pytest.mark.skip_in_parallel  # the hook gathers nothing, but its parallel branch is not the point
def test_ci_lane_runs_its_share_and_every_test_without_a_lane(monkeypatch):
    import conftest

    items = [_Item("host"), _Item("chroot"), _Item(None)]
    monkeypatch.delenv(conftest.CI_LANE_VARIABLE, raising=False)
    conftest.pytest_collection_modifyitems(None, items)
    assert _skipped(items) == [False, False, False]
    for lane, expected in (("host", [False, True, False]), ("chroot", [True, False, False])):
        items = [_Item("host"), _Item("chroot"), _Item(None)]
        monkeypatch.setenv(conftest.CI_LANE_VARIABLE, lane)
        conftest.pytest_collection_modifyitems(None, items)
        assert _skipped(items) == expected, lane
    monkeypatch.setenv(conftest.CI_LANE_VARIABLE, "debian13")
    with pytest.raises(pytest.UsageError, match="'debian13': unknown CI lane; use one of host"):
        conftest.pytest_collection_modifyitems(None, [_Item("host")])
    monkeypatch.delenv(conftest.CI_LANE_VARIABLE)
    with pytest.raises(pytest.UsageError, match=r"ci_lane\('hots',\): give one lane"):
        conftest.pytest_collection_modifyitems(None, [_Item("hots")])


def test_ci_gives_each_lane_a_share_of_the_heavy_tests():
    """Every ci_lane marker names a lane of .ci/run, both lanes have a share, and .ci/run sets
    the variable once per lane."""
    import re

    import conftest

    lanes = [m for path in sorted((ROOT / "tests").glob("test_*.py"))
             for m in re.findall(r'^@pytest\.mark\.ci_lane\("(\w+)"\)', path.read_text(), re.M)]
    assert set(lanes) == set(conftest.CI_LANES), lanes
    ci = (ROOT / ".ci" / "run").read_text()
    for lane in conftest.CI_LANES:
        assert ci.count(f"{conftest.CI_LANE_VARIABLE}={lane}") == 1, lane


def test_run_metadata_is_printable_text(comm):
    """The versions written into every CSV header and summary.json are printable text (Open
    MPI's library string ends in a NUL byte, which made history.csv a binary file)."""
    from clot_fenicsx.metadata import run_metadata

    for key, value in run_metadata(comm).items():
        text = value if isinstance(value, str) else repr(value)
        assert text.isprintable(), (key, text)
