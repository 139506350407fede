#!/bin/sh
# Where a build's and a test run's time went, so the next change can see
# what it costs: the slowest translation units of the last build (from
# ninja's .ninja_log: each step's start and end, milliseconds) and the
# slowest tests of the last ctest run (from its CTestCostData.txt: each
# test's average time).
#
#   tools/build_times.sh [BUILD_DIR] [N]     (defaults: build, 10)
#
# A step built more than once counts its latest build only (ninja appends
# each build; later lines win), and steps the build no longer has (a file
# that moved) are left out. Sums are CPU-seconds of compile steps, not wall
# time: with -j2 two steps run at once. Which headers the compile time goes
# to: tools/header_times.py (clang's -ftime-trace over the whole build).
set -eu
dir=${1:-build}
n=${2:-10}
log="$dir/.ninja_log"
cost="$dir/Testing/Temporary/CTestCostData.txt"
if [ ! -f "$log" ]; then
  echo "build_times: $log not found: build first (container/build.sh)" >&2
  exit 1
fi
steps=$(mktemp)
# The build's targets now (ninja -t targets), so moved files' old steps drop out.
targets=$(mktemp)
trap 'rm -f "$steps" "$targets"' EXIT
ninja -C "$dir" -t targets all 2>/dev/null | sed 's/: [a-zA-Z_]*$//' >"$targets" || :
awk -F '\t' 'FILENAME == ARGV[1] { known[$0] = 1; next }
  !/^#/ && NF >= 4 { t[$4] = ($2 - $1) / 1000.0 }
  END { for (k in t) if (length(known) == 0 || (k in known)) printf "%.1f\t%s\n", t[k], k }' \
  "$targets" "$log" | sort -rn >"$steps"
echo "slowest $n translation units of the last build ($log):"
grep -E '\.(o|obj)$' "$steps" | head -n "$n" | awk -F '\t' '{ printf "%8.1f s  %s\n", $1, $2 }'
awk -F '\t' '{ s += $1; if ($2 ~ /\.o$/) { c += $1; m++ } }
  END { printf "  %d compile steps, %.0f CPU-s; all %d steps, %.0f CPU-s\n", m, c, NR, s }' "$steps"
if [ ! -f "$cost" ]; then
  echo "build_times: $cost not found: run ctest --test-dir $dir first" >&2
  exit 0
fi
echo "slowest $n tests of the last ctest run ($cost):"
# Lines "name runs average_seconds" until the "---" line (then failed tests).
awk '/^---/ { exit } NF == 3 { printf "%.1f\t%s\n", $3, $1 }' "$cost" | sort -rn >"$steps"
head -n "$n" "$steps" | awk -F '\t' '{ printf "%8.1f s  %s\n", $1, $2 }'
awk -F '\t' '{ s += $1 } END { printf "  %d tests, %.0f s summed\n", NR, s }' "$steps"
