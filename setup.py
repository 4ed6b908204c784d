"""Builds the extension `vslcuts._vslcuts` through CMake for `pip install .` (pyproject.toml).

The CMake build goes to build/pip (kept between installs, so a second install rebuilds only what
changed), or to VSLCUTS_BUILD_DIR when set: an existing build tree (e.g. build/, which
scripts/build.sh makes) whose module is then only brought up to date. The module is built for
the interpreter that runs pip. VSLCUTS_BUILD_JOBS sets the parallel jobs (default: the cores)."""
import glob
import os
import shutil
import subprocess
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = os.path.dirname(os.path.abspath(__file__))


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = os.environ.get("VSLCUTS_BUILD_DIR") or os.path.join(ROOT, "build", "pip")
        build = os.path.abspath(build)
        if not os.path.exists(os.path.join(build, "CMakeCache.txt")):
            subprocess.check_call(["cmake", "-S", ROOT, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
                                   "-DVSLCUTS_BUILD_TESTS=OFF", "-DVSLCUTS_BUILD_BENCH=OFF", "-DVSLCUTS_PYTHON=ON",
                                   "-DPython3_EXECUTABLE=" + sys.executable])
        jobs = os.environ.get("VSLCUTS_BUILD_JOBS") or str(os.cpu_count() or 1)
        subprocess.check_call(["cmake", "--build", build, "--target", "_vslcuts", "--parallel", jobs])
        built = glob.glob(os.path.join(build, "python", "vslcuts", "_vslcuts*.so"))
        if len(built) != 1:
            raise RuntimeError("vslcuts: expected one _vslcuts module in %s, found %s" % (build, built or "none"))
        target = self.get_ext_fullpath(ext.name)
        if os.path.basename(built[0]) != os.path.basename(target):
            raise RuntimeError("vslcuts: %s was built for another interpreter than %s (%s expected); "
                               "configure that build with -DPython3_EXECUTABLE=%s or unset VSLCUTS_BUILD_DIR"
                               % (built[0], sys.executable, os.path.basename(target), sys.executable))
        os.makedirs(os.path.dirname(target), exist_ok=True)
        shutil.copyfile(built[0], target)
        stub = os.path.join(build, "python", "vslcuts", "__init__.pyi")
        if os.path.exists(stub):
            shutil.copyfile(stub, os.path.join(os.path.dirname(target), "__init__.pyi"))


setup(packages=["vslcuts"], package_dir={"vslcuts": "python/vslcuts"},
      ext_modules=[CMakeExtension("vslcuts._vslcuts")], cmdclass={"build_ext": CMakeBuild}, zip_safe=False)
