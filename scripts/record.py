"""Record episodes of a ThrowArm policy to a Rerun file, to watch the throws in the viewer.

    python scripts/record.py                                  # 5 nominal episodes, joint control
    python scripts/record.py --controller cartesian --preset realistic --episodes 10
    python scripts/record.py --policy models/ThrowArmReleaseResidual-v0__sac.zip --preset realistic
    rerun recordings/throwarm.rrd                             # view it
    rerun --serve-web recordings/throwarm.rrd                 # ... on a machine without a display

Episode k is reset with seed ``--seed + k``. What is logged (entity paths, timelines, the drawn
flight) is described in ``throw_env/recording.py``.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_OUT = ROOT / "recordings" / "throwarm.rrd"
PRESETS = ("nominal", "realistic", "hard")
CONTROLLERS = ("joint", "cartesian")


def make_policy(env: Any, args: argparse.Namespace) -> Any:
    """The analytic baseline to record: ``policy(obs) -> action`` for ``env``; its
    ``reference()`` gives the recorder the planned q_d to plot beside q."""
    from baselines.policy import AnalyticThrowPolicy

    return AnalyticThrowPolicy(env, controller=args.controller)


def build(args: argparse.Namespace) -> tuple[Any, Callable[[int], dict]]:
    """The recorder and a function that runs one recorded episode from a seed.

    - The baseline: ``RerunRecorder(ThrowArm-v0)`` driven by :func:`make_policy`.
    - A trained model on ``ThrowArm-v0`` (from scratch) or ``ThrowArmResidual-v0``: the recorder
      wraps that env (around the residual wrapper it logs base and residual torque apart).
    - A ``ThrowArmReleaseResidual-v0`` model: one env step is a whole throw, so the recorder
      sits inside the wrapper, around ThrowArm-v0, and sees every control step.
    """
    import gymnasium as gym

    import throw_env
    from agents.residual import RESIDUAL_ENV_DEFAULTS, ReleaseResidualWrapper

    if args.policy is None:
        env = gym.make("ThrowArm-v0", preset=args.preset)
        policy = make_policy(env, args)
        recorder = throw_env.RerunRecorder(env, args.out, reference_fn=policy.reference)
        return recorder, lambda seed: _run(recorder, lambda obs: policy(obs), seed)

    from agents.models import load_model, parse_model_name

    env_id, algo = parse_model_name(args.policy)
    model = load_model(args.policy, algo)

    def act(obs):
        return model.predict(obs, deterministic=True)[0]

    if env_id == "ThrowArmReleaseResidual-v0":
        inner = gym.make("ThrowArm-v0", preset=args.preset, **RESIDUAL_ENV_DEFAULTS)
        recorder = throw_env.RerunRecorder(inner, args.out)
        wrapper = ReleaseResidualWrapper(recorder)
        recorder.reference_fn = wrapper.base_policy.reference
        return recorder, lambda seed: _run(wrapper, act, seed)
    env = gym.make(env_id, preset=args.preset)
    reference = None
    if env_id == "ThrowArmResidual-v0":
        reference = env.get_wrapper_attr("base_policy").reference
    recorder = throw_env.RerunRecorder(env, args.out, reference_fn=reference)
    return recorder, lambda seed: _run(recorder, act, seed)


def _run(env: Any, act: Callable[[Any], Any], seed: int) -> dict:
    obs, _ = env.reset(seed=seed)
    steps = 0
    while True:
        obs, _, terminated, truncated, info = env.step(act(obs))
        steps += 1
        if terminated or truncated:
            info["steps"] = info.get("inner_steps", steps)
            return info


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
    parser.add_argument(
        "--policy",
        type=Path,
        default=None,
        help="a trained SB3 zip (models/{env_id}__{algo}.zip) to record instead of the baseline; "
        "SB3 zips are pickles: load only files you trust",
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
    try:
        args.out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(
            f"record.py: error: --out {args.out}: cannot create its directory ({exc})",
            file=sys.stderr,
        )
        return 2
    try:
        recorder, run_episode = build(args)
    except ValueError as exc:  # a bad --policy file
        print(f"record.py: error: {exc}", file=sys.stderr)
        return 2
    hits = 0
    try:
        for k in range(args.episodes):
            info = run_episode(args.seed + k)
            hits += bool(info["is_success"])
            print(
                f"episode {k} (seed {args.seed + k}): {info['steps']} steps, "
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
    who = args.policy.name if args.policy else f"baseline, {args.controller} controller"
    print(f"{hits}/{args.episodes} hits ({args.preset} preset, {who})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
