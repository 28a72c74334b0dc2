"""One version: pyproject.toml's, as installed, printed by --version, and listed in CHANGELOG.md."""

from __future__ import annotations

import importlib.metadata
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import rescue_des

ROOT = Path(__file__).resolve().parent.parent


def test_the_package_reports_the_installed_version():
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert rescue_des.__version__ == importlib.metadata.version("rescue_des") == pyproject["project"]["version"]


@pytest.mark.slow
def test_the_command_prints_it():
    out = subprocess.run([sys.executable, "-m", "rescue_des", "--version"], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == f"rescue-des {importlib.metadata.version('rescue_des')}"


def test_the_changelog_has_an_entry_for_it():
    changelog = (ROOT / "CHANGELOG.md").read_text()
    versions = re.findall(r"^## \[(\d+\.\d+\.\d+)\]", changelog, flags=re.MULTILINE)
    assert versions and versions[0] == rescue_des.__version__, "the newest CHANGELOG entry is the package's version"


def test_the_citation_file_names_it():
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(r"^version: (\S+)$", cff, flags=re.MULTILINE).group(1) == rescue_des.__version__


def test_the_version_is_answered_without_loading_the_command():
    """``--version`` loads neither the scenario model (pydantic) nor numpy nor the engine."""
    out = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "rescue_des", "--version"],
        capture_output=True,
        text=True,
        check=True,
    )
    loaded = {line.rsplit("|", 1)[-1].strip() for line in out.stderr.splitlines() if "|" in line}
    assert not loaded & {"pydantic", "numpy", "typer", "rescue_des.engine", "rescue_des.scenario"}
