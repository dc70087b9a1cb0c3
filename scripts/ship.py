"""Ship a finished run into models/: an SB3 run's model, record and learning curve, or an
empirical-Bayes sweep run's prior. What it replaces moves to models/archive/ first.

    python scripts/ship.py --run sweeps/match-eb/runs/empirical_bayes_adaptive__s0
    python scripts/ship.py --run runs/<env>__<algo>__<seed>__<time>   # a scripts/train.py run
"""

import dataclasses
import sys
from pathlib import Path

from agents import cli
from agents.files import portable_path
from agents.shipping import SHIP_DIR, ship


@dataclasses.dataclass
class Args:
    """Ship a finished run into models/."""

    run: Path
    """the run folder (scripts/train.py's, or a sweep's runs/<method>__s<seed>)"""
    models_dir: Path = SHIP_DIR
    """where it goes"""


def run(args: Args) -> None:
    print(f"shipped {portable_path(ship(args.run, args.models_dir))}")


if __name__ == "__main__":
    sys.exit(cli.main(Args, run))
