"""The README and docs/ against what produced their figures.

- docs/benchmarks.md's tables are tools/bench.py's markdown() of the committed
  docs/benchmarks.json (the last full `python build.py bench`), and every benchmark figure quoted
  elsewhere in README.md or docs/ is that file's: a figure that looks like a benchmark result
  (instructions, × the closed form, ns per call, simulated s per wall s, simulations per second,
  speed-ups) must be one of BENCH_FIGURES below, each computed from the JSON.
- docs/variables.md's tables are what tools/variable_tables.py makes of the model descriptions.
- The README's test-time lines carry a measured number of minutes (not a placeholder).
- The README stays a manual (at most 250 lines), its links and the docs' links resolve, and no file
  of the repository points at a SPEC.md outside it.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
import bench  # tools/bench.py
import variable_tables  # tools/variable_tables.py

README = ROOT / "README.md"
DOCS = ROOT / "docs"
RESULTS = json.loads((DOCS / "benchmarks.json").read_text())


def _instructions(variant: str) -> float:
    return RESULTS["callgrind"]["variants"][variant]["instructions_per_call"]


def bench_figures(r: dict) -> dict[str, str]:
    """Each benchmark figure the prose quotes, as its text, computed from the results the way
    bench.markdown() formats it."""
    ratio = _instructions("newton_euler") / _instructions("closed_form")
    return {
        "newton_euler_vs_closed_form": f"{ratio:.2f}× a hand-written closed form in instructions",
    }


# where each figure is quoted: (file relative to the root, figure key)
QUOTED = [("README.md", "newton_euler_vs_closed_form")]

# what a benchmark figure looks like in prose (docs/benchmarks.md's own tables are generated)
BENCH_LIKE = re.compile(
    r"\d[\d.,]*\s*×[^.\n|]{0,40}closed form|\d[\d  ,]*\s+instructions\b|\d[\d.]*\s*(?:ns|µs)\s*(?:/|per)\s*call"
    r"|\d[\d.]*\s+simulat(?:ed s|ions)\s*(?:/|per)|\d[\d.]*×\s+as fast|speed-up of \d")


def _pages() -> list[Path]:
    return [README, *sorted(DOCS.glob("*.md"))]


def _prose(path: Path) -> str:
    """The page without its generated benchmark tables."""
    return re.sub(re.escape(bench.BEGIN) + r".*?" + re.escape(bench.END), "", path.read_text(), flags=re.S)


def test_benchmark_page_is_the_committed_results():
    text = (DOCS / "benchmarks.md").read_text()
    block = re.search(re.escape(bench.BEGIN) + r"\n(.*?)\n" + re.escape(bench.END), text, flags=re.S)
    assert block, "docs/benchmarks.md has no generated block"
    assert block.group(1) == bench.markdown(RESULTS).rstrip(), \
        "docs/benchmarks.md's tables are not docs/benchmarks.json's: " \
        "python build.py bench --render docs/benchmarks.json"


def test_results_carry_what_the_tables_need():
    """The committed JSON is a full run: every section the page shows, and not a --quick one."""
    assert {"machine", "c", "callgrind", "fmpy", "sweep"} <= set(RESULTS)
    assert RESULTS["callgrind"] and RESULTS["sweep"]["cases"] >= 60 and RESULTS["sweep"]["rounds"] >= 3


@pytest.mark.parametrize("page, key", QUOTED)
def test_quoted_figure_is_the_benchmarks(page, key):
    assert bench_figures(RESULTS)[key] in (ROOT / page).read_text(), \
        f"{page} does not quote {bench_figures(RESULTS)[key]!r} (docs/benchmarks.json)"


@pytest.mark.parametrize("page", _pages(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_every_benchmark_figure_in_prose_is_known(page):
    """A number that looks like a benchmark figure is one of the figures computed from the JSON."""
    name = page.relative_to(ROOT).as_posix()
    known = [bench_figures(RESULTS)[key] for where, key in QUOTED if where == name]
    text = _prose(page)
    for known_text in known:
        text = text.replace(known_text, "")
    strays = [m.group(0) for m in BENCH_LIKE.finditer(text)]
    assert strays == [], f"{name}: benchmark-like figures not taken from docs/benchmarks.json: {strays}"


def test_variable_tables_are_the_model_descriptions():
    page = variable_tables.PAGE.read_text()
    assert variable_tables.page_with_tables(page) == page, "docs/variables.md is stale: python tools/variable_tables.py"


def test_variable_tables_list_every_variable():
    """Independently of the generator's formatting: every ScalarVariable name of every model
    appears as a row of its model's section."""
    import xml.etree.ElementTree as ET
    import build

    page = variable_tables.PAGE.read_text()
    sections = dict(re.findall(r"^## (\w+)\n(.*?)(?=^## |\Z)", page, flags=re.S | re.M))
    for model in build.MODELS:
        names = [v.get("name") for v in ET.parse(model.xml).getroot().iter("ScalarVariable")]
        rows = re.findall(r"^\| `([^`]+)` \|", sections[model.identifier], flags=re.M)
        assert rows == names, model.identifier


