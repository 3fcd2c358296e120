import pytest

from cosim.build import build_all


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    """All four FMUs, built once per test session from the sources; {model name: path}."""
    out = tmp_path_factory.mktemp("fmus")
    return {path.stem: path for path in build_all(out)}
