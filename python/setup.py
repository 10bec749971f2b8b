"""Builds rcnav's engine extension (rcnav._rcnav) with the system's CMake and installs it with the
pure-Python package (docs/python.md). Offline: CMake, pybind11 and the engine's libraries come
from Debian (scripts/setup.sh); use `pip install --no-build-isolation ./python`."""
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent.parent  # the repository (CMakeLists.txt)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        out = Path(self.get_ext_fullpath(ext.name)).resolve()
        build = Path(os.environ.get("RCNAV_PY_BUILD_DIR") or tempfile.mkdtemp(prefix="rcnav-py-build-"))
        cfg = ["cmake", "-S", str(ROOT), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release", "-DRCNAV_BUILD_TESTS=OFF",
               "-DRCNAV_BUILD_BENCH=OFF", "-DRCNAV_PYTHON=ON", f"-DPython_EXECUTABLE={sys.executable}"]
        if shutil.which("ninja"):
            cfg += ["-G", "Ninja"]
        if shutil.which("ccache"):
            cfg += ["-DCMAKE_CXX_COMPILER_LAUNCHER=ccache", "-DCMAKE_C_COMPILER_LAUNCHER=ccache"]
        subprocess.run(cfg, check=True)
        subprocess.run(["cmake", "--build", str(build), "--target", "_rcnav", "--parallel"], check=True)
        built = next((build / "python" / "rcnav").glob("_rcnav*.so"))
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(built, out)


setup(ext_modules=[Extension("rcnav._rcnav", sources=[])], cmdclass={"build_ext": CMakeBuild})
