"""A pytest plugin for PythonFMU3's own test suite (the one pythonfmu3 installs,
pythonfmu3/tests): every FMU its tests build with ``FmuBuilder.build_FMU`` is built by `cosim
build-fmu --fmi-version 3` instead (cosim.toolchain.user.build_user_fmu), with the same script,
files and options; nothing else of the suite changes.  tests/test_pythonfmus_suite.py runs the
suite with it and without it."""
from pathlib import Path

import pythonfmu3.builder

from cosim.toolchain.user import build_user_fmu


def build_fmu(script_file, dest=".", project_files=(), documentation_folder=None, newargs=None, **options) -> Path:
    if documentation_folder is not None or newargs:
        raise NotImplementedError("the suite's build asks for a documentation folder or newargs, which build-fmu does not take")
    return build_user_fmu(script_file, sorted(Path(f) for f in project_files), dest, fmi_version=3, **options)


def pytest_configure(config):
    pythonfmu3.builder.FmuBuilder.build_FMU = staticmethod(build_fmu)
