#!/usr/bin/env bash
# The installed tree on its own: `cmake --install BUILD` into a temporary prefix P, then, with
# the source and build trees out of sight, `P/bin/vifault --version`, `simulate` (0.5 s),
# `campaign P/share/vifault/campaigns/quick.json` and `report` from another folder; the report
# page must exist. Cleans up after itself.
#
#   scripts/test_install.sh BUILD [--move-build]
#
# The trees are hidden by mounting empty folders over them in a private mount namespace
# (unshare: user namespaces), so the test may run while other tests use the build (CTest
# entry `install`). Without user namespaces, --move-build moves BUILD away for the checks and
# back afterwards (only where nothing else uses it); without either the checks run with the
# trees in place and the script exits 77 (skipped) when they pass.
set -euo pipefail

die() { echo "test_install: error: $*" >&2; exit 2; }
[[ $# -ge 1 && $# -le 2 ]] || die "usage: scripts/test_install.sh BUILD [--move-build]"
move_build=0
if [[ $# -eq 2 ]]; then
  [[ $2 == --move-build ]] || die "unknown option '$2'"
  move_build=1
fi
[[ -f $1/CMakeCache.txt ]] || die "$1: not a CMake build folder (no CMakeCache.txt)"
build=$(cd "$1" && pwd -P)
src=$(sed -n 's/^CMAKE_HOME_DIRECTORY:INTERNAL=//p' "$build/CMakeCache.txt")
[[ -d $src ]] || die "$build: its source folder '$src' is missing"
src=$(cd "$src" && pwd -P)

t0=$(date +%s%N)
tmp=$(mktemp -d "${TMPDIR:-/tmp}/vifault-install.XXXXXX")
tmp=$(cd "$tmp" && pwd -P)
moved=""
cleanup() {
  if [[ -n $moved ]]; then mv "$moved" "$build"; fi
  rm -rf "$tmp"
}
trap cleanup EXIT
case "$tmp/" in
  "$src"/* | "$build"/*) die "$tmp: the temporary folder must lie outside $src and $build" ;;
esac

prefix=$tmp/prefix
cmake --install "$build" --prefix "$prefix" >"$tmp/install.log" ||
  { cat "$tmp/install.log" >&2; die "cmake --install failed"; }
for f in bin/vifault share/vifault/scripts/report.py share/vifault/configs/simulate_default.json \
  share/vifault/campaigns/quick.json share/vifault/plans/camera_drop.json \
  share/vifault/data/paper/table1.json share/vifault/scenes/industrial_room/scene.json \
  share/doc/vifault/LICENSE share/doc/vifault/CITATION.cff; do
  [[ -e $prefix/$f ]] || die "the install has no $f"
done

# The checks, run from a folder of their own. Arguments: prefix, temporary folder.
checks='
set -euo pipefail
prefix=$1 tmp=$2
export VIFAULT_CACHE=$tmp/cache MPLCONFIGDIR=$tmp/mpl
unset VIFAULT_HOME
mkdir -p "$tmp/elsewhere" && cd "$tmp/elsewhere"
"$prefix/bin/vifault" --version
# Half a second with images: renders the installed industrial room.
"$prefix/bin/vifault" simulate --duration 0.5 --out "$tmp/sim" >"$tmp/sim.log" 2>&1 ||
  { cat "$tmp/sim.log" >&2; exit 1; }
ls "$tmp/sim/mav0/cam1/data/"*.png >/dev/null || { echo "simulate wrote no images" >&2; exit 1; }
"$prefix/bin/vifault" campaign "$prefix/share/vifault/campaigns/quick.json" --out "$tmp/q" \
  --cache "$tmp/cache" >"$tmp/campaign.log" 2>&1 || { cat "$tmp/campaign.log" >&2; exit 1; }
"$prefix/bin/vifault" report "$tmp/q" >"$tmp/report.log" 2>&1 ||
  { cat "$tmp/report.log" >&2; exit 1; }
[[ -s $tmp/q/report/index.html ]] || { echo "the report wrote no report/index.html" >&2; exit 1; }
'

# A sanitizer build's suppression files (e.g. LSAN_OPTIONS=suppressions=tests/lsan.supp) lie in
# the trees about to be hidden: the checks read copies.
for var in ASAN_OPTIONS LSAN_OPTIONS UBSAN_OPTIONS; do
  [[ -n ${!var:-} ]] || continue
  opts=""
  IFS=: read -ra parts <<<"${!var}"
  for part in "${parts[@]}"; do
    if [[ $part == suppressions=* && -f ${part#suppressions=} ]]; then
      cp "${part#suppressions=}" "$tmp/$var.supp"
      part=suppressions=$tmp/$var.supp
    fi
    opts+=${opts:+:}$part
  done
  export "$var=$opts"
done

hidden=no
if unshare --user --map-root-user --mount true 2>/dev/null; then
  # Empty folders over the build and the source tree, in this namespace only.
  unshare --user --map-root-user --mount bash -c '
    set -e
    mount -t tmpfs -o size=1m vifault-hidden "$1"
    [[ -d $2 ]] && mount -t tmpfs -o size=1m vifault-hidden "$2"
    shift 2
    exec bash -c "$@"' hide "$build" "$src" "$checks" checks "$prefix" "$tmp"
  hidden=yes
elif [[ $move_build == 1 ]]; then
  moved=$build.moved-$$
  mv "$build" "$moved"
  bash -c "$checks" checks "$prefix" "$tmp"
  mv "$moved" "$build"
  moved=""
  hidden="build folder moved away"
else
  bash -c "$checks" checks "$prefix" "$tmp"
fi
ms=$((($(date +%s%N) - t0) / 1000000))
printf 'test_install: ok in %d.%01d s (source and build trees hidden: %s)\n' \
  $((ms / 1000)) $((ms % 1000 / 100)) "$hidden"
if [[ $hidden == no ]]; then
  echo "test_install: could not hide the trees (no user namespaces; see --move-build): skipped" >&2
  exit 77
fi
