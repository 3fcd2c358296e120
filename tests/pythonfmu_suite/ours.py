"""A pytest plugin for PythonFMU's own test suite (the one pythonfmu installs, pythonfmu/tests):
every FMU its tests build with ``FmuBuilder.build_FMU`` is built by `cosim build-fmu` instead
(cosim.toolchain.user.build_user_fmu), with the same script, files and options; nothing else of
the suite changes.  tests/test_pythonfmus_suite.py runs the suite with it and without it."""
import os
from pathlib import Path

import pythonfmu.builder

from cosim.toolchain.user import build_user_fmu


def build_fmu(script_file, dest=".", project_files=(), documentation_folder=None, newargs=None, **options) -> Path:
    if documentation_folder is not None or newargs:
        raise NotImplementedError("the suite's build asks for a documentation folder or newargs, which build-fmu does not take")
    built = build_user_fmu(script_file, sorted(Path(f) for f in project_files), dest, **options)
    if os.environ.get("COSIM_SUITE_BUILT"):  # where the test that runs the suite reads what was built
        with open(os.environ["COSIM_SUITE_BUILT"], "a") as listed:
            listed.write(f"{built}\n")
    return built


def pytest_configure(config):
    pythonfmu.builder.FmuBuilder.build_FMU = staticmethod(build_fmu)
