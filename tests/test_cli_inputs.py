"""Bad input as a new user gives it (issue 12, items 7 and 8): every case is one line that
names the option or value and why, exit code 2, and nothing is computed or written.

* ``demo`` / ``bench`` with an ``--out`` folder that cannot be made (before any computation;
  an existing folder is reused);
* a ``Traction`` on a boundary group that does not exist (the groups that do are listed);
* ``bench --cells 0``, ``--steps 0``, ``--repeat -1`` (rejected by the argument parser);
* an empty parameter TOML file (``--from``, ``ClotParameters.from_toml``);
* ``params`` / ``material-point --out FILE`` on an existing file (refused without
  ``--overwrite``) or in a folder that does not exist (before computing);
* the package metadata: one version (``clot_fenicsx.__version__``, also CITATION.cff), MIT.

The CLI is called in-process (``clot_fenicsx.cli.main``); what would compute is replaced by a
function that fails the test if it is called. Under ``mpirun -n 2`` the checks that write no
file run on both ranks (the output checks are made on rank 0 and broadcast; only rank 0
prints); those that write files are serial only.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

import clot_fenicsx
from clot_fenicsx.cli import main
from clot_fenicsx.commands.common import EXIT_BAD_INPUT
from clot_fenicsx.parameters import ClotParameters, ParameterError

REPO = Path(__file__).resolve().parents[1]
WORLD = MPI.COMM_WORLD
RANK0 = WORLD.rank == 0


def run_cli(argv, capsys) -> tuple[int, str, str]:
    """(exit code, stdout, stderr) of ``clot-fenicsx ARGV``; argparse errors included."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


def must_not_run(*args, **kwargs):
    raise AssertionError("computation started despite bad input")


def shared_file(path: Path, text: str = "") -> Path:
    """Rank 0 writes ``path`` (in an ``mpi_tmp_path``); every rank waits for it."""
    if RANK0:
        path.write_text(text)
    WORLD.Barrier()
    return path


def assert_one_line(err: str, *fragments: str) -> None:
    """On rank 0: exactly one line on stderr that contains every fragment; elsewhere silent."""
    if not RANK0:
        assert err == ""
        return
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


# --- 1. demo / bench: an --out folder that cannot be made, before any computation ---------------

def unwritable_dirs(base: Path) -> list[tuple[str, str]]:
    """(--out value, what the message must say): under a regular file, and under /proc."""
    blocker = shared_file(base / "a-file")
    cases = [(str(blocker / "sub"), "is not a folder")]
    if Path("/proc/self").is_dir():  # Linux: nothing can be created in /proc, even by root
        cases.append(("/proc/clot-fenicsx-out", "cannot be written"))
    return cases


def test_demo_unwritable_out(mpi_tmp_path, capsys, monkeypatch):
    import clot_fenicsx.studies as studies

    monkeypatch.setattr(studies, "run_demo", must_not_run)
    for out, why in unwritable_dirs(mpi_tmp_path):
        code, _, err = run_cli(["demo", "plate-hole", "--quick", "--out", out], capsys)
        assert code == EXIT_BAD_INPUT
        assert_one_line(err, "clot-fenicsx demo:", "--out", out, why)


def test_demo_reuses_existing_folder(mpi_tmp_path, capsys, monkeypatch):
    """An existing, non-empty --out folder is still reused by demo (stated in its help)."""
    import clot_fenicsx.studies as studies

    out = mpi_tmp_path / "results"
    if RANK0:
        out.mkdir()
    shared_file(out / "old.csv", "x\n")
    calls = []

    def fake_run_demo(name, **kwargs):
        calls.append(kwargs["out"])
        return {"wall_time_s": 0.0, "ranks": WORLD.size, "claims": [], "cases": {}}

    monkeypatch.setattr(studies, "run_demo", fake_run_demo)
    code, _, err = run_cli(["demo", "plate-hole", "--quick", "--out", str(out)], capsys)
    assert code == 0, err
    assert calls == [str(out)] and (out / "old.csv").is_file()
    help_text = run_cli(["demo", "--help"], capsys)[1]
    assert "existing folder is reused" in " ".join(help_text.split())


