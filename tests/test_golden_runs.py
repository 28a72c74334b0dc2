"""The golden runs: every reference run of ``tests/golden_runs.json`` gives what the table says.

A row that changed is a change of the model: if it is meant, remake the table with
``python bench/golden.py --write``, bump the minor version and say so in the CHANGELOG
(CONTRIBUTING.md, Tests). Rows on the RoboCup Rescue sample maps skip when the maps are absent.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _load_golden():
    spec = importlib.util.spec_from_file_location("golden", REPO / "bench" / "golden.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["golden"] = module  # dataclasses look their module up while the file runs
    try:
        spec.loader.exec_module(module)
    finally:
        sys.modules.pop("golden", None)
    return module


golden = _load_golden()
TABLE = golden.read_table()


def test_the_table_holds_exactly_the_rows_of_the_script():
    assert list(TABLE) == [row.name for row in golden.ROWS], golden.failure_message(
        {"rows": [f"table {list(TABLE)} -> script {[row.name for row in golden.ROWS]}"]}
    )


@pytest.mark.parametrize("row", golden.ROWS, ids=[row.name for row in golden.ROWS])
def test_golden_run(row):
    why = golden.missing_map(row)
    if why:
        pytest.skip(f"golden row {row.name} not run: {why}")
    changed = golden.differences(TABLE.get(row.name), golden.run_row(row))
    assert not changed, golden.failure_message({row.name: changed})
