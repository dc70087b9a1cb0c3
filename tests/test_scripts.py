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


def test_residual_env_trains_under_rl_zoo(tmp_path):
    """`python -m rl_zoo3.train --gym-packages throw_env` builds the env from our YAML."""
    pytest.importorskip("rl_zoo3")
    out = subprocess.run(
        [
            sys.executable, "-m", "rl_zoo3.train", "--algo", "sac",
            "--env", "ThrowArmReleaseResidual-v0", "--gym-packages", "throw_env",
            "-conf", "hyperparams/sac.yml", "-n", "20", "--eval-freq", "-1",
            "--log-folder", str(tmp_path), "--seed", "3",
        ],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert (
        tmp_path / "sac" / "ThrowArmReleaseResidual-v0_1" / "ThrowArmReleaseResidual-v0.zip"
    ).is_file()


def test_demo_runs_and_its_recording_verifies(tmp_path):
    rrd = tmp_path / "demo.rrd"
    out = subprocess.run(
        [sys.executable, "scripts/demo.py", "--episodes", "2", "--record", str(rrd)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Baseline throws" in out.stdout and "| nominal | (0.30, 0.05) |" in out.stdout
    rerun = Path(sys.executable).parent / "rerun"
    verify = subprocess.run(
        [str(rerun), "rrd", "verify", str(rrd)], capture_output=True, text=True, timeout=120
    )
    assert verify.returncode == 0, verify.stderr


@pytest.mark.parametrize("model", sorted(Path("models").glob("ThrowArm*Residual-v0__*.zip"))[:2])
def test_record_a_learned_policy(model, tmp_path):
    rrd = tmp_path / "learned.rrd"
    out = subprocess.run(
        [sys.executable, "scripts/record.py", "--policy", str(model), "--episodes", "1",
         "--preset", "realistic", "--out", str(rrd)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    rerun = Path(sys.executable).parent / "rerun"
    verify = subprocess.run([str(rerun), "rrd", "verify", str(rrd)], capture_output=True, text=True)
    assert verify.returncode == 0, verify.stderr
