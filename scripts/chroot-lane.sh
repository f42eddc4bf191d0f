#!/usr/bin/env bash
# The second CI lane: the README's two commands inside a chroot of the *other* Debian release.
#
#   sudo bash scripts/chroot-lane.sh [--release 12|13] [--build-only] [pytest args...]
#
# On a Debian 12 host the lane is Debian 13 (trixie, dolfinx 0.9) and on a Debian 13 host
# Debian 12 (bookworm, dolfinx 0.5.2); --release picks one explicitly.
#
# * The chroot lives in $CLOT_FENICSX_CHROOT_CACHE (default /var/cache/clot-fenicsx)/debian-N
#   and is kept between runs. It is (re)built with debootstrap (installed if missing) plus the
#   Debian packages that scripts/setup.sh installs for that release, whenever that package
#   list (or this script's build recipe) changes: the key is stored beside the chroot.
# * /proc, /sys, /dev, /dev/pts and /dev/shm are bind-mounted while the lane runs; a trap
#   unmounts them on every exit path (success, failure, Ctrl-C, kill).
# * The host's network settings for the package clients are copied in: /etc/resolv.conf,
#   /etc/pip.conf and the CA bundle /etc/ssl/certs/ca-certificates.crt.
# * A clean checkout of HEAD (git archive: no .venv, no .jit-cache, no uncommitted change) is
#   unpacked to /work/clot-fenicsx inside, and `bash scripts/setup.sh && bash scripts/test.sh`
#   runs there with a minimal environment (no host variable naming a host path leaks in;
#   CLOT_FENICSX_QUICK_DEMOS, the quick demos whose tests run, and CLOT_FENICSX_CI_LANE, the
#   CI lane whose share of the heavy tests runs, are passed through).
# * Cross-version records (tests/cross_version.py): the host's .cross-version/*.json are
#   copied in before the tests (so the lane compares its numbers with the host's) and the
#   lane's record is copied back to the host's .cross-version/ afterwards.
#
# Needs root (debootstrap, chroot, mount). Exit status: that of the lane's commands.
set -euo pipefail

cd "$(dirname "${BASH_SOURCE[0]}")/.."
ROOT=$PWD
CACHE=${CLOT_FENICSX_CHROOT_CACHE:-/var/cache/clot-fenicsx}
MIRROR=${CLOT_FENICSX_DEBIAN_MIRROR:-http://deb.debian.org/debian}
# build recipe version: bump when the way the chroot is made changes
RECIPE=1

say() { printf '[chroot-lane] %s\n' "$*"; }
die() { printf '[chroot-lane] ERROR: %s\n' "$*" >&2; exit 1; }

RELEASE=""
BUILD_ONLY=0
PYTEST_ARGS=()
while [ $# -gt 0 ]; do
  case $1 in
    --release) RELEASE=${2:-}; shift 2 ;;
    --release=*) RELEASE=${1#*=}; shift ;;
    --build-only) BUILD_ONLY=1; shift ;;
    -h|--help) sed -n '2,25p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) PYTEST_ARGS+=("$1"); shift ;;
  esac
done

[ "$(id -u)" -eq 0 ] || die "needs root (debootstrap, chroot, mount): sudo bash scripts/chroot-lane.sh"
command -v git >/dev/null || die "git is needed to export a clean checkout"
git -C "$ROOT" rev-parse HEAD >/dev/null 2>&1 || die "$ROOT is not a git checkout"

host_release=$(. /etc/os-release && printf '%s' "${VERSION_ID:-}")
if [ -z "$RELEASE" ]; then
  case $host_release in
    12) RELEASE=13 ;;
    13) RELEASE=12 ;;
    *) die "host is Debian '${host_release}': pass --release 12 or --release 13" ;;
  esac
fi
case $RELEASE in
  12) SUITE=bookworm ;;
  13) SUITE=trixie ;;
  *) die "--release $RELEASE: allowed 12 or 13" ;;
esac

DIR=$CACHE/debian-$RELEASE
KEYFILE=$CACHE/debian-$RELEASE.key
SRC=/work/clot-fenicsx

