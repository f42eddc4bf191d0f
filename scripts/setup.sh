#!/usr/bin/env bash
# THE set-up command of clot-fenicsx:  bash scripts/setup.sh [--no-apt]   (from any directory)
#
# 1. Debian packages of the FEniCSx stack for the running release, read from /etc/os-release:
#    Debian 12 (bookworm): dolfinx 0.5.2, numpy 1.24; Debian 13 (trixie): dolfinx 0.9.0,
#    numpy 2.2. Skipped (no apt-get update) when dpkg already lists all of them. apt's output
#    goes to .setup-log/apt.log, with a one-line status every few seconds.
# 2. .venv made by Debian's /usr/bin/python3 with --system-site-packages, so numpy, mpi4py,
#    petsc4py and dolfinx come from Debian; a pip constraints file pins them (and every other
#    package of the stack) to the versions installed, i.e. to this release's.
# 3. pip install -e '.[test,plot]', skipped when pyproject.toml, this script and the
#    constraints are unchanged since the last successful run (stamp in .venv/).
# 4. A check that dolfinx and clot_fenicsx import, that the stack is the expected one for the
#    release, and that numpy is still the system's.
#
# --no-apt: no system change at all (no apt, no sudo). The venv is made over the first Python
#    that already imports dolfinx: $CLOT_FENICSX_PYTHON if set, else python3 on PATH, else
#    /usr/bin/python3 (e.g. a conda-forge fenics-dolfinx environment, or the dolfinx/dolfinx
#    Docker image). That Python's numpy, mpi4py, petsc4py and dolfinx are pinned as above.
#
# --apt-only: step 1 only (the Dockerfile installs the system packages before copying the source).
# --print-packages N: print the Debian packages of release N (12 or 13), one a line, and exit
#    (scripts/chroot-lane.sh builds its chroot from this list).
#
# Run with sudo, the .venv and logs are handed back to the invoking user ($SUDO_USER).
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$PWD
VENV=$ROOT/.venv
CONSTRAINTS=$VENV/constraints.txt
STAMP=$VENV/.setup-stamp
LOG_DIR=$ROOT/.setup-log

say() { printf '[setup] %s\n' "$*"; }
die() { printf '[setup] ERROR: %s\n' "$*" >&2; exit 1; }

NO_APT=0
APT_ONLY=0
PRINT_PACKAGES=""
while [ $# -gt 0 ]; do
  case $1 in
    --no-apt) NO_APT=1; shift ;;
    --apt-only) APT_ONLY=1; shift ;;
    --print-packages) PRINT_PACKAGES=${2:-}; [ -n "$PRINT_PACKAGES" ] || die "--print-packages needs a Debian release (12 or 13)"; shift 2 ;;
    -h|--help) sed -n '2,25p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown option '$1' (allowed: --no-apt, --apt-only, --print-packages RELEASE, --help)" ;;
  esac
done

# sudo bash scripts/setup.sh: whatever this run creates belongs to the user who called sudo
hand_back() {
  if [ "$(id -u)" -eq 0 ] && [ -n "${SUDO_USER:-}" ] && [ "$SUDO_USER" != root ]; then
    local group
    group=$(id -gn "$SUDO_USER")
    for d in "$VENV" "$LOG_DIR"; do
      [ -e "$d" ] && chown -R "$SUDO_USER:$group" "$d"
    done
  fi
  return 0
}
trap hand_back EXIT

# --- 1. Debian packages ------------------------------------------------------------------
# Package names per release (each checked with apt-cache policy on that release).
COMMON_PACKAGES=(
  python3-dolfinx python3-gmsh python3-petsc4py python3-mpi4py python3-venv python3-dev
  python3-scipy                # least squares of clot-fenicsx fit
  openmpi-bin                  # mpirun for scripts/test.sh
  libopenblas0-serial          # MUMPS factorization ~2.7x faster than reference BLAS
  # headless rendering with the pyvista/vtk wheels: the vtk 9.x wheel dlopens libEGL (EGL
  # window, VTK_DEFAULT_OPENGL_WINDOW=vtkEGLRenderWindow) or libOSMesa (vtkOSOpenGLRenderWindow);
  # checked with LD_DEBUG=libs: nothing else outside these packages' dependencies is loaded
  libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6
)
# Expected (dolfinx, numpy) major.minor of each release, checked in step 4.
declare -A DOLFINX_OF=([12]=0.5 [13]=0.9)
declare -A NUMPY_OF=([12]=1.24 [13]=2.2)

