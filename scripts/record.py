"""Record episodes of a ThrowArm policy to a Rerun file, to watch the throws in the viewer.

    python scripts/record.py                                  # 5 nominal episodes, joint control
    python scripts/record.py --controller cartesian --preset realistic --episodes 10
    rerun recordings/throwarm.rrd                             # view it
    rerun --serve-web recordings/throwarm.rrd                 # ... on a machine without a display

Episode k is reset with seed ``--seed + k``. What is logged (entity paths, timelines, the drawn
flight) is described in ``throw_env/recording.py``.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "recordings" / "throwarm.rrd"
PRESETS = ("nominal", "realistic", "hard")
CONTROLLERS = ("joint", "cartesian")


def make_policy(env: Any, args: argparse.Namespace) -> Any:
    """The policy to record: ``policy(obs) -> action`` for ``env``. If it also has a
    ``reference()`` returning the planned ``(q_d, ...)`` of its last action (as the analytic
    baseline does), the recorder plots q_d beside q.

    Only the analytic baseline for now; a trained model (``--policy models/X.zip``) would be
    loaded here and wrapped as ``lambda obs: model.predict(obs, deterministic=True)[0]``.
    """
    from baselines.policy import AnalyticThrowPolicy

    return AnalyticThrowPolicy(env, controller=args.controller)


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="View the file with `rerun PATH`, or `rerun --serve-web PATH` and a browser.",
    )
    parser.add_argument(
        "--controller", choices=CONTROLLERS, default="joint", help="baseline tracking controller"
    )
    parser.add_argument(
        "--preset", choices=PRESETS, default="nominal", help="simulator perturbation preset"
    )
    parser.add_argument("--episodes", type=int, default=5, help="episodes to record (>= 1)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first episode")
    parser.add_argument(
        "--out",
        type=Path,
        default=DEFAULT_OUT,
        help=f"output .rrd file (default: {DEFAULT_OUT.relative_to(ROOT)} in the repository)",
    )
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")
    if args.out.suffix != ".rrd":
        parser.error(f"--out {args.out}: must end in .rrd")
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    import gymnasium as gym

    import throw_env

    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(
            f"record.py: error: --out {args.out}: cannot create its directory ({exc})",
            file=sys.stderr,
        )
        return 2
    env = gym.make("ThrowArm-v0", preset=args.preset)
    policy = make_policy(env, args)
    reference_fn = getattr(policy, "reference", None)
    recorder = throw_env.RerunRecorder(env, args.out, reference_fn=reference_fn)
    hits = 0
    try:
        for k in range(args.episodes):
            obs, _ = recorder.reset(seed=args.seed + k)
            steps, done = 0, False
            while not done:
                obs, _, terminated, truncated, info = recorder.step(policy(obs))
                steps += 1
                done = terminated or truncated
            hits += bool(info["is_success"])
            print(
                f"episode {k} (seed {args.seed + k}): {steps} steps, "
                f"landing error {100 * info['landing_error']:.1f} cm, "
                f"{'hit' if info['is_success'] else 'miss'}"
            )
    except KeyboardInterrupt:
        print("interrupted: the episodes so far are saved", file=sys.stderr)
        return 130
    finally:
        recorder.close()
        print(f"wrote {args.out}")
        print(f"view it: rerun {args.out}")
        print(f"  without a display: rerun --serve-web {args.out}  (then open the printed URL)")
    print(f"{hits}/{args.episodes} hits ({args.preset} preset, {args.controller} controller)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
