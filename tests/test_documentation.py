"""The FMUs' documentation/index.html, which FMI tools show their users, in a real browser
(headless Chromium, Debian's `chromium`, installed by scripts/setup.sh): it loads without a
console message or a script error, refers to no file it does not ship and to nothing online,
shows the variable table with every variable of the model description, and a screenshot of each
page is written to out/documentation-*.png for review.

A probe script, added to a copy of the page, reports what the browser rendered: the text of every
table row as displayed (innerText) and whether the row is visible. Without chromium the tests
are skipped, except where CI=true or CARTPOLE_REQUIRE_CHROMIUM=1 (scripts/test.sh sets it)."""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest
from fmpy import read_model_description

from conftest import DIST, ROOT

# runs none of the build's C code: the sanitizer suite leaves it out (pyproject.toml's markers)
pytestmark = pytest.mark.python_only

FMUS = ["CartPole.fmu", "CartPoleController.fmu", "fmi3/CartPole.fmu", "fmi3/CartPoleController.fmu",
        "CartDoublePole.fmu", "fmi3/CartDoublePole.fmu"]
HEADER = ["name", "causality", "variability", "unit", "start", "description"]
SCREENSHOTS = ROOT / "out"
PROBE = """<script>
(function () {
  function visible(el) {
    var r = el.getBoundingClientRect(), s = getComputedStyle(el);
    return r.width > 0 && r.height > 0 && s.display !== "none" && s.visibility !== "hidden" && parseFloat(s.opacity) > 0;
  }
  var tables = Array.prototype.map.call(document.querySelectorAll("table"), function (t) {
    return {width: t.getBoundingClientRect().width, fontSize: getComputedStyle(t).fontSize,
            rows: Array.prototype.map.call(t.rows, function (row) {
              return {cells: Array.prototype.map.call(row.cells, function (c) { return c.innerText.trim(); }),
                      visible: visible(row)};
            })};
  });
  var out = document.createElement("pre");
  out.id = "cartpole-probe";
  out.textContent = JSON.stringify({viewport: window.innerWidth, title: document.title, tables: tables});
  document.body.appendChild(out);
})();
</script>
"""


def chromium() -> str:
    path = shutil.which("chromium") or shutil.which("chromium-browser")
    if path is None:
        message = "chromium not found: run scripts/setup.sh (apt-get install chromium)"
        if os.environ.get("CI") == "true" or os.environ.get("CARTPOLE_REQUIRE_CHROMIUM") == "1":
            pytest.fail(message)
        pytest.skip(message)
    return path