def test_bench_unwritable_out(mpi_tmp_path, capsys, monkeypatch):
    import clot_fenicsx.bench as bench

    monkeypatch.setattr(bench, "run_bench", must_not_run)
    for out, why in unwritable_dirs(mpi_tmp_path):
        code, _, err = run_cli(["bench", "--quick", "--no-parallel", "--no-compile-check",
                                "--out", out], capsys)
        assert code == EXIT_BAD_INPUT
        assert_one_line(err, "clot-fenicsx bench:", "--out", out, why)


# --- 2. a traction on a boundary group that does not exist --------------------------------------

def test_traction_unknown_group_lists_groups():
    from clot_fenicsx import compat
    from clot_fenicsx.boundary import (
        BoundaryConditionError,
        Displacement,
        Traction,
        tag_boundary,
    )
    from clot_fenicsx.constitutive import ClotModel
    from clot_fenicsx.parameters import preset
    from clot_fenicsx.simulation import CoupledProblem

    msh = compat.rectangle(WORLD, (0.0, 0.0), (1.0, 1.0), 2, 2)
    tags, groups = tag_boundary(msh, {
        "left": lambda x: np.isclose(x[0], 0.0),
        "bottom": lambda x: np.isclose(x[1], 0.0),
        "top": lambda x: np.isclose(x[1], 1.0),
    })
    conditions = [Displacement("left", 0), Displacement("bottom", 1),
                  Traction("side", (0.01, 0.0))]
    with pytest.raises(BoundaryConditionError) as exc:
        CoupledProblem(msh, tags, groups, ClotModel(preset("middle")), conditions,
                       prefix="bad_traction_")
    message = str(exc.value)
    assert "'side'" in message and "['bottom', 'left', 'top']" in message, message


# --- 3. bench: counts rejected by the argument parser ---------------------------------------------

@pytest.mark.parametrize("argv, option, rule", [
    (["--cells", "0"], "--cells", "must be an integer >= 1, not 0"),
    (["--cells", "16", "-3"], "--cells", "must be an integer >= 1, not -3"),
    (["--steps", "0"], "--steps", "must be an integer >= 1, not 0"),
    (["--repeat", "-1"], "--repeat", "must be an integer >= 1, not -1"),
    (["--repeat", "two"], "--repeat", "must be an integer >= 1, not 'two'"),
    (["--solver-steps", "-1"], "--solver-steps", "must be an integer >= 0, not -1"),
    (["--output-every", "-2"], "--output-every", "must be an integer >= 0, not -2"),
])
def test_bench_counts_rejected(argv, option, rule, capsys, monkeypatch):
    import clot_fenicsx.bench as bench

    monkeypatch.setattr(bench, "run_bench", must_not_run)
    code, _, err = run_cli(["bench", *argv], capsys)
    assert code == EXIT_BAD_INPUT
    assert f"argument {option}: {rule}" in err, err


def test_bench_zero_where_zero_means_none():
    """--solver-steps 0 and --output-every 0 keep their meaning (skip, never)."""
    from clot_fenicsx.commands import bench as bench_command

    args = bench_command.build_parser().parse_args(["--solver-steps", "0", "--output-every",
                                                    "0", "--cells", "1"])
    opts = bench_command.options_from_args(args)
    assert opts.solver_steps == 0 and opts.output_every == 0 and opts.cells == (1,)


# --- 4. an empty parameter file -----------------------------------------------------------------

@pytest.mark.parametrize("text", ["", "# a comment only\n\n"])
def test_empty_parameter_file(text, mpi_tmp_path, capsys, monkeypatch):
    path = shared_file(mpi_tmp_path / "empty.toml", text)
    with pytest.raises(ParameterError) as exc:
        ClotParameters.from_toml(path)
    message = str(exc.value)
    assert str(path) in message and "no parameters" in message
    assert 'preset = "low" | "middle" | "high"' in message and "NAME = VALUE" in message
    # the same through the command line, for both commands that read --from
    code, out, err = run_cli(["params", "--from", str(path)], capsys)
    assert code == EXIT_BAD_INPUT and out == ""
    assert str(path) in err and "no parameters" in err
    import clot_fenicsx.material_point as mp

    monkeypatch.setattr(mp, "run_uniaxial", must_not_run)
    code, _, err = run_cli(["material-point", "--from", str(path), "--stretch-rate", "0.01",
                            "--stretch-max", "1.1"], capsys)
    assert code == EXIT_BAD_INPUT and str(path) in err and "no parameters" in err


