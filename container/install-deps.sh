#!/usr/bin/env bash
# Installs every Debian 12 package agnav's build, tests and CI need.
# The one list of dependencies, in three parts: what building and running
# the agnav binary needs (--demo: the README's first command), the Python
# module's (--no-tests adds them: the Dockerfile and Apptainer definition),
# and the tests' (the default adds them too: the README's second command
# and CI). Idempotent and non-interactive; run as root (or with sudo available).
#
#   container/install-deps.sh [--demo | --no-tests]
set -euo pipefail

WITH_TESTS=1 WITH_PYTHON=1
case "${1:-}" in
  --demo) WITH_TESTS=0 WITH_PYTHON=0 ;;
  --no-tests) WITH_TESTS=0 ;;
  "") ;;
  *) echo "install-deps: unknown option '$1' (--demo or --no-tests)" >&2; exit 2 ;;
esac

PACKAGES=(
  # toolchain
  g++ cmake ninja-build pkg-config git
  # base/: JSON, YAML, logging, SHA-256, gzip; Eigen for geometry (base/geometry.h)
  nlohmann-json3-dev libyaml-cpp-dev libspdlog-dev libssl-dev zlib1g-dev libeigen3-dev
  # store/: SQLite, zstd
  libsqlite3-dev libzstd-dev
  # nav/: navmesh bake and queries
  librecast-dev
  # render/: ray tracing; stb_image decodes PNG/JPEG textures
  libembree-dev libstb-dev
  # ingest/: mesh import
  libassimp-dev
  # agent/: HTTP to the VLM endpoints; images the model sees and the map image
  libcurl4-openssl-dev libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev
  # cli/
  libcli11-dev
)
PYTHON_PACKAGES=(
  # python/: the `import agnav` extension (cmake -DAGNAV_PYTHON=OFF skips it),
  # and `pip install ./python` offline into a venv (setup.py drives the CMake build)
  pybind11-dev python3-dev python3-numpy python3-setuptools python3-wheel python3-venv
  python3-pip
  # agnav.vlnce.get_config reads a harness's task yamls (habitat's Config.merge_from_file)
  python3-yaml
)
TEST_PACKAGES=(
  # tests/
  libgtest-dev libgmock-dev
  # tests/: the loopback OpenAI-compatible fake server; the openssl command
  # makes the self-signed certificate of the TLS-refusal test (it skips without)
  libcpp-httplib-dev openssl
  # tests/render: the GL reference renderer (Mesa's software OpenGL, llvmpipe)
  libosmesa6-dev
  # tests/python: the Python module's tests
  python3-pytest
  # report/: LaTeX tables are checked to compile (booktabs is in -recommended),
  # and the HTML report to render in a headless browser
  texlive-latex-base texlive-latex-recommended chromium
  # tests/slurm: a single-node Slurm cluster runs the sbatch template
  # (container/slurm/local-cluster.sh)
  slurmctld slurmd slurm-client munge procps
)
if [ "$WITH_PYTHON" = 1 ]; then PACKAGES+=("${PYTHON_PACKAGES[@]}"); fi
if [ "$WITH_TESTS" = 1 ]; then PACKAGES+=("${TEST_PACKAGES[@]}"); fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "install-deps: missing packages (${missing[*]}) and not root; rerun as root" >&2
    exit 1
  fi
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
# texlive, chromium and Slurm without their recommends (gigabytes of fonts
# and docs, Slurm's MPI and X11 extras); the rest as usual.
tex=() rest=()
for p in "${missing[@]}"; do
  case "$p" in texlive-* | chromium | slurm* | munge) tex+=("$p") ;; *) rest+=("$p") ;; esac
done
if [ ${#rest[@]} -gt 0 ]; then $SUDO apt-get install -y -qq "${rest[@]}"; fi
if [ ${#tex[@]} -gt 0 ]; then $SUDO apt-get install -y -qq --no-install-recommends "${tex[@]}"; fi
