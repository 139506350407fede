#!/usr/bin/env bash
# Installs missing Debian packages, then configures and builds agnav into
# ./build (RelWithDebInfo: -O2 with line tables, unity builds; Ninja). Safe to rerun: builds incrementally,
# and each mode adds to what the one before built.
#
#   container/build.sh            # everything: agnav, the Python module, the tests
#   container/build.sh --demo     # agnav without benchmarks, with only its
#                                 # packages (`agnav demo`)
#   container/build.sh --no-tests # agnav and the Python module (container images)
set -euo pipefail
cd "$(dirname "$0")/.."
tests=ON python=ON bench=ON
case "${1:-}" in
  --demo) tests=OFF python=OFF bench=OFF ;;
  --no-tests) tests=OFF ;;
  "") ;;
  *) echo "build.sh: unknown option '$1' (--demo or --no-tests)" >&2; exit 2 ;;
esac
bash container/install-deps.sh ${1:-}
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAGNAV_BUILD_TESTS=$tests \
  -DAGNAV_PYTHON=$python -DAGNAV_BENCH=$bench >/dev/null
cmake --build build --parallel "$(nproc)"
