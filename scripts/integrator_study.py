"""Which integrator the accuracy needs: the analytic baseline's throws under RK4 (1 and 2 ms),
implicitfast and Euler (0.5 and 1 ms), each against a converged reference (RK4 at 0.1 ms) and
timed against today's RK4 at 1 ms, interleaved in one run (agents.integrators says how).

    python scripts/integrator_study.py --out docs/results/integrators.md   # 200 throws per row
    python scripts/integrator_study.py --throws 5                          # a quick look
"""

import os
import sys

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym

import agents
from agents import cli
from agents.integrators import StudyConfig, report
from agents.integrators import run as run_study
from agents.reporting import write_atomically

gym.register_envs(agents)


def run(config: StudyConfig) -> None:
    rows, elapsed = run_study(config, progress=lambda text: print(text, file=sys.stderr))
    text = report(rows, elapsed, config)
    if config.out is not None:
        write_atomically(config.out, text)
    print(text)


if __name__ == "__main__":
    sys.exit(cli.main(StudyConfig, run))