# --- the chroot ----------------------------------------------------------------------------------
# the lane's packages: what setup.sh installs on that release, plus git and the CA store
mapfile -t PACKAGES < <(bash "$ROOT/scripts/setup.sh" --print-packages "$RELEASE")
[ ${#PACKAGES[@]} -gt 0 ] || die "scripts/setup.sh gave no package list for Debian $RELEASE"
PACKAGES+=(ca-certificates git)
key=$(printf '%s\n' "recipe $RECIPE" "$SUITE" "$MIRROR" "${PACKAGES[@]}" | sha256sum | cut -d' ' -f1)

MOUNTS=(proc sys dev dev/pts dev/shm)
mounted=()
unmount_all() {
  local i m
  for ((i = ${#mounted[@]} - 1; i >= 0; i--)); do
    m=${mounted[i]}
    umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || say "could not unmount $m"
  done
  mounted=()
}
on_exit() {
  local rc=$?
  unmount_all
  exit $rc
}
trap on_exit EXIT
trap 'exit 130' INT
trap 'exit 143' TERM HUP

mount_all() {  # mount_all ROOTFS
  local m
  for m in "${MOUNTS[@]}"; do
    mkdir -p "$1/$m"
    mountpoint -q "$1/$m" && continue
    mount --bind "/$m" "$1/$m"
    mounted+=("$1/$m")
  done
}

# safe_rm DIR: rm -rf that never follows a bind mount into the host (a killed earlier run may
# have left /proc, /dev, ... mounted inside): unmount what is below DIR, refuse if anything stays
safe_rm() {
  local dir m
  dir=$(readlink -m "$1")
  [ -e "$dir" ] || return 0
  for m in $(awk -v d="$dir/" 'index($2 "/", d) == 1 {print $2}' /proc/mounts | sort -r); do
    umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || true
  done
  if awk -v d="$dir/" 'index($2 "/", d) == 1 {found = 1} END {exit !found}' /proc/mounts; then
    die "$dir still has mounts below it: not removing it"
  fi
  rm -rf --one-file-system "$dir"
}

copy_network() {  # copy_network ROOTFS: the host's settings for apt and pip
  local f
  for f in /etc/resolv.conf /etc/pip.conf /etc/ssl/certs/ca-certificates.crt; do
    [ -e "$f" ] || continue
    mkdir -p "$1$(dirname "$f")"
    rm -f "$1$f"  # may be a symlink into the chroot's own tree
    cp -L "$f" "$1$f"
  done
}

in_chroot() {  # in_chroot ROOTFS COMMAND: run a bash command with a minimal environment
  local rootfs=$1
  shift
  chroot "$rootfs" /usr/bin/env -i \
    PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin HOME=/root LANG=C.UTF-8 \
    TERM="${TERM:-dumb}" CI="${CI:-}" DEBIAN_FRONTEND=noninteractive \
    CLOT_FENICSX_QUICK_DEMOS="${CLOT_FENICSX_QUICK_DEMOS:-}" \
    CLOT_FENICSX_CI_LANE="${CLOT_FENICSX_CI_LANE:-}" \
    /bin/bash -c "$*"
}

build_chroot() {
  local new=$DIR.new start=$SECONDS
  if ! command -v debootstrap >/dev/null; then
    say "installing debootstrap"
    DEBIAN_FRONTEND=noninteractive apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends debootstrap >/dev/null
  fi
  [ -x "/usr/share/debootstrap/scripts/$SUITE" ] || [ -e "/usr/share/debootstrap/scripts/$SUITE" ] \
    || die "this debootstrap does not know '$SUITE' (update the debootstrap package)"
  safe_rm "$new"
  mkdir -p "$CACHE"
  local log=$CACHE/debian-$RELEASE.build.log
  say "building Debian $RELEASE ($SUITE) chroot in $DIR (log: $log)"
  debootstrap --variant=minbase "$SUITE" "$new" "$MIRROR" >"$log" 2>&1 \
    || { tail -n 20 "$log" >&2; die "debootstrap failed (log: $log)"; }
  say "debootstrap: $((SECONDS - start)) s; installing ${#PACKAGES[@]} packages"
  mount_all "$new"
  copy_network "$new"
  in_chroot "$new" "apt-get update -qq && apt-get install -y -qq --no-install-recommends ${PACKAGES[*]}" \
    >>"$log" 2>&1 || { tail -n 30 "$log" >&2; die "apt-get install in the chroot failed (log: $log)"; }
  in_chroot "$new" "apt-get clean"
  unmount_all
  safe_rm "$DIR"
  mv "$new" "$DIR"
  printf '%s\n' "$key" >"$KEYFILE"
  say "chroot ready: $((SECONDS - start)) s"
}

if [ -d "$DIR" ] && [ -f "$KEYFILE" ] && [ "$(cat "$KEYFILE")" = "$key" ]; then
  say "Debian $RELEASE ($SUITE) chroot: $DIR (kept; package list unchanged)"
else
  [ -d "$DIR" ] && say "package list or recipe changed: rebuilding $DIR"
  build_chroot
fi
[ $BUILD_ONLY -eq 1 ] && exit 0

# --- the lane ------------------------------------------------------------------------------------
mount_all "$DIR"
copy_network "$DIR"
if [ -n "$(git -C "$ROOT" status --porcelain --untracked-files=no)" ]; then
  say "note: uncommitted changes in $ROOT are not part of the lane (it tests HEAD)"
fi
safe_rm "$DIR$SRC"
mkdir -p "$DIR$SRC"
git -C "$ROOT" archive --format=tar HEAD | tar -x -C "$DIR$SRC"
say "checkout of $(git -C "$ROOT" rev-parse --short HEAD) in $DIR$SRC"
if compgen -G "$ROOT/.cross-version/*.json" >/dev/null; then
  mkdir -p "$DIR$SRC/.cross-version"
  cp "$ROOT"/.cross-version/*.json "$DIR$SRC/.cross-version/"
fi

args=""
for a in "${PYTEST_ARGS[@]}"; do args+=" $(printf '%q' "$a")"; done
rc=0
start=$SECONDS
in_chroot "$DIR" "cd $SRC && bash scripts/setup.sh && bash scripts/test.sh$args" || rc=$?
say "lane Debian $RELEASE: exit $rc after $((SECONDS - start)) s"

# the lane's cross-version record back to the host
if compgen -G "$DIR$SRC/.cross-version/*.json" >/dev/null; then
  mkdir -p "$ROOT/.cross-version"
  for f in "$DIR$SRC"/.cross-version/*.json; do
    [ -e "$ROOT/.cross-version/$(basename "$f")" ] && cmp -s "$f" "$ROOT/.cross-version/$(basename "$f")" && continue
    cp "$f" "$ROOT/.cross-version/"
  done
  if [ -n "${SUDO_USER:-}" ] && [ "$SUDO_USER" != root ]; then
    chown -R "$SUDO_USER:$(id -gn "$SUDO_USER")" "$ROOT/.cross-version"
  fi
fi
exit $rc