def test_parameter_file_with_preset_only_is_accepted():
    from clot_fenicsx.parameters import preset

    assert ClotParameters.from_toml_string('preset = "high"\n') == preset("high")


# --- 5. --out FILE: an existing file is kept unless --overwrite; checked before computing ---------

MATERIAL_POINT = ["material-point", "--stretch-rate", "0.01", "--stretch-max", "1.05",
                  "--steps", "2"]


def test_params_out_exists_refused(mpi_tmp_path, capsys):
    out = shared_file(mpi_tmp_path / "p.toml", "b_S = 2.5\n")
    code, stdout, err = run_cli(["params", "--out", str(out)], capsys)
    assert code == EXIT_BAD_INPUT and stdout == ""  # nothing printed, the file unchanged
    assert out.read_text() == "b_S = 2.5\n"
    assert err.strip() == f"clot-fenicsx params: --out {out} exists; use --overwrite to " \
                          "replace it, or another name"


@pytest.mark.skip_in_parallel
def test_params_out_overwrite(tmp_path, capsys):
    out = tmp_path / "p.toml"
    out.write_text("b_S = 2.5\n")
    code, stdout, err = run_cli(["params", "--preset", "low", "--out", str(out),
                                 "--overwrite"], capsys)
    assert code == 0, err
    assert f"# written to {out}" in stdout
    assert tomllib.loads(out.read_text())["n_fib"] == 0.15


def test_params_out_folder_missing(mpi_tmp_path, capsys):
    out = mpi_tmp_path / "no-such-folder" / "p.toml"
    code, _, err = run_cli(["params", "--out", str(out)], capsys)
    assert code == EXIT_BAD_INPUT and not out.parent.exists()
    assert "--out" in err and str(out) in err and "does not exist" in err


@pytest.mark.parametrize("option", ["--out", "--plot"])
def test_material_point_out_exists_refused(option, mpi_tmp_path, capsys, monkeypatch):
    import clot_fenicsx.material_point as mp

    monkeypatch.setattr(mp, "run_uniaxial", must_not_run)
    path = shared_file(mpi_tmp_path / "u.csv", "keep\n")
    code, stdout, err = run_cli([*MATERIAL_POINT, option, str(path)], capsys)
    assert code == EXIT_BAD_INPUT and stdout == ""
    assert path.read_text() == "keep\n"
    assert_one_line(err, f"clot-fenicsx material-point: {option} {path} exists",
                    "--overwrite")


@pytest.mark.parametrize("option", ["--out", "--plot"])
def test_material_point_unwritable_checked_before_computing(option, mpi_tmp_path, capsys,
                                                           monkeypatch):
    import clot_fenicsx.material_point as mp

    monkeypatch.setattr(mp, "run_uniaxial", must_not_run)
    cases = [(mpi_tmp_path / "missing" / "u.csv", "does not exist"),
             (mpi_tmp_path, "is a folder")]
    for path, why in cases:
        code, _, err = run_cli([*MATERIAL_POINT, option, str(path)], capsys)
        assert code == EXIT_BAD_INPUT
        assert_one_line(err, f"{option} {path}", why)


@pytest.mark.skip_in_parallel
def test_material_point_overwrite(tmp_path, capsys):
    out = tmp_path / "u.csv"
    out.write_text("old\n")
    code, stdout, err = run_cli([*MATERIAL_POINT, "--out", str(out), "--overwrite"], capsys)
    assert code == 0, err
    assert out.read_text().splitlines()[0].startswith("t,lam,")
    assert len(out.read_text().splitlines()) == 4  # header + 3 states (2 steps)


# --- item 8: one version, license, citation -----------------------------------------------------

def test_citation_version_is_package_version():
    text = (REPO / "CITATION.cff").read_text(encoding="utf-8")
    versions = re.findall(r"^version:\s*['\"]?([^'\"\s]+)", text, flags=re.MULTILINE)
    assert versions == [clot_fenicsx.__version__]
    assert re.search(r"^cff-version:\s*1\.2\.0\s*$", text, flags=re.MULTILINE)
    assert re.search(r"^license:\s*MIT\s*$", text, flags=re.MULTILINE)
    assert re.search(r"^preferred-citation:\s*\n\s+type:\s*article\s*$", text,
                     flags=re.MULTILINE)


