"""A sweep's point-task runs on fresh matches no run, design or setting has seen, with
intervals over matches for the paired differences between methods.

    python scripts/fresh_matches.py       # sweeps/match-ebr -> docs/results/match-ebr/fresh.md
    python scripts/fresh_matches.py --sweep sweeps/match-gated --conditions realistic --matches 50
    python scripts/fresh_matches.py --sweep sweeps/match-ebh --target near-high  # its conditions

Writes fresh.md and fresh.json (with --target: fresh-<set>.md and .json) into --out (default
docs/results/<the sweep's name>), nothing else. How: agents/fresh_matches.py's docstring.
"""

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

from agents import cli
from agents.fresh_matches import FreshConfig, main


def run(config: FreshConfig) -> None:
    print(main(config, progress=lambda text: print(text, file=sys.stderr, flush=True)))


if __name__ == "__main__":
    sys.exit(cli.main(FreshConfig, run))
