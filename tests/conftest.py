import pytest

from cosim.build import build_all


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """All four FMUs, built once per test session from the sources; {model name: path}."""
    out = tmp_path_factory.mktemp("fmus")
    return {path.stem: path for path in build_all(out)}


@pytest.fixture(scope="session")
def toy_fmus(tmp_path_factory):
    """Small FMUs that are not ours (a gain, an integrator, one that misbehaves on purpose, one
    whose state restore is broken), built
    on the same glue and with the same status shim; {name: path}."""
    from pathlib import Path

    from cosim.build import build_script
    from cosim.shim import compile_shim

    out = tmp_path_factory.mktemp("toys")
    shim, why_not = compile_shim(out)
    assert shim is not None, why_not
    here = Path(__file__).parent / "slaves"
    return {name: build_script(here / f"{name}.py", out, shim, canGetAndSetFMUstate=True)
            for name in ("Gain", "Integrator", "Faulty", "Forgetful")}
