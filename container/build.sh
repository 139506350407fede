#!/usr/bin/env bash
# Installs missing Debian packages, then configures and builds agnav into
# ./build (Release with debug info, Ninja). Safe to rerun: builds incrementally.
set -euo pipefail
cd "$(dirname "$0")/.."
bash container/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
cmake --build build --parallel "$(nproc)"
