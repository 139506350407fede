#!/usr/bin/env bash
# `pip install ./python` offline into a fresh venv whose Python is Debian's,
# then `import agnav` from outside the repository: the package, its
# extension, the stub and py.typed land in the venv's site-packages.
#   pip_install_test.sh PYTHON SOURCE_DIR BUILD_DIR
set -euo pipefail
python=$1 src=$2 build=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
unset PYTHONPATH
"$python" -m venv --system-site-packages "$tmp/venv"
# The extension comes from the build tree CMake already built (AGNAV_BUILD_DIR);
# without it, setup.py builds one of its own.
AGNAV_BUILD_DIR="$build" "$tmp/venv/bin/pip" install --no-build-isolation --no-index --no-deps \
  -q "$src/python"
cd "$tmp"
"$tmp/venv/bin/python" - "$tmp" <<'PY'
import sys
import agnav
assert agnav.__file__.startswith(sys.argv[1]), agnav.__file__  # the venv's copy
assert agnav.vlnce.Env and agnav.vlnce.VectorEnv and agnav.habitat.PathFinder and agnav.ShortestPath
print("agnav", agnav.__version__, "from", agnav.__file__)
PY
site=$(echo "$tmp"/venv/lib/python3*/site-packages/agnav)
for f in py.typed _agnav.pyi habitat.py vlnce.py vector_env.py simulator.py rotations.py bench.py; do
  [ -f "$site/$f" ] || { echo "missing $site/$f" >&2; exit 1; }
done
ls "$site"/_agnav*.so >/dev/null
echo "pip install: ok"
