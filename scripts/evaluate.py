"""Compare the analytic baseline with trained agents on the same held-out seeds.

    python scripts/evaluate.py                          # every models/*.zip, 200 episodes
    python scripts/evaluate.py --models models/ThrowArmResidual-v0__sac.zip --episodes 50

Every policy meets the same targets and perturbation draws (held-out seeds, above the
training seeds). Besides the full realistic preset it runs two ablations of it: only the joint
friction, damping and armature (they drain the swing's speed), and only drag, delay, ball mass
and torque noise (drag acts on the flight; the others disturb the swing in other ways), to
show what each residual fixes.

Writes ``docs/results/agents.md`` (table), ``landing_scatter.png`` and
``learning_curves.png``. SB3 zips are pickles: load only files you trust.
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

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"

_SWING_ONLY = {
    "air_density": 0.0,
    "delay_steps": 0,
    "ball_mass_scale": 1.0,
    "torque_noise": 0.0,
    "link_mass_scale": 1.0,
    "com_offset": 0.0,
}
_RELEASE_ONLY = {
    "damping": 0.0,
    "frictionloss": 0.0,
    "armature": 0.0,
    "link_mass_scale": 1.0,
    "com_offset": 0.0,
}
CONDITIONS = {
    "realistic": ("realistic", {}),
    "realistic: only friction, damping, armature": ("realistic", _SWING_ONLY),
    "realistic: only drag, delay, ball mass, torque noise": ("realistic", _RELEASE_ONLY),
    "nominal": ("nominal", {}),
}


@dataclasses.dataclass(frozen=True)
class Entry:
    """A policy to evaluate: the baseline (``model`` empty) or an SB3 zip."""

    label: str
    env_id: str
    controller: str = "joint"
    model: str = ""
    algo: str = ""


def _run(job: tuple[Entry, str, list[int]]) -> tuple[Entry, str, list[dict]]:
    entry, condition, seeds = job
    import gymnasium as gym

    import throw_env  # noqa: F401
    from agents.models import load_model
    from baselines.evaluation import evaluate
    from baselines.policy import AnalyticThrowPolicy

    preset, overrides = CONDITIONS[condition]

    def make_env():
        return gym.make(entry.env_id, preset=preset, perturbations=overrides or None)

    def make_policy(env):
        if entry.model:
            return load_model(Path(entry.model), entry.algo)
        return AnalyticThrowPolicy(env, controller=entry.controller)

    throws = evaluate(make_env, make_policy, seeds)
    return entry, condition, [dataclasses.asdict(t) for t in throws]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    parser.add_argument(
        "--models",
        nargs="*",
        type=Path,
        default=None,
        help="SB3 zips to evaluate (default: every models/*.zip)",
    )
    parser.add_argument("--episodes", type=int, default=200, help="episodes per policy, realistic")
    parser.add_argument(
        "--ablation-episodes",
        type=int,
        default=100,
        help="episodes per policy for the ablations and nominal (0: skip them)",
    )
    parser.add_argument("--workers", type=int, default=2, help="processes")
    parser.add_argument("--out", type=Path, default=RESULTS, help="output folder")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes {args.episodes}: must be >= 1")

    from agents.models import load_model, parse_model_name
    from baselines.evaluation import EVAL_SEED_START, Summary, Throw, markdown_table

    paths = sorted((ROOT / "models").glob("*.zip")) if args.models is None else args.models
    entries = [
        Entry("baseline, joint-space FL", "ThrowArm-v0", "joint"),
        Entry("baseline, Cartesian FL", "ThrowArm-v0", "cartesian"),
    ]
    records = {}
    for path in paths:
        try:
            env_id, algo = parse_model_name(path)
            load_model(path, algo)  # fail early with a clear message
        except ValueError as exc:
            sys.exit(f"error: {exc}")
        entries.append(Entry(_label(env_id, algo), env_id, model=str(path), algo=algo))
        record = Path(path).with_suffix(".json")
        records[str(path)] = json.loads(record.read_text()) if record.is_file() else {}

    jobs = []
    for condition in CONDITIONS:
        n = args.episodes if condition == "realistic" else args.ablation_episodes
        if n <= 0:
            continue
        seeds = list(range(EVAL_SEED_START, EVAL_SEED_START + n))
        jobs += [(e, condition, seeds) for e in entries]
    t0 = time.time()
    # spawn, not fork: forking a process that has loaded torch can deadlock its workers.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=args.workers, mp_context=context) as pool:
        results = list(pool.map(_run, jobs))
    elapsed = time.time() - t0

    summaries: dict[tuple[str, str], Summary] = {}
    throws_by: dict[tuple[str, str], list[Throw]] = {}
    for entry, condition, throws in results:
        ts = [Throw(**t) for t in throws]
        summaries[(entry.label, condition)] = Summary.of(ts)
        throws_by[(entry.label, condition)] = ts
    text = _report(args, entries, records, summaries, elapsed, markdown_table)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "agents.md").write_text(text)
    (args.out / "agents.json").write_text(
        json.dumps(
            {f"{k[0]} | {k[1]}": dataclasses.asdict(v) for k, v in summaries.items()}, indent=1
        )
    )
    _scatter(entries, throws_by, args.out / "landing_scatter.png")
    _curves(paths, args.out / "learning_curves.png")
    print(text)
    return 0


def _label(env_id: str, algo: str) -> str:
    kind = {
        "ThrowArmResidual-v0": "per-step torque residual",
        "ThrowArmReleaseResidual-v0": "per-throw release residual",
        "ThrowArm-v0": "from scratch",
    }[env_id]
    return f"{kind} ({algo.upper()})"


def _report(args, entries, records, summaries, elapsed, markdown_table) -> str:
    from baselines.evaluation import SUMMARY_HEADER

    base = summaries.get(("baseline, joint-space FL", "realistic"))
    lines = [
        "# Baseline vs learned residuals",
        "",
        f"Made by `python scripts/evaluate.py{_argstr(args)}` in {elapsed:.0f} s "
        f"({platform.machine()}, {os.cpu_count()} cores).",
        "Same held-out seeds for every policy (the same targets and perturbation draws).",
        "Ratio: the joint-space baseline's median error over the policy's, on the same condition.",
        "",
    ]
    for condition in CONDITIONS:
        rows = []
        ref = summaries.get(("baseline, joint-space FL", condition))
        for e in entries:
            s = summaries.get((e.label, condition))
            if s is None:
                continue
            rec = records.get(e.model, {})
            budget = (
                f"{rec['timesteps']:,} steps, {rec['wall_time_s'] / 60:.1f} min" if rec else "-"
            )
            ratio = (
                ref.median_error / s.median_error if ref and s.median_error > 0 else float("nan")
            )
            rows.append([e.label, budget, *s.row()[:3], f"{ratio:.2f}x"])
        if rows:
            n = next(s.n for (lbl, c), s in summaries.items() if c == condition)
            lines += [
                f"## {condition} ({n} episodes)",
                "",
                markdown_table(["policy", "training", *SUMMARY_HEADER[:3], "vs baseline"], rows),
                "",
            ]
    if base is not None:
        lines += [
            "Training budgets are env steps of the policy's own env: a per-throw residual step is",
            "a whole throw (about 135 control steps of the arm).",
            "",
        ]
    lines += [
        "![landing errors](landing_scatter.png)",
        "",
        "![learning curves](learning_curves.png)",
        "",
    ]
    return "\n".join(lines)


def _argstr(args) -> str:
    parts = []
    if args.models is not None:
        parts.append("--models " + " ".join(str(p) for p in args.models))
    if args.episodes != 200:
        parts.append(f"--episodes {args.episodes}")
    if args.ablation_episodes != 100:
        parts.append(f"--ablation-episodes {args.ablation_episodes}")
    return (" " + " ".join(parts)) if parts else ""


def _scatter(entries, throws_by, path: Path) -> None:
    """One panel per policy: landing x - target x against target distance, realistic."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    shown = [e for e in entries if throws_by.get((e.label, "realistic"))]
    cols = min(4, len(shown))
    rows = int(np.ceil(len(shown) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows), sharex=True, sharey=True)
    axes = np.atleast_1d(axes).ravel()
    for ax, e in zip(axes, shown, strict=False):
        ts = throws_by[(e.label, "realistic")]
        x = np.array([t.target[0] for t in ts])
        dx = np.array([t.landing_point[0] - t.target[0] for t in ts]) * 1000
        ax.axhspan(-50, 50, color="green", alpha=0.1)
        ax.axhline(0, color="k", lw=0.5)
        ax.scatter(x, np.clip(dx, -150, 150), s=6, alpha=0.6)
        ax.set_title(e.label, fontsize=8)
        ax.set_ylim(-155, 155)
    for ax in axes[len(shown) :]:
        ax.axis("off")
    fig.supxlabel("target distance (m)")
    fig.supylabel("landing x - target x (mm, clipped at 150)")
    fig.suptitle("Where the ball lands: realistic preset, held-out seeds (green: 5 cm radius)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _curves(paths, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from agents.models import parse_model_name

    fig, ax = plt.subplots(figsize=(7, 4))
    for p in paths:
        curve = Path(p).with_suffix(".evaluations.npz")
        if not curve.is_file():
            continue
        data = np.load(curve)
        env_id, algo = parse_model_name(Path(p))
        if "successes" not in data or not data["successes"].size:
            continue  # no success record: nothing comparable to plot
        y = data["successes"].mean(axis=1)
        ax.plot(data["timesteps"], y, marker=".", label=_label(env_id, algo))
    ax.set_xscale("log")
    ax.set_xlabel("env steps (log)")
    ax.set_ylabel("held-out success rate")
    ax.set_ylim(-0.02, 1.02)
    ax.set_title("Learning curves (EvalCallback on held-out seeds, realistic)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
