"""`pip install ./python`: the agnav Python package, its extension built by
agnav's own CMake (no compiler flags of setuptools' own).

Offline with Debian's packages: in a venv made with --system-site-packages
(Debian's numpy, setuptools and wheel),

    pip install --no-build-isolation --no-index ./python

AGNAV_BUILD_DIR=DIR reuses a CMake build directory that already holds the
module (container/build.sh's build/); otherwise the extension is built in
setuptools' build_temp (Release, no tests), which takes a few minutes.
"""
import glob
import os
import re
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


def cmake_version():
    text = open(os.path.join(ROOT, "CMakeLists.txt")).read()
    return re.search(r"project\(agnav VERSION ([0-9.]+)", text).group(1)


class CMakeBuild(build_ext):
    """Builds the agnav_python target and copies the package CMake lays out
    (build/python/agnav: the extension, the .py files, the stub) into place."""

    def build_extension(self, ext):
        build_dir = os.environ.get("AGNAV_BUILD_DIR") or os.path.join(os.path.abspath(self.build_temp), "cmake")
        if not os.path.exists(os.path.join(build_dir, "CMakeCache.txt")):
            subprocess.check_call(["cmake", "-S", ROOT, "-B", build_dir, "-G", "Ninja",
                                   "-DCMAKE_BUILD_TYPE=Release", "-DAGNAV_BUILD_TESTS=OFF",
                                   "-DAGNAV_PYTHON=ON", f"-DPython_EXECUTABLE={sys.executable}"])
        subprocess.check_call(["cmake", "--build", build_dir, "--target", "agnav_python",
                               "--parallel", str(os.cpu_count() or 1)])
        built = os.path.join(build_dir, "python", "agnav")
        if not glob.glob(os.path.join(built, "_agnav*.so")):
            raise RuntimeError(f"{built}: no _agnav extension was built")
        target = os.path.dirname(os.path.abspath(self.get_ext_fullpath(ext.name)))
        os.makedirs(target, exist_ok=True)
        for name in os.listdir(built):
            path = os.path.join(built, name)
            if os.path.isfile(path) and (name.endswith((".py", ".pyi", ".so")) or name == "py.typed"):
                shutil.copy2(path, os.path.join(target, name))


setup(
    name="agnav",
    version=cmake_version(),
    description="VLN-CE evaluation on the CPU: habitat-sim's navigation names, a VLN-CE Env, "
                "the AgenticNav tools and metrics",
    packages=["agnav"],
    package_dir={"agnav": "agnav"},
    package_data={"agnav": ["py.typed", "*.pyi"]},
    ext_modules=[Extension("agnav._agnav", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    python_requires=">=3.9",
    install_requires=["numpy"],
    zip_safe=False,
)
