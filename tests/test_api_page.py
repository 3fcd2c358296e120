"""The Python API's reference page as mkdocs builds it: every public name of ``cosim`` stands
under its own name with its signature, and every parameter of each public function is in its
table (entries once rendered without their name, and sweep's table once listed 5 of its 14)."""
import html
import importlib
import inspect
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import cosim

ROOT = Path(__file__).resolve().parent.parent
pytestmark = [pytest.mark.slow, pytest.mark.skipif(not shutil.which("mkdocs") and importlib.util.find_spec("mkdocs") is None,
                                                  reason="mkdocs is not installed (pip install -e '.[docs]')")]


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    site = tmp_path_factory.mktemp("site")
    done = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--quiet", "-d", str(site)], cwd=ROOT, capture_output=True,
                          text=True, env={**__import__("os").environ, "NO_MKDOCS_2_WARNING": "1"}, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    return (site / "python-api" / "index.html").read_text(encoding="utf-8")


def entry(page: str, name: str) -> str:
    """The HTML of the entry of public ``name`` (cosim.<name>'s object, by its defining module)."""
    obj = getattr(cosim, name)
    ident = f"{obj.__module__}.{obj.__qualname__}"
    start = page.index(f'id="{ident}"')
    after = [m.start() for m in re.finditer(r'<h[23] id="', page) if m.start() > start]
    return page[start:after[0] if after else len(page)]


@pytest.mark.parametrize("name", cosim.__all__)
def test_every_public_name_has_an_entry_under_its_name_with_its_signature(page, name):
    text = entry(page, name)
    heading = re.match(r'id="[^"]+"[^>]*>(.*?)</h[23]>', text, re.S)
    assert heading and name in html.unescape(re.sub(r"<[^>]+>", "", heading.group(1))), text[:500]
    if inspect.isfunction(getattr(cosim, name)):
        assert "doc-signature" in text, text[:500]


@pytest.mark.parametrize("name", [n for n in cosim.__all__ if inspect.isfunction(getattr(cosim, n))])
def test_every_parameter_of_each_public_function_is_in_its_table(page, name):
    text = entry(page, name)
    documented = re.findall(r'<tr class="doc-section-item">\s*<td>\s*<code>(\w+)</code>', text)
    expected = [p for p in inspect.signature(getattr(cosim, name)).parameters if p not in ("self", "kwargs", "args")]
    assert [p for p in expected if p not in documented] == [], documented
