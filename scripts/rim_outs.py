"""Where the basket's misses touch the rim: the static baseline and the classical update in
the match conditions they score least in, and both with a later release in every condition.

    python scripts/rim_outs.py          # -> docs/results/basket-rim-outs.md

What the columns are: agents/rim_outs.py's docstring.
"""

import dataclasses
import os
import sys
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

from agents import cli
from agents.conditions import MATCH_CONDITIONS
from agents.reporting import RESULTS_DIR
from agents.rim_outs import DEFAULT_CONDITIONS, rim_out_report


@dataclasses.dataclass
class Args:
    """Where the basket's misses touch the rim."""

    conditions: tuple[str, ...] = DEFAULT_CONDITIONS
    """match conditions diagnosed in full (agents.conditions.MATCH_CONDITIONS)"""
    delay_conditions: tuple[str, ...] = tuple(MATCH_CONDITIONS)
    """match conditions played with constant release delays"""
    matches: int = 20
    """basket matches per method and condition (the tuning set's seeds)"""
    out: Path = RESULTS_DIR
    """output folder"""


def run(args: Args) -> None:
    print(
        rim_out_report(
            args.out, args.conditions, args.matches, delay_conditions=args.delay_conditions
        )
    )


if __name__ == "__main__":
    sys.exit(cli.main(Args, run))
