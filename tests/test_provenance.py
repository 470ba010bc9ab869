"""generationDateAndTime and generationTool of every packaged model description (tools/provenance.py):
stamped at packaging from the last commit's date, so that two builds of a commit are identical."""

from __future__ import annotations

import os
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from datetime import datetime, timezone

import pytest
from fmpy import read_model_description

from conftest import DIST, ROOT
import provenance  # tools/provenance.py

# runs none of the build's C code: the sanitizer suite leaves it out (pyproject.toml's markers)
pytestmark = pytest.mark.python_only

FMUS = ["CartPole.fmu", "CartPoleController.fmu", "fmi3/CartPole.fmu", "fmi3/CartPoleController.fmu"]


def expected_date() -> str:
    """Independently of tools/provenance.py: $SOURCE_DATE_EPOCH, else git's date of HEAD, else 2020-01-01."""
    if os.environ.get("SOURCE_DATE_EPOCH"):
        stamp = datetime.fromtimestamp(int(os.environ["SOURCE_DATE_EPOCH"]), timezone.utc)
    else:
        done = subprocess.run(["git", "-C", str(ROOT), "show", "-s", "--format=%cI", "HEAD"], capture_output=True,
                              text=True)
        stamp = (datetime.fromisoformat(done.stdout.strip()).astimezone(timezone.utc) if done.returncode == 0
                 else datetime(2020, 1, 1, tzinfo=timezone.utc))
    return stamp.strftime("%Y-%m-%dT%H:%M:%SZ")


@pytest.mark.parametrize("name", FMUS)
def test_packaged_description_says_when_and_by_what(name, fmu_path):
    with zipfile.ZipFile(DIST / name) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert root.get("generationTool") == "CartPole build.py"
    assert root.get("generationDateAndTime") == expected_date()
    # what `fmpy info` shows as Generation Date
    assert read_model_description(str(DIST / name)).generationDateAndTime == expected_date()


def test_repository_xml_leaves_the_date_to_packaging():
    for xml in (ROOT / "modelDescription.xml", ROOT / "fmu_src" / "controller" / "modelDescription.xml"):
        assert ET.parse(xml).getroot().get("generationDateAndTime") is None, xml


def test_stamp_changes_only_the_date():
    original = (ROOT / "modelDescription.xml").read_bytes()
    stamped = provenance.stamp(original, "2001-02-03T04:05:06Z")
    line = b'\n  generationDateAndTime="2001-02-03T04:05:06Z"'
    assert stamped.count(line) == 1 and stamped.replace(line, b"") == original
    again = provenance.stamp(stamped, "2011-12-13T14:15:16Z")   # replaced, not added twice
    assert again == stamped.replace(b"2001-02-03T04:05:06Z", b"2011-12-13T14:15:16Z")
    bare = b'<?xml version="1.0"?>\n<fmiModelDescription fmiVersion="2.0" modelName="M"/>\n'
    root = ET.fromstring(provenance.stamp(bare, "2001-02-03T04:05:06Z"))
    assert root.get("generationTool") == "CartPole build.py"
    assert root.get("generationDateAndTime") == "2001-02-03T04:05:06Z"


def test_date_without_git_is_fixed(tmp_path, monkeypatch):
    """A tree that is no git checkout (a tarball, a copy) gets the fixed date, or $SOURCE_DATE_EPOCH."""
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    provenance.generation_epoch.cache_clear()
    try:
        assert provenance.generation_date(tmp_path) == "2020-01-01T00:00:00Z"
        monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
        provenance.generation_epoch.cache_clear()
        assert provenance.generation_date(tmp_path) == "2023-11-14T22:13:20Z"
        monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
        provenance.generation_epoch.cache_clear()
        with pytest.raises(ValueError, match="SOURCE_DATE_EPOCH"):
            provenance.generation_date(tmp_path)
    finally:
        provenance.generation_epoch.cache_clear()