os_field() { (. /etc/os-release 2>/dev/null && eval "printf '%s' \"\${$1:-}\""); }

# apt_packages RELEASE: the package list of a Debian release (12 or 13), one a line
apt_packages() {
  case $1 in
    12|13) printf '%s\n' "${COMMON_PACKAGES[@]}" ;;
    *) return 1 ;;
  esac
}

# run_logged LOG CMD...: run CMD with its output in LOG, printing a status line every 5 s
run_logged() {
  local log=$1 pid rc=0 start=$SECONDS last
  shift
  "$@" >>"$log" 2>&1 &
  pid=$!
  while kill -0 "$pid" 2>/dev/null; do
    sleep 5 & wait $! || true
    kill -0 "$pid" 2>/dev/null || break
    last=$(tail -n 1 "$log" 2>/dev/null | tr -d '\r' | cut -c1-90)
    say "  ... $((SECONDS - start)) s: ${last:-working}"
  done
  wait "$pid" || rc=$?
  return $rc
}

[ $NO_APT -eq 1 ] && [ $APT_ONLY -eq 1 ] && die "--no-apt and --apt-only exclude each other"
if [ -n "$PRINT_PACKAGES" ]; then
  apt_packages "$PRINT_PACKAGES" || die "--print-packages $PRINT_PACKAGES: allowed 12 or 13"
  trap - EXIT
  exit 0
fi

RELEASE=""
if [ $NO_APT -eq 0 ]; then
  [ "$(os_field ID)" = debian ] || die "not a Debian system ($(os_field PRETTY_NAME)): use --no-apt over an existing FEniCSx Python"
  RELEASE=$(os_field VERSION_ID)
  apt_packages "$RELEASE" >/dev/null \
    || die "Debian $RELEASE ($(os_field VERSION_CODENAME)) is not supported (12 or 13); --no-apt skips the system packages"
  mapfile -t APT_PACKAGES < <(apt_packages "$RELEASE")
  missing=()
  for p in "${APT_PACKAGES[@]}"; do
    status=$(dpkg-query -W -f='${db:Status-Status}' "$p" 2>/dev/null || true)
    [ "$status" = "installed" ] || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    say "Debian $RELEASE packages: all ${#APT_PACKAGES[@]} installed"
  else
    SUDO=()
    if [ "$(id -u)" -ne 0 ]; then
      command -v sudo >/dev/null || die "need root or sudo to install: ${missing[*]}"
      SUDO=(sudo)
    fi
    mkdir -p "$LOG_DIR"
    log=$LOG_DIR/apt.log
    : >"$log"
    say "Debian $RELEASE: installing ${missing[*]} (log: $log)"
    export DEBIAN_FRONTEND=noninteractive
    run_logged "$log" "${SUDO[@]}" apt-get update \
      || { tail -n 20 "$log" >&2; die "apt-get update failed (log: $log)"; }
    run_logged "$log" "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive \
      apt-get install -y --no-install-recommends "${missing[@]}" \
      || { tail -n 30 "$log" >&2; die "apt-get install failed (log: $log)"; }
    say "Debian packages installed"
  fi
  PY=/usr/bin/python3          # never the python3 first on PATH: only this one sees dolfinx
  [ -x "$PY" ] || die "$PY not found"
  if [ $APT_ONLY -eq 1 ]; then say "done (--apt-only)"; exit 0; fi
