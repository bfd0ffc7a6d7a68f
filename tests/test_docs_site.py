"""The documentation site, as a reader sees it: built with Sphinx, opened in a real headless Chromium.

Each page is loaded from disk; the test waits for MathJax to finish and checks that every equation was
typeset (no raw ``$$`` or ``\\[`` left, no TeX error), that every image loaded, and that the browser console
shows no error. The site is built into a temporary folder, or taken from ``PVTOL_DOCS_HTML`` when that names
a build of this checkout (``.ci/run`` builds it once with warnings as errors, then points the tests at it).
Without Sphinx, selenium or Chromium the test is skipped, except under CI (``CI`` set), where it fails.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMEDRIVER = shutil.which("chromedriver") or "/usr/bin/chromedriver"
#: Pages that must hold typeset equations (the derivation output, the claims report, the tutorial's formula).
MATH_PAGES = ("equations.html", "claims-report.html", "tutorial.html")
#: Pages that must show images (the figures of generated/figures/, the tutorial's executed plot).
IMAGE_PAGES = ("figures.html", "tutorial.html")


def _unavailable(reason: str) -> None:
    if os.environ.get("CI"):
        pytest.fail(f"{reason} (required in CI: .ci/run installs it)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    given = os.environ.get("PVTOL_DOCS_HTML")
    if given:
        out = Path(given).resolve()
        assert (out / "index.html").is_file(), f"PVTOL_DOCS_HTML={given} holds no index.html"
        return out
    for mod in ("sphinx", "myst_parser", "numpydoc"):
        if importlib.util.find_spec(mod) is None:
            _unavailable(f"{mod} is not installed (pip install -e '.[docs]')")
    out = tmp_path_factory.mktemp("site") / "html"
    env = dict(os.environ, PYTHONPATH=str(ROOT), MPLBACKEND="Agg")
    res = subprocess.run(
        [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-q", "-b", "html", str(ROOT / "docs"), str(out)],
        capture_output=True, text=True, env=env, cwd=ROOT, timeout=600,
    )
    assert res.returncode == 0, f"sphinx build failed:\n{res.stdout[-3000:]}\n{res.stderr[-6000:]}"
    return out


@pytest.fixture(scope="module")
def browser(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    if importlib.util.find_spec("selenium") is None:
        _unavailable("selenium is not installed (pip install -e '.[docs]')")
    if not (Path(CHROMIUM).exists() and Path(CHROMEDRIVER).exists()):
        _unavailable("chromium and chromium-driver are not installed")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--window-size=1280,2000", f"--user-data-dir={tmp_path_factory.mktemp('chromium')}"):
        opts.add_argument(flag)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service(CHROMEDRIVER), options=opts)
    driver.set_script_timeout(60)
    try:
        yield driver
    finally:
        driver.quit()


_WAIT_FOR_MATHJAX = """
const done = arguments[arguments.length - 1];
if (!document.querySelector('.math')) { done('no math'); return; }
if (!(window.MathJax && MathJax.startup && MathJax.startup.promise)) { done('MathJax did not load'); return; }
MathJax.startup.promise.then(() => done('typeset'), (e) => done('MathJax failed: ' + e));
"""

_PAGE_STATE = """
const imgs = Array.from(document.images);
const math = Array.from(document.querySelectorAll('div.math, span.math'));
const text = document.querySelector('div.body') ? document.querySelector('div.body').innerText : '';
return {
  images: imgs.length,
  broken: imgs.filter(i => !(i.complete && i.naturalWidth > 0)).map(i => i.getAttribute('src').slice(0, 80)),
  math: math.length,
  untypeset: math.filter(m => !m.querySelector('mjx-container')).map(m => m.textContent.slice(0, 80)),
  tex_errors: Array.from(document.querySelectorAll('mjx-merror')).map(e => e.textContent.slice(0, 80)),
  raw_dollars: text.includes('$$'),
  raw_brackets: text.includes('\\\\['),
};
"""


def _pages(site: Path) -> list[Path]:
    pages = sorted(p for p in site.glob("*.html") if p.name not in ("genindex.html", "search.html"))
    assert len(pages) >= 10, [p.name for p in pages]
    return pages


def test_pages_render_in_chromium(site: Path, browser: Any) -> None:
    report: dict[str, dict[str, Any]] = {}
    problems: list[str] = []
    for page in _pages(site):
        browser.get(page.as_uri())
        mathjax = browser.execute_async_script(_WAIT_FOR_MATHJAX)
        state = browser.execute_script(_PAGE_STATE)
        errors = [e["message"] for e in browser.get_log("browser") if e["level"] == "SEVERE"]
        report[page.name] = state
        name = page.name
        if state["math"] and mathjax != "typeset":
            problems.append(f"{name}: {mathjax}")
        for key in ("broken", "untypeset", "tex_errors"):
            if state[key]:
                problems.append(f"{name}: {key}: {state[key][:3]}")
        if state["raw_dollars"] or state["raw_brackets"]:
            problems.append(f"{name}: raw TeX delimiters left in the text")
        if errors:
            problems.append(f"{name}: console errors: {errors[:3]}")
    assert not problems, "\n".join(problems)
    for name in MATH_PAGES:
        assert report[name]["math"] > 0, f"{name} shows no equation"
    assert report["equations.html"]["math"] >= 30  # one per derived equation
    for name in IMAGE_PAGES:
        assert report[name]["images"] > 0, f"{name} shows no image"
    figures = {p.name for p in (ROOT / "generated" / "figures").glob("*.png")}
    assert report["figures.html"]["images"] == len(figures), "docs/figures.md must show every generated figure"


def test_tutorial_ran_when_the_site_was_built(site: Path) -> None:
    # The executed blocks leave their printed output in the page; a certificate verified exactly is the goal.
    html = (site / "tutorial.html").read_text(encoding="utf-8")
    assert html.count("executed-output") >= 6
    assert "verified: True" in html
    assert "largest relative difference" in html
    assert "data:image/png;base64," in html
