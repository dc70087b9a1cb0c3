"""The noise floor of the point task's landing error: the sweep's test matches rebuilt throw by
throw, each throw thrown again with only its per-throw noise (the torque noise, the gripper's
release jitter) redrawn.

    python scripts/noise_floor.py                                   # -> docs/results/noise-floor.md
    python scripts/noise_floor.py --matches 2 --replications 3 --out /tmp/floor   # a quick look

Writes noise-floor.md and noise-floor.json into --out, nothing else. How: agents/noise_floor.py's
docstring.
"""

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

from agents import cli
from agents.noise_floor import NoiseFloorConfig, main


def run(config: NoiseFloorConfig) -> None:
    print(main(config, progress=lambda text: print(text, file=sys.stderr, flush=True)))


if __name__ == "__main__":
    sys.exit(cli.main(NoiseFloorConfig, run))
