"""The documentation site (docs/, ``make docs``): it builds with warnings as errors, its notebook pages
show their outputs, every public name and every ``skyrisk`` sub-command has a page, every link inside
the site resolves, and no page loads a script or a style from another host (it reads offline).

One build per module (about 2.5 minutes, most of it the notebooks, which it executes afresh:
``nb_execution_mode=force``, so a notebook broken by a library change fails here).
``SKYRISK_DOCS_SITE=docs/_build/html`` checks a site that ``make docs`` has built instead.
"""

from __future__ import annotations

import importlib
import inspect
import os
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlsplit

import pytest

from .docs_support import require_docs_dependencies

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
NOTEBOOKS = sorted(p for p in (ROOT / "notebooks").glob("*.ipynb") if p.name[:2].isdigit())

# One build for the module, so its tests run on one xdist worker (make test: --dist loadgroup). It
# executes the teaching notebooks: tests/test_notebooks.py leaves them to it when both run.
pytestmark = [pytest.mark.slow, pytest.mark.notebook, pytest.mark.xdist_group("docs_site")]

require_docs_dependencies()

sys.path.insert(0, str(DOCS / "_ext"))
skyrisk_api = importlib.import_module("skyrisk_api")
skyrisk_cli = importlib.import_module("skyrisk_cli")


class _Page(HTMLParser):
    """The ids, links and loaded resources of one HTML page."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.links: list[str] = []  # <a href>
        self.loads: list[tuple[str, str]] = []  # (tag, url) of what the browser fetches by itself
        self.images = 0
        self.outputs = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("href") is not None:
            self.links.append(a["href"])
        for key in ("src", "href") if tag != "a" else ():
            if a.get(key):
                self.loads.append((tag, a[key]))
        if tag == "img":
            self.images += 1
        if "cell_output" in (a.get("class") or "").split():
            self.outputs += 1


def _parse(path: Path) -> _Page:
    page = _Page()
    page.feed(path.read_text(encoding="utf-8"))
    return page


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    built = os.environ.get("SKYRISK_DOCS_SITE")
    if built:  # a site that `make docs` (sphinx-build -W) has just built, e.g. docs/_build/html in CI
        assert (Path(built) / "index.html").is_file(), f"SKYRISK_DOCS_SITE={built} holds no built site"
        return Path(built)
    out = tmp_path_factory.mktemp("docs")
    cmd = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-b", "html", "-q",
           "-D", "nb_execution_mode=force", "-d", str(out / "doctrees"), str(DOCS), str(out / "html")]
    run = subprocess.run(cmd, check=False, cwd=ROOT, capture_output=True, text=True, timeout=1800,
                         env={**os.environ, "PYDEVD_DISABLE_FILE_VALIDATION": "1"})
    assert run.returncode == 0, f"sphinx-build -W failed:\n{run.stderr[-20000:]}"
    return out / "html"


@pytest.fixture(scope="module")
def pages(site) -> dict[Path, _Page]:
    # the site's pages; _static/ holds the theme's files (a Jinja macro file among them), not pages
    return {p: _parse(p) for p in site.rglob("*.html") if "_static" not in p.relative_to(site).parts}


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_every_notebook_page_shows_its_outputs(site, pages, notebook):
    page = pages.get(site / "tutorials" / f"{notebook.stem}.html")
    assert page is not None, f"no page for {notebook.name}"
    assert page.outputs > 0, f"{notebook.name}'s page shows no output"
    source = notebook.read_text()
    if "plt." in source or ".plot(" in source:
        assert page.images > 0, f"{notebook.name} draws figures, its page shows none"


def test_every_public_name_has_an_anchor(site, pages):
    ids = {i for p, page in pages.items() if p.parent.name == "api" for i in page.ids}
    missing = []
    for package in skyrisk_api.PACKAGES:
        assert (site / "api" / f"{package}.html").is_file(), f"no page for {package}"
        module = importlib.import_module(package)
        assert set(skyrisk_api.exports(package)) == set(module.__all__), package
        for name in module.__all__:
            home = skyrisk_api.defining_module(package, name)
            obj = getattr(module, name)
            if inspect.isfunction(obj) or inspect.isclass(obj):
                # documented under a module that really holds this object (not a same-named other one)
                assert getattr(importlib.import_module(home), name) is obj, (package, name, home)
            if f"{home}.{name}" not in ids:
                missing.append(f"{package}.{name} (documented as {home}.{name})")
    assert not missing, f"{len(missing)} public names without an anchor: {missing[:20]}"


def test_every_cli_command_has_a_page_with_its_options(site):
    for path, parser, _ in skyrisk_cli.commands():
        page = site / f"{skyrisk_cli.page_name(path)}.html"
        assert page.is_file(), f"no page for skyrisk {' '.join(path)}"
        text = page.read_text()
        options = [o for a in parser._actions for o in a.option_strings if a.help != "==SUPPRESS=="]
        absent = [o for o in options if o not in text]
        assert not absent, f"skyrisk {' '.join(path)}: options missing from its page: {absent}"


def test_no_page_loads_a_script_or_style_from_another_host(pages):
    remote = [(str(p), tag, url) for p, page in pages.items() for tag, url in page.loads
              if urlsplit(url).scheme in ("http", "https") or url.startswith("//")]
    assert not remote, remote[:20]


def test_equations_render_with_the_sites_own_mathjax(site, pages):
    theory = pages[site / "theory.html"]
    scripts = [url for tag, url in theory.loads if tag == "script" and "mathjax" in url.lower()]
    assert scripts, "theory.html loads no MathJax"
    for url in scripts:
        assert (site / unquote(urlsplit(url).path)).is_file(), url
    assert (site / "theory.html").read_text().count('class="math') >= 10


def test_links_inside_the_site_resolve(site, pages):
    broken = []
    for path, page in pages.items():
        for url in page.links + [u for _, u in page.loads]:
            parts = urlsplit(url)
            if parts.scheme or url.startswith(("//", "mailto:")):
                continue
            target = path if not parts.path else (path.parent / unquote(parts.path)).resolve()
            if parts.path.endswith("/") or target.is_dir():
                target = target / "index.html"
            if not target.is_file():
                broken.append(f"{path.relative_to(site)}: {url}")
            elif parts.fragment and target.suffix == ".html" and parts.fragment not in pages.get(target, _Page()).ids:
                broken.append(f"{path.relative_to(site)}: {url} (no such anchor)")
    assert not broken, f"{len(broken)} broken links: {broken[:20]}"