@pytest.mark.parametrize("label", ["Test command", "Quick test command"])
def test_readme_states_the_measured_test_time(label):
    """The lead measures the test command on 2 cores and writes the minutes here: a placeholder fails."""
    line = re.search(rf"^{label}: (\S+) minutes on 2 cores$", README.read_text(), flags=re.M)
    assert line, f"README has no line '{label}: N minutes on 2 cores'"
    assert re.fullmatch(r"\d+(\.\d+)?", line.group(1)), f"README's '{label}' line is a placeholder: {line.group(0)!r}"


def test_readme_is_a_manual():
    assert len(README.read_text().splitlines()) <= 250


def _slug(heading: str) -> str:
    """GitHub's anchor of a Markdown heading."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return text.replace(" ", "-")


# pages other branches of the same issue add; a link to them may dangle until they are merged
PENDING = {"docs/new_plant.md", "docs/model_descriptions.md"}


@pytest.mark.parametrize("page", _pages(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_links_resolve(page):
    text = page.read_text()
    broken = []
    for target in re.findall(r"\]\(([^)\s]+)\)", text):
        if re.match(r"[a-z]+://", target):
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        rel = file.relative_to(ROOT).as_posix() if file.is_relative_to(ROOT) else str(file)
        if not file.exists():
            if rel not in PENDING:
                broken.append(target)
            continue
        if anchor and file.suffix == ".md":
            anchors = {_slug(h) for h in re.findall(r"^#+ (.+)$", file.read_text(), flags=re.M)}
            if anchor not in anchors:
                broken.append(target)
    assert broken == [], f"{page.relative_to(ROOT)}: links that do not resolve: {broken}"


def test_nothing_points_outside_the_repository():
    """Code, comments and docs cite the repository's own docs, not a SPEC.md or ../shared; only the
    scripts and tests that run the outside FMI tools name the folder where CI keeps them
    (../shared/tools: scripts/test.sh puts them on PATH, tests/outside_tools.py says where to find them)."""
    try:
        files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                               check=True).stdout.split()
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: no list of the repository's files")
    me = Path(__file__).relative_to(ROOT).as_posix()
    hits = []
    for name in files:
        if name == me or not (ROOT / name).is_file():
            continue
        try:
            text = (ROOT / name).read_text()
        except UnicodeDecodeError:
            continue
        for number, line in enumerate(text.splitlines(), 1):
            tools_folder = "../shared/tools" in line and name.startswith(("scripts/", "tests/", ".ci/"))
            if "SPEC.md" in line or ("../shared" in line and not tools_folder):
                hits.append(f"{name}:{number}: {line.strip()}")
    assert hits == [], "\n".join(hits)


def test_manual_bad_input_example():
    """The README's bad-input example as it is written: FMPy's command line prints the FMU's
    refusal; the FMU's informational messages only with --debug-logging."""
    example = re.search(r"^\.venv/bin/fmpy (simulate dist/CartPole\.fmu .*)\n# (.+)$", README.read_text(), flags=re.M)
    assert example, "README has no fmpy bad-input example"
    args, message = example.group(1).split(), example.group(2)
    fmpy = Path(sys.executable).parent / "fmpy"
    plain = subprocess.run([str(fmpy), *args], cwd=ROOT, capture_output=True, text=True)
    debug = subprocess.run([str(fmpy), *args, "--debug-logging"], cwd=ROOT, capture_output=True, text=True)
    assert plain.returncode != 0 and debug.returncode != 0
    assert message in plain.stdout + plain.stderr and message in debug.stdout + debug.stderr
    assert "fmi2ExitInitializationMode failed" in plain.stdout + plain.stderr
    info = "[OK] fmi2Instantiate: instance of CartPole created"
    assert info in debug.stdout + debug.stderr and info not in plain.stdout + plain.stderr
