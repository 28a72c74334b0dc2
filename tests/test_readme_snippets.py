"""The README's Python snippets run as they are written, from a folder that holds the shipped scenarios."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
SNIPPETS = re.findall(r"```python\n(.*?)```", (ROOT / "README.md").read_text(encoding="utf-8"), flags=re.DOTALL)


def test_the_readme_has_its_snippets():
    assert len(SNIPPETS) == 2, "the README shows a Python API snippet and an RL snippet"


@pytest.mark.parametrize("code", SNIPPETS, ids=["python-api", "rl"])
def test_a_readme_snippet_runs(code, tmp_path, monkeypatch, capsys):
    pytest.importorskip("gymnasium")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")
    (tmp_path / "out").mkdir()
    exec(compile(code, "README.md", "exec"), {})
    score = float(capsys.readouterr().out.split()[0])  # each snippet prints a score first
    assert 0 < score <= 100
