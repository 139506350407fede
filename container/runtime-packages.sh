#!/usr/bin/env bash
# The Debian packages whose shared libraries the given binaries load: what a
# runtime image must install to run what a build image built (the
# Dockerfile's second stage installs exactly these, plus Python and numpy).
# A library no package owns is an error (it would be missing at run time).
#
#   container/runtime-packages.sh build/agnav build/python/agnav/_agnav*.so
set -euo pipefail
[ $# -gt 0 ] || { echo "runtime-packages: give the binaries to look at" >&2; exit 2; }

libs=$(ldd "$@" | awk '$2 == "=>" && $3 ~ /^\// { print $3 }' | sort -u)

# ldd may name a library by its /lib path where dpkg recorded /usr/lib, or
# the other way round (Debian 12 merges /usr), or by a symlink: each library
# is looked for under all three names, in one pass over dpkg's file lists.
declare -A names
for lib in $libs; do
  case "$lib" in /usr/*) alt=${lib#/usr} ;; *) alt=/usr$lib ;; esac
  names[$lib]="$lib $alt $(readlink -f "$lib")"
done
declare -A owner
# grep prints FILE:PATH, and a list's name has a colon of its own
# (/var/lib/dpkg/info/libc6:amd64.list).
while read -r line; do
  pkg=$(basename "${line%%.list:*}")
  owner[${line#*.list:}]=${pkg%%:*}
done < <(printf '%s\n' ${names[@]} | sort -u | grep -HxF -f - /var/lib/dpkg/info/*.list || true)

status=0
{
for lib in $libs; do
  found=""
  for name in ${names[$lib]}; do
    if [ -n "${owner[$name]:-}" ]; then found=${owner[$name]}; break; fi
  done
  if [ -z "$found" ]; then
    echo "runtime-packages: no package owns $lib" >&2
    status=1
  else
    echo "$found"
  fi
done
exit "$status"
} | sort -u
