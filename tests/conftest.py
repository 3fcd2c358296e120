import pytest

from cosim.build import build_all


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """All four FMUs, built once per test session from the sources; {model name: path}."""
    out = tmp_path_factory.mktemp("fmus")
    return {path.stem: path for path in build_all(out)}


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory):
    """Small FMUs that are not ours (a gain, an integrator), built on the same glue."""
    from pathlib import Path

    from pythonfmu.builder import FmuBuilder

    import fmu_glue
    import fmu_src

    out = tmp_path_factory.mktemp("toys")
    here = Path(__file__).parent / "slaves"
    files = [Path(fmu_glue.__file__).parent, Path(fmu_src.__file__).parent]
    return {name: Path(FmuBuilder.build_FMU(here / f"{name}.py", dest=out / f"{name}.fmu", project_files=files)) for name in ("Gain", "Integrator")}
