"""The documentation site builds with warnings as errors, its internal links resolve,
and the code of the getting-started page and the README's quick start runs."""
import importlib.util
import os
import re
import subprocess
import sys
from html.parser import HTMLParser

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


class _Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links: list[str] = []

    def handle_starttag(self, tag, attrs):
        for k, v in attrs:
            if k in ("href", "src") and v and not re.match(r"^[a-z]+:|^#|^//", v):
                self.links.append(v)


def test_docs_build_without_warnings_and_internal_links_resolve(tmp_path):
    # found, not imported: the build runs in its own process, and an import here could meet
    # a module lock that an earlier test's KeyboardInterrupt left broken in this worker
    for name in ("sphinx", "myst_parser", "furo"):
        if importlib.util.find_spec(name) is None:
            pytest.skip(f"{name} is not installed (the docs extra)")
    out = tmp_path / "html"
    res = subprocess.run([sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
                          os.path.join(ROOT, "docs"), str(out), "-d", str(tmp_path / "doctrees")],
                         capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert res.returncode == 0, res.stderr[-3000:]
    pages = list(out.rglob("*.html"))
    assert {p.name for p in pages} >= {"index.html", "r1.html", "r2.html", "r3.html", "oracles.html",
                                       "training.html", "results.html", "recipes.html", "glossary.html", "api.html"}
    missing = []
    for page in pages:
        parser = _Links()
        parser.feed(page.read_text(encoding="utf-8"))
        for link in parser.links:
            target = (page.parent / link.split("#")[0].split("?")[0]).resolve()
            if link.split("#")[0] and not target.exists():
                missing.append(f"{page.relative_to(out)} -> {link}")
    assert not missing, missing[:20]
    assert "Action Space" in (out / "envs" / "r3.html").read_text(encoding="utf-8")   # from R3Env's docstring


def _python_blocks(path: str) -> list[str]:
    text = open(os.path.join(ROOT, path), encoding="utf-8").read()
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


@pytest.mark.parametrize("path,index", [("README.md", 0), ("docs/getting-started.md", 0), ("docs/recipes.md", 1)])
def test_documented_code_runs(path, index):
    code = _python_blocks(path)[index]
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=ROOT,
                         env=dict(os.environ, PYTHONPATH=ROOT))
    assert res.returncode == 0, res.stderr[-3000:]
    if path != "docs/recipes.md":
        assert "True" in res.stdout and "batch:" in res.stdout, res.stdout      # every block prints what it shows
