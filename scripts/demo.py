"""ThrowArm's main job on embedded defaults: the baseline throws, then learned vs baseline.

    python scripts/demo.py              # what `make demo` runs (well under 2 minutes)
    python scripts/demo.py --no-record  # without writing recordings/demo.rrd

1. The analytic baseline (planning + joint-space feedback linearization) throws at a handful
   of targets in the nominal world and in the realistic one, and prints where each ball lands.
2. The shipped learned policies (``models/*.zip``) and the baseline throw on the same held-out
   realistic episodes; a table compares them.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
TARGETS = [(0.30, 0.05), (0.40, 0.20), (0.45, 0.10), (0.50, 0.30), (0.55, 0.05)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=40,
        help="held-out realistic episodes per policy in the comparison",
    )
    parser.add_argument(
        "--record",
        type=Path,
        default=ROOT / "recordings" / "demo.rrd",
        help="write the baseline's nominal throws to this Rerun .rrd file",
    )
    parser.add_argument(
        "--no-record", dest="record", action="store_const", const=None, help="do not record"
    )
    parser.add_argument(
        "--models",
        nargs="*",
        type=Path,
        default=None,
        help="SB3 zips to compare (default: every models/*.zip)",
    )
    args = parser.parse_args(argv)

    import gymnasium as gym
    import numpy as np

    import throw_env  # noqa: F401
    from agents.models import load_model, parse_model_name
    from baselines.evaluation import EVAL_SEED_START, Summary, evaluate, markdown_table, rollout
    from baselines.policy import AnalyticThrowPolicy

    t0 = time.time()
    recorder = None
    rows = []
    for preset in ("nominal", "realistic"):
        env = gym.make("ThrowArm-v0", preset=preset)
        policy = AnalyticThrowPolicy(env)
        if args.record is not None and preset == "nominal":
            from throw_env.recording import RerunRecorder

            args.record.parent.mkdir(parents=True, exist_ok=True)
            env = recorder = RerunRecorder(env, args.record, reference_fn=policy.reference)
        for k, target in enumerate(TARGETS):
            throw = rollout(env, policy, seed=k, options={"target": target})
            land = throw.landing_point
            rows.append(
                [
                    preset,
                    f"({target[0]:.2f}, {target[1]:.2f})",
                    f"({land[0]:.4f}, {land[1]:.3f})",
                    f"{throw.landing_error * 1000:.1f}",
                    "yes" if throw.is_success else "no",
                ]
            )
        env.close()
    print("Baseline throws (joint-space feedback linearization, planned from the target):\n")
    print(markdown_table(["preset", "target (m)", "landing (m)", "error (mm)", "hit"], rows))

    paths = sorted((ROOT / "models").glob("*.zip")) if args.models is None else args.models
    seeds = list(range(EVAL_SEED_START, EVAL_SEED_START + args.episodes))
    table = []
    base = Summary.of(
        evaluate(lambda: gym.make("ThrowArm-v0", preset="realistic"), AnalyticThrowPolicy, seeds)
    )
    table.append(["baseline (joint-space FL)", *base.row()[:3]])
    for path in paths:
        try:
            env_id, algo = parse_model_name(path)
            model = load_model(path, algo)
        except ValueError as exc:
            print(f"skipping {path}: {exc}", file=sys.stderr)
            continue
        s = Summary.of(
            evaluate(
                lambda env_id=env_id: gym.make(env_id, preset="realistic"),
                lambda _, model=model: model,
                seeds,
            )
        )
        table.append([f"{path.name}", *s.row()[:3]])
    print(f"\nRealistic preset, {len(seeds)} held-out episodes per policy (same seeds):\n")
    print(
        markdown_table(
            ["policy", "success [95 % CI]", "median error (mm)", "p90 error (mm)"], table
        )
    )
    if not paths:
        print("(no trained models in models/: train one with scripts/train.py)")
    if recorder is not None:
        print(
            f"\nrecorded the nominal throws to {args.record}: view with `rerun {args.record}` "
            f"(or `rerun --serve-web {args.record}` without a display)"
        )
    print(f"\ndemo finished in {time.time() - t0:.0f} s")
    return 0 if np.isfinite(base.median_error) else 1


if __name__ == "__main__":
    sys.exit(main())
