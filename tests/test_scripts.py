"""Every script answers --help; the evaluation scripts run end to end on tiny budgets."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = sorted(Path("scripts").glob("*.py"))


@pytest.mark.parametrize("script", SCRIPTS, ids=[s.name for s in SCRIPTS])
def test_script_answers_help(script):
    out = subprocess.run(
        [sys.executable, str(script), "--help"], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "usage:" in out.stdout


def test_evaluate_baseline_writes_its_table(tmp_path):
    out = subprocess.run(
        [sys.executable, "scripts/evaluate_baseline.py", "--episodes", "2", "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    table = (tmp_path / "baseline.md").read_text()
    assert "| `realistic` | cartesian |" in table and "--episodes 2" in table
