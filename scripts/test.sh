#!/usr/bin/env bash
# THE test command of clot-fenicsx:  bash scripts/test.sh [pytest args...]
#
# Runs the suite twice with the venv made by scripts/setup.sh: serially, then under
# `mpirun -n 2` on the tests not marked skip_in_parallel. Extra arguments go to both pytest
# runs (e.g. `bash scripts/test.sh -k compat`). Fails if either run fails or collects nothing.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$PWD
PY=$ROOT/.venv/bin/python
[ -x "$PY" ] || { echo "[test] no .venv: run 'bash scripts/setup.sh' first" >&2; exit 1; }

export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# One FFCx JIT cache, in the repo, shared by both runs and every rank (clot_fenicsx/jit.py).
export CLOT_FENICSX_JIT_CACHE=${CLOT_FENICSX_JIT_CACHE:-$ROOT/.jit-cache}
# Headless pyvista through EGL, without the X-window warning.
export VTK_DEFAULT_OPENGL_WINDOW=${VTK_DEFAULT_OPENGL_WINDOW:-vtkEGLRenderWindow}
# One thread per MPI rank: 2 ranks on 2 cores.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
export PYTHONDONTWRITEBYTECODE=1

status=0
run() {  # run <label> <command...>: pytest's exit 5 (no tests collected) counts as failure
  local label=$1 rc=0
  shift
  echo "[test] ===== $label: $* ====="
  "$@" || rc=$?
  case $rc in
    0) echo "[test] $label: passed" ;;
    5) echo "[test] $label: FAILED (no tests collected)" >&2; status=1 ;;
    *) echo "[test] $label: FAILED (exit code $rc)" >&2; status=1 ;;
  esac
}

# Ranks write to pipes that mpirun forwards: choose colour from our own stdout instead.
if [ -t 1 ]; then color=--color=yes; else color=--color=no; fi
# A rank stuck in a collective would hang the run forever: abort the MPI run after this long.
mpi_timeout=${CLOT_FENICSX_MPI_TEST_TIMEOUT:-1800}

# --durations: the slowest tests of each run in the log, so that CI time can be attributed
run "serial" "$PY" -m pytest tests --durations=20 "$@"
# yield_when_idle: a rank waiting in a collective gives its core back (~25 % faster when the
# machine is busy; tests/conftest.py gathers every test phase over the ranks).
run "mpirun -n 2" mpirun -n 2 --oversubscribe --timeout "$mpi_timeout" --mca mpi_yield_when_idle 1 \
  -x OMPI_ALLOW_RUN_AS_ROOT -x OMPI_ALLOW_RUN_AS_ROOT_CONFIRM -x CLOT_FENICSX_JIT_CACHE \
  -x VTK_DEFAULT_OPENGL_WINDOW -x OMP_NUM_THREADS -x OPENBLAS_NUM_THREADS \
  -x PYTHONDONTWRITEBYTECODE \
  "$PY" -m pytest tests "$color" --durations=20 -m "not skip_in_parallel" "$@"

if [ $status -eq 0 ]; then
  echo "[test] all runs passed"
else
  echo "[test] FAILED" >&2
fi
exit $status