def browse(page: Path, *options: str, tmp: Path) -> tuple[str, list[str]]:
    """(stdout, console messages) of headless Chromium on a local page. Every console message,
    an uncaught exception included, is logged by --enable-logging as an INFO:CONSOLE line."""
    profile = tmp / "profile"
    # the browser is not under test: none of the sanitizer suite's preloaded runtime in it
    env = {k: v for k, v in os.environ.items() if k not in ("LD_PRELOAD", "ASAN_OPTIONS", "UBSAN_OPTIONS")}
    done = subprocess.run([chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
                           "--enable-logging=stderr", "--v=0", f"--user-data-dir={profile}", "--no-first-run",
                           *options, page.as_uri()], capture_output=True, text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    console = [line for line in done.stderr.splitlines() if ":CONSOLE" in line]
    return done.stdout, console


def probe(page: Path, tmp: Path) -> tuple[dict, list[str]]:
    """What the browser rendered of the page (PROBE), and the console messages of the page."""
    copy = page.with_name("probed.html")
    text = page.read_text()
    assert text.count("</body>") == 1
    copy.write_text(text.replace("</body>", PROBE + "</body>"))
    dom, console = browse(copy, "--dump-dom", tmp=tmp)
    found = re.search(r'<pre id="cartpole-probe">(.*?)</pre>', dom, re.S)
    assert found, "the probe did not run"
    return json.loads(html.unescape(found.group(1))), console


def test_probe_sees_console_errors(tmp_path):
    """The capture works: a planted console.error and an uncaught exception are both reported."""
    page = tmp_path / "bad.html"
    page.write_text("<!DOCTYPE html><html><head><title>t</title></head><body><table><tr><th>a</th></tr></table>"
                    "<script>console.error('planted error'); no_such_function();</script></body></html>")
    rendered, console = probe(page, tmp_path)
    assert len(console) == 2, console
    assert "planted error" in console[0] and "no_such_function is not defined" in console[1]
    assert rendered["tables"][0]["rows"][0] == {"cells": ["a"], "visible": True}


@pytest.fixture(scope="module", params=FMUS)
def documentation(request, tmp_path_factory, fmu_path):
    name = request.param
    folder = tmp_path_factory.mktemp(name.replace("/", "-").replace(".fmu", ""))
    with zipfile.ZipFile(DIST / name) as z:
        members = [n for n in z.namelist() if n.startswith("documentation/")]
        z.extractall(folder, members)
    return name, folder / "documentation" / "index.html", read_model_description(str(DIST / name))


def test_page_loads_and_shows_every_variable(documentation, tmp_path):
    name, page, md = documentation
    rendered, console = probe(page, tmp_path)
    assert console == [], f"{name}: console messages: {console}"
    assert md.modelName in rendered["title"]
    tables = [t for t in rendered["tables"] if t["rows"] and t["rows"][0]["cells"] == HEADER]
    assert len(tables) == 1, f"{name}: no variable table with the columns {HEADER}"
    table = tables[0]
    assert 0 < table["width"] <= rendered["viewport"], "the table is wider than the window"
    assert float(table["fontSize"].removesuffix("px")) >= 12
    rows = table["rows"][1:]
    assert all(r["visible"] for r in rows)
    shown = {r["cells"][0]: dict(zip(HEADER, r["cells"])) for r in rows}
    assert len(shown) == len(rows), "a variable is listed twice"
    # every variable of the model description (FMI 3.0 adds the independent variable `time`)
    variables = [v for v in md.modelVariables if v.causality != "independent"]
    assert set(shown) == {v.name for v in variables}, name
    for v in variables:
        row = shown[v.name]
        assert row["causality"] == v.causality, v.name
        assert row["variability"] == v.variability, v.name
        assert row["unit"] == (v.unit or ""), v.name
        if v.start is not None and row["start"]:
            assert float(row["start"]) == pytest.approx(float(v.start), rel=1e-6), v.name
        if v.causality in ("parameter", "input"):
            assert row["start"], f"{v.name}: a {v.causality} without its start value"
        assert row["description"] == (v.description or ""), v.name


def test_page_needs_nothing_it_does_not_ship(documentation):
    """No online resource, and every local one (image, style sheet, script, link) is in documentation/."""
    name, page, _ = documentation
    text = page.read_text()
    for reference in re.findall(r'(?:src|href)\s*=\s*"([^"]*)"', text):
        assert not re.match(r"[a-z]+://", reference), f"{name} refers to {reference}"
        if reference.startswith("#"):
            assert re.search(rf'id\s*=\s*"{re.escape(reference[1:])}"', text), f"{name}: no anchor {reference}"
        else:
            assert (page.parent / reference.split("#")[0]).is_file(), f"{name}: {reference} is not in the FMU"


def test_screenshot_for_review(documentation, tmp_path):
    """out/documentation-<FMU>.png, the page as a user sees it (1280 px wide)."""
    name, page, _ = documentation
    SCREENSHOTS.mkdir(exist_ok=True)
    target = SCREENSHOTS / f"documentation-{name.replace('/', '-').replace('.fmu', '')}.png"
    target.unlink(missing_ok=True)
    _, console = browse(page, f"--screenshot={target}", "--window-size=1280,2600", tmp=tmp_path)
    assert console == []
    from PIL import Image
    image = Image.open(target).convert("L")
    assert image.size == (1280, 2600)
    histogram = image.histogram()
    assert sum(histogram[:128]) > 10_000, "hardly any dark pixels: the page looks blank"