else
  PY=""
  for cand in "${CLOT_FENICSX_PYTHON:-}" "$(command -v python3 || true)" /usr/bin/python3; do
    [ -n "$cand" ] && [ -x "$cand" ] || continue
    case $(readlink -f "$cand") in "$VENV"/*) continue ;; esac  # not our own venv
    if "$cand" -c 'import dolfinx' >/dev/null 2>&1; then PY=$cand; break; fi
  done
  [ -n "$PY" ] || die "--no-apt: no Python imports dolfinx (tried \$CLOT_FENICSX_PYTHON, python3 on PATH, /usr/bin/python3); activate the FEniCSx environment first"
  PY=$(command -v "$PY")
  say "--no-apt: using $PY (dolfinx $("$PY" -c 'import dolfinx; print(dolfinx.__version__)')); no system package is touched"
fi

# --- 2. virtual environment -----------------------------------------------------------------
if [ -x "$VENV/bin/python" ] && grep -qs 'include-system-site-packages = true' "$VENV/pyvenv.cfg" \
   && [ "$("$VENV/bin/python" -c 'import sys; print(sys.base_prefix)' 2>/dev/null)" \
        = "$("$PY" -c 'import sys; print(sys.base_prefix)')" ] \
   && [ "$("$VENV/bin/python" -c 'import sys; print(sys.version)' 2>/dev/null)" \
        = "$("$PY" -c 'import sys; print(sys.version)')" ]; then
  say ".venv: present"
else
  [ -e "$VENV" ] && { say ".venv is not a system-site-packages venv of $PY: recreating"; rm -rf "$VENV"; }
  say "creating .venv ($PY -m venv --system-site-packages)"
  "$PY" -m venv --system-site-packages "$VENV"
fi

# Pin every package of the FEniCSx stack at the version the base Python has (Debian's, or the
# existing environment's), so that no dependency resolution can shadow it with a PyPI wheel.
new_constraints=$("$PY" - <<'PYEOF'
import importlib.metadata as md
import numpy  # fails loudly if numpy is missing
assert numpy.__version__ == md.version("numpy")
pinned = ["numpy", "scipy", "mpi4py", "petsc4py", "slepc4py", "cffi", "pycparser",
          "fenics-ufl", "fenics-ffcx", "fenics-basix", "fenics-dolfinx"]
print("# Generated by scripts/setup.sh: versions of the base Python's packages (do not edit).")
for name in pinned:
    try:
        print(f"{name}=={md.version(name)}")
    except md.PackageNotFoundError:
        pass
PYEOF
)
if [ ! -f "$CONSTRAINTS" ] || [ "$(cat "$CONSTRAINTS")" != "$new_constraints" ]; then
  printf '%s\n' "$new_constraints" > "$CONSTRAINTS"
fi

# --- 3. editable install ---------------------------------------------------------------------
stamp=$(cat pyproject.toml scripts/setup.sh "$CONSTRAINTS" | sha256sum | cut -d' ' -f1)
if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$stamp" ]; then
  say "pip install: up to date (stamp unchanged)"
else
  say "pip install -e '.[test,plot]' (constrained to numpy $(grep '^numpy==' "$CONSTRAINTS" | cut -d= -f3))"
  rm -f "$STAMP"
  log=$VENV/pip-install.log
  : >"$log"
  if ! run_logged "$log" env PIP_DISABLE_PIP_VERSION_CHECK=1 "$VENV/bin/python" -m pip install \
       --no-input -c "$CONSTRAINTS" -e '.[test,plot]'; then
    tail -n 40 "$log" >&2
    die "pip install failed (full log: $log)"
  fi
  printf '%s\n' "$stamp" > "$STAMP"
fi

# --- 4. check ----------------------------------------------------------------------------------
CLOT_EXPECT_DOLFINX=${RELEASE:+${DOLFINX_OF[$RELEASE]}} CLOT_EXPECT_NUMPY=${RELEASE:+${NUMPY_OF[$RELEASE]}} \
"$VENV/bin/python" - <<'PYEOF' || die "the environment check failed (see above)"
import os
import sys

import dolfinx
import mpi4py
import numpy
import petsc4py

import clot_fenicsx

for mod in (numpy, mpi4py, petsc4py, dolfinx):
    if mod.__file__.startswith(sys.prefix + os.sep):
        sys.exit(f"{mod.__name__} is imported from the venv ({mod.__file__}), not from the "
                 "base Python's packages")
for name, mod in (("DOLFINX", dolfinx), ("NUMPY", numpy)):
    expected = os.environ.get(f"CLOT_EXPECT_{name}")
    if expected and not mod.__version__.startswith(expected + "."):
        sys.exit(f"{mod.__name__} {mod.__version__} is not this Debian release's {expected}.x")
print(f"[setup] OK: clot_fenicsx {clot_fenicsx.__version__}, dolfinx {dolfinx.__version__}, "
      f"numpy {numpy.__version__} ({os.path.dirname(os.path.dirname(numpy.__file__))}), "
      f"python {sys.version.split()[0]}")
PYEOF
say "done. Test command: bash scripts/test.sh"
