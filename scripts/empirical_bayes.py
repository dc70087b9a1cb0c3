"""An empirical-Bayes adaptive update for matches, against the static baseline and the classical
update on the sweep's held-out matches: a prior over robots learned from training robots.

    python scripts/empirical_bayes.py                          # -> docs/results/empirical-bayes.md
    python scripts/empirical_bayes.py --seeds 0 --robots 20 --matches 3 --out /tmp/eb   # a quick look

Writes empirical-bayes.md and empirical-bayes.json into --out, nothing else. How:
agents/empirical_bayes.py's docstring.
"""

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

from agents import cli
from agents.empirical_bayes import EmpiricalBayesConfig, main


def run(config: EmpiricalBayesConfig) -> None:
    print(main(config, progress=lambda text: print(text, file=sys.stderr, flush=True)))


if __name__ == "__main__":
    sys.exit(cli.main(EmpiricalBayesConfig, run))
