#!/usr/bin/env bash
# Installs missing Debian packages, then configures and builds agnav into
# ./build (Release with debug info, Ninja). Safe to rerun: builds incrementally.
#
#   container/build.sh [--no-tests]   # --no-tests: agnav only (container images)
set -euo pipefail
cd "$(dirname "$0")/.."
tests=ON
if [ "${1:-}" = "--no-tests" ]; then tests=OFF; fi
if [ "$tests" = ON ]; then bash container/install-deps.sh; else bash container/install-deps.sh --no-tests; fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DAGNAV_BUILD_TESTS=$tests >/dev/null
cmake --build build --parallel "$(nproc)"
