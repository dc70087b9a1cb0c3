"""The match report from a sweep's saved runs (rliable IQM and CIs over training seeds).

    python scripts/match_report.py                  # sweeps/match-gated -> docs/results/match.md
    python scripts/match_report.py --sweep sweeps/match --out docs/results/match-ungated

What the cells are: agents/match_report.py's docstring.
"""

import dataclasses
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from agents import cli
from agents.match_report import match_report
from agents.reporting import RESULTS_DIR
from agents.sweep import PUBLISHED_SWEEP, SWEEPS_DIR


@dataclasses.dataclass
class Args:
    """The match report from a sweep's saved runs."""

    sweep: Path = SWEEPS_DIR / PUBLISHED_SWEEP
    """the sweep folder (scripts/sweep.py --name)"""
    out: Path = RESULTS_DIR
    """output folder"""
    eval_set: str = "test"
    """the set of evaluation matches the report is on (agents.sweep.EVAL_SETS)"""


def run(args: Args) -> None:
    print(match_report(args.sweep, args.out, args.eval_set))


if __name__ == "__main__":
    sys.exit(cli.main(Args, run))
