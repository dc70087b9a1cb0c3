"""Evaluate the analytic baseline (both controllers) on every preset, same seeds for all.

    python scripts/evaluate_baseline.py                 # 200 episodes per cell, 2 processes
    python scripts/evaluate_baseline.py --episodes 20   # a quick look

Writes ``docs/results/baseline.md`` (and ``baseline.json``) with the command that made it.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import multiprocessing
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"
PRESETS = ("nominal", "realistic", "hard")
CONTROLLERS = ("joint", "cartesian")


def _cell(args: tuple[str, str, list[int]]) -> tuple[str, str, list[dict]]:
    preset, controller, seeds = args
    import gymnasium as gym

    import throw_env  # noqa: F401
    from baselines.evaluation import evaluate
    from baselines.policy import AnalyticThrowPolicy

    throws = evaluate(
        lambda: gym.make("ThrowArm-v0", preset=preset),
        lambda env: AnalyticThrowPolicy(env, controller=controller),
        seeds,
    )
    return preset, controller, [dataclasses.asdict(t) for t in throws]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--episodes", type=int, default=200, help="episodes per preset x controller"
    )
    parser.add_argument("--workers", type=int, default=2, help="processes")
    parser.add_argument("--out", type=Path, default=RESULTS, help="output folder")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")

    from baselines.evaluation import (
        EVAL_SEED_START,
        SUMMARY_HEADER,
        Summary,
        Throw,
        markdown_table,
    )

    seeds = list(range(EVAL_SEED_START, EVAL_SEED_START + args.episodes))
    jobs = [(p, c, seeds) for p in PRESETS for c in CONTROLLERS]
    t0 = time.time()
    # spawn, not fork: forking a process that has loaded torch can deadlock its workers.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=context) as pool:
        results = list(pool.map(_cell, jobs))
    elapsed = time.time() - t0

    rows, raw = [], {}
    for preset, controller, throws in results:
        summary = Summary.of([Throw(**t) for t in throws])
        rows.append([f"`{preset}`", controller, *summary.row()])
        raw[f"{preset}/{controller}"] = {"summary": dataclasses.asdict(summary), "throws": throws}
    command = "python scripts/evaluate_baseline.py" + (
        f" --episodes {args.episodes}" if args.episodes != 200 else ""
    )
    text = "\n".join(
        [
            "# Analytic baseline: planning + feedback linearization",
            "",
            f"Made by `{command}` in {elapsed:.0f} s on {platform.node() or 'this machine'} "
            f"({os.cpu_count()} cores, Python {platform.python_version()}).",
            f"{args.episodes} episodes per row, seeds {seeds[0]}-{seeds[-1]}: the same targets "
            "and perturbation draws for both controllers within a preset.",
            "Success: landing within 5 cm of the target. Peak torque: largest |tau| applied",
            "before release. Saturated: steps where the servo model clipped the torque.",
            "",
            markdown_table(["preset", "controller", *SUMMARY_HEADER], rows),
            "",
        ]
    )
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "baseline.md").write_text(text)
    (args.out / "baseline.json").write_text(json.dumps(raw, indent=1))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
