#!/usr/bin/env bash
# The Dockerfile's runtime stage installs what container/runtime-packages.sh
# says the built binaries load: that list must name the runtime libraries
# (Embree, Assimp, OpenCV, curl, SQLite, Python's), never a -dev package or
# the toolchain, and the script must refuse a file no package owns.
#   runtime_packages_test.sh SOURCE_DIR BINARY [MODULE.so]
set -euo pipefail
src=$1
shift
list=$(bash "$src/container/runtime-packages.sh" "$@")
echo "$list"
fail() { echo "runtime_packages_test: $*" >&2; exit 1; }
for want in libembree3-3 libassimp5 libcurl4 libsqlite3-0 libzstd1 libc6; do
  grep -qx "$want" <<<"$list" || fail "the list lacks $want"
done
grep -q -- '-dev$' <<<"$list" && fail "a -dev package is listed: $(grep -- '-dev$' <<<"$list")"
grep -Eqx 'g\+\+.*|gcc.*|cmake|ninja-build' <<<"$list" && fail "the toolchain is listed"
grep -q '^libopencv-imgcodecs' <<<"$list" || fail "the list lacks OpenCV's imgcodecs"
# A library that no package owns is an error, not a silent omission.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cp "$(ldd "$1" | awk '/libzstd/ { print $3 }')" "$tmp/libzstd.so.1"
if LD_LIBRARY_PATH=$tmp bash "$src/container/runtime-packages.sh" "$1" 2>"$tmp/err"; then
  fail "a library outside every package was not refused"
fi
grep -q "no package owns $tmp/libzstd.so.1" "$tmp/err" || fail "the refusal does not name the file: $(cat "$tmp/err")"
echo "runtime packages: ok"