def test_version_defined_once():
    project = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    assert "version" not in project["project"]
    assert "version" in project["project"]["dynamic"]
    assert project["tool"]["setuptools"]["dynamic"]["version"] == {
        "attr": "clot_fenicsx.__version__"}
    assert project["project"]["license"] == {"text": "MIT"}
    assert "MIT License" in (REPO / "LICENSE").read_text(encoding="utf-8")


def test_version_option(capsys):
    code, out, _ = run_cli(["--version"], capsys)
    assert code == 0 and out.strip() == f"clot-fenicsx {clot_fenicsx.__version__}"


# --- demo --crack-h-min --------------------------------------------------------------------------

def test_demo_crack_h_min_is_checked_before_anything_runs(mpi_tmp_path, capsys, monkeypatch):
    """``--crack-h-min``: only for the cracked specimens, a size > 0, not above the mesh's
    h_max; each wrong value is one line naming it and what would be right, exit code 2."""
    import clot_fenicsx.studies as studies
    from clot_fenicsx.studies.common import Study

    monkeypatch.setattr(Study, "crack_h_min", None)  # restored after the test
    monkeypatch.setattr(studies, "run_demo", must_not_run)
    out = str(mpi_tmp_path / "r")
    for argv, fragments in (
            (["plate-hole", "--crack-h-min", "0.1"], ("applies to the cracked", "not plate-hole")),
            (["sent-fibrin", "--crack-h-min", "-1"], ("--crack-h-min -1", "> 0 (mm)")),
            (["mixed-mode", "--crack-h-min", "nan"], ("--crack-h-min nan", "> 0 (mm)")),
            (["sent-fibrin", "--quick", "--crack-h-min", "5"], ("h_max = 3 mm", "at most 3")),
            (["regularization", "--crack-h-min", "1.5"], ("h_max = 1 mm", "paper"))):
        code, _, err = run_cli(["demo", *argv, "--out", out], capsys)
        assert code == EXIT_BAD_INPUT, (argv, err)
        assert_one_line(err, "clot-fenicsx demo:", *fragments)
    assert Study.crack_h_min is None


def test_demo_crack_h_min_reaches_the_specimen_mesh(mpi_tmp_path, capsys, monkeypatch):
    """A valid ``--crack-h-min`` becomes the crack-path size of every case's mesh of the
    cracked-specimen demos (single- and double-edge settings), and nothing else of them."""
    import clot_fenicsx.studies as studies
    from clot_fenicsx.studies import mixed_mode, sent
    from clot_fenicsx.studies.common import Study

    monkeypatch.setattr(Study, "crack_h_min", None)  # restored after the test
    seen = []

    def fake_run_demo(name, **kwargs):
        seen.append((name, Study.crack_h_min))
        return {"wall_time_s": 0.0, "ranks": WORLD.size, "claims": [], "cases": {}}

    monkeypatch.setattr(studies, "run_demo", fake_run_demo)
    code, _, err = run_cli(["demo", "sent-fibrin", "--quick", "--crack-h-min", "0.3", "--out",
                            str(mpi_tmp_path / "r")], capsys)
    assert code == 0, err
    assert seen == [("sent-fibrin", 0.3)]
    plain = dict(sent.QUICK)
    cfg = sent.settings(True)
    assert cfg["mesh"] == {**plain["mesh"], "h_min": 0.3}
    assert {k: v for k, v in cfg.items() if k != "mesh"} == {
        k: v for k, v in plain.items() if k != "mesh"}
    assert sent.QUICK["mesh"]["h_min"] == 0.4  # the module's settings are not changed
    assert mixed_mode.settings(False)["mesh"] == {"h_min": 0.3}
    specimen = sent._specimen(cfg)(WORLD)
    assert specimen.sizes.h_min == 0.3 and specimen.sizes.h_max == 3.0
    coarse = sent._specimen(dict(plain))(WORLD)
    assert specimen.num_cells_global() > coarse.num_cells_global()
    Study.crack_h_min = None
    assert sent.settings(True)["mesh"] == plain["mesh"]
