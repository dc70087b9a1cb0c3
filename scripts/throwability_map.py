"""Map where the arm can throw: target distance x height, under the actuator limits.

For every target on a grid the analytic planner (baselines.planning, default settings) plans
a throw from the home pose. The plot shows the peak planned torque where a throw exists and
blank where none does; the markdown lists the largest rectangle of throwable targets, which is
what ``throw_env.throw_arm_v0.THROWABLE_DISTANCE`` / ``THROWABLE_HEIGHT`` record.

    python scripts/throwability_map.py            # writes docs/results/throwability.{png,md}
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402

import throw_env  # noqa: E402, F401
from baselines.planning import ThrowPlanner  # noqa: E402

RESULTS = Path(__file__).resolve().parents[1] / "docs" / "results"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--step", type=float, default=0.025, help="grid step, m")
    parser.add_argument("--out", type=Path, default=RESULTS, help="output folder")
    args = parser.parse_args(argv)

    env = gym.make("ThrowArm-v0", target_distance_range=(0.5, 0.5), target_height_range=(0.1, 0.1))
    base = env.unwrapped
    planner = ThrowPlanner.from_env(env)
    q_home = base.model.key("home").qpos[:2].copy()
    xs = np.round(np.arange(0.20, 1.0 + 1e-9, args.step), 4)
    zs = np.round(np.arange(0.04, 0.50 + 1e-9, args.step), 4)
    peak = np.full((len(zs), len(xs)), np.nan)
    t0 = time.time()
    for i, z in enumerate(zs):
        for j, x in enumerate(xs):
            try:
                plan = planner.plan(np.array([x, z]), q_home)
            except ValueError:
                continue
            peak[i, j] = float(np.max(plan.peak_torque))
    elapsed = time.time() - t0
    ok = np.isfinite(peak)
    rect = _largest_rectangle(ok)
    args.out.mkdir(parents=True, exist_ok=True)
    _plot(xs, zs, peak, rect, args.out / "throwability.png")
    (i0, i1, j0, j1) = rect
    lines = [
        "# Throwability map",
        "",
        "Made by `python scripts/throwability_map.py` "
        f"(grid step {args.step} m, {ok.size} targets, {elapsed:.0f} s).",
        "Planner defaults: joint speed at release <= 75 % of the no-load speed, planned torque",
        "<= 70 % of the torque-speed limit, release by 0.7 s, from the `home` pose.",
        "",
        f"- throwable targets: {ok.sum()} of {ok.size}",
        f"- largest all-throwable rectangle: x in [{xs[j0]}, {xs[j1]}] m, "
        f"z in [{zs[i0]}, {zs[i1]}] m",
        f"- peak planned torque over throwable targets: {np.nanmin(peak):.2f}-"
        f"{np.nanmax(peak):.2f} N m (stall torque {base.torque_limit[0]} N m)",
        "",
        "![throwability](throwability.png)",
        "",
    ]
    (args.out / "throwability.md").write_text("\n".join(lines))
    print("\n".join(lines))


def _largest_rectangle(ok: np.ndarray) -> tuple[int, int, int, int]:
    """Indices (i0, i1, j0, j1) of the largest all-True axis-aligned rectangle (by area)."""
    best, best_area = (0, 0, 0, 0), -1
    n, m = ok.shape
    for i0 in range(n):
        for i1 in range(i0, n):
            rows = ok[i0 : i1 + 1].all(axis=0)
            j = 0
            while j < m:
                if not rows[j]:
                    j += 1
                    continue
                j0 = j
                while j < m and rows[j]:
                    j += 1
                area = (i1 - i0 + 1) * (j - j0)
                if area > best_area:
                    best, best_area = (i0, i1, j0, j - 1), area
    return best


def _plot(xs, zs, peak, rect, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(7, 4))
    step = xs[1] - xs[0]
    mesh = ax.pcolormesh(xs, zs, peak, shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="peak planned torque (N m)")
    i0, i1, j0, j1 = rect
    ax.add_patch(
        Rectangle(
            (xs[j0] - step / 2, zs[i0] - step / 2),
            xs[j1] - xs[j0] + step,
            zs[i1] - zs[i0] + step,
            fill=False,
            edgecolor="red",
            lw=2,
            label="largest throwable rectangle",
        )
    )
    ax.plot([0], [0.40], "ko", label="shoulder axis")
    ax.set_xlabel("target distance x from the shoulder axis (m)")
    ax.set_ylabel("target height z (m)")
    ax.set_title("Where ThrowArm can throw (blank: no feasible plan)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
