"""Where the basket's misses touch the rim: the static baseline and the classical update in
the match conditions they score least in.

    python scripts/rim_outs.py          # -> docs/results/basket-rim-outs.md

What the columns are: agents/rim_outs.py's docstring.
"""

import dataclasses
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from agents import cli
from agents.reporting import RESULTS_DIR
from agents.rim_outs import DEFAULT_CONDITIONS, rim_out_report


@dataclasses.dataclass
class Args:
    """Where the basket's misses touch the rim."""

    conditions: tuple[str, ...] = DEFAULT_CONDITIONS
    """match conditions (agents.conditions.MATCH_CONDITIONS)"""
    matches: int = 20
    """basket matches per method and condition (the tuning set's seeds)"""
    out: Path = RESULTS_DIR
    """output folder"""


def run(args: Args) -> None:
    print(rim_out_report(args.out, args.conditions, args.matches))


if __name__ == "__main__":
    sys.exit(cli.main(Args, run))
