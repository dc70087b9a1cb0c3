"""Where the basket's misses touch the rim (``docs/results/basket-rim-outs.md``): a diagnosis of
the throws a policy loses to the rim in a match condition.

For each method (the static baseline and the classical update, :mod:`agents.adaptive`) the
report plays ``matches`` held-out basket matches of a condition (the tuning set's seeds,
``agents.sweep.EVAL_SETS["tuning"]``: the matches the sweep's settings were chosen on, so that
nothing here informs a test-set number) and counts every throw's outcome. For each ``rim_out``
throw it reads, at the ball's first rim touch (``info["touches"]``), its centre's position
from the recorded flight (``info["flight"]``, sampled every control step; linear
interpolation to the touch time):

- ``dx``: along x from the hoop's centre, mm (negative: the near side, towards the robot);
- ``dz``: above the rim's plane, mm (negative: below it);
- whether the ball was rising (its height grew over the flight sample around the touch);
- whether the throw also came down through the rim's plane (``landed_at == "target"``: the
  free flight from just before the touch would have, ``throw_env.basket.BasketEvents``), which
  is what a match's history marks as landed, so the classical update uses its offset as if
  the ball had come down there.

And, for scored and rim-out throws apart, the flight's apex above the rim's plane (mm): a ball
that peaks just above the rim meets the near rim on its way up.

Then the share the classical update scores with a constant change of the release angle added
to each of its throws (:data:`ANGLE_CHANGES`, rad; the match's angle action, which the update
leaves at zero): whether a steeper or flatter arc alone would save those throws. The angle is a
re-planned swing, and the env shrinks a change that breaks a limit of it.

Last, in every match condition, the share each method scores with a constant delay of the
release added to its throws (:data:`TIME_CHANGES`, s; the match's time action: the same swing,
the grip opened whole control steps later), and the release angle (deg above the horizontal,
median) the ball leaves the hand at. A release later on the same swing leaves with the hand's
velocity turned further up: it steepens the arc without asking the arm for anything.

And what seeing the arc is worth: the classical update with the arc hold (the match env's
``base="arc_hold"``, ``agents/adaptive.py``), fed the direction of the hand's velocity at each
release (a real arm's encoders give it; here it is the simulator's) and the plan. A release
that comes out flatter than the model predicts for it delays the next one by as much as the
model says turns the hand that far up.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from agents.adaptive import hand_angle
from agents.conditions import MATCH_CONDITIONS
from agents.reporting import Provenance, markdown_table, write_report
from throw_env import validation
from throw_env.basket import OUTCOMES
from throw_env.errors import settings_check

#: The methods diagnosed: the two classical ones (no model to load).
METHODS = ("static", "newton")
#: The conditions the report diagnoses by default: where the classical update scores least
#: (large damping) and where it scores less than the static baseline (the bus delay).
DEFAULT_CONDITIONS = ("held-out: joint damping 0.15 alone", "held-out: bus delay 3 steps alone")
REPORT = "basket-rim-outs.md"
#: Constant release-angle changes tried on top of the classical update, rad (the match env's
#: full angle range is +-0.1 rad by default).
ANGLE_CHANGES = (-0.1, -0.05, 0.0, 0.05, 0.1)
#: Constant release delays tried on every method, s (two and four control steps of 4 ms; the
#: match env's full time range is +-16 ms by default).
TIME_CHANGES = (0.0, 0.008, 0.016)
TOUCH_HEADER = (
    "method, condition", "rim-outs", "dx (mm)", "dz (mm)", "rising", "below the rim's plane",
    "crossed",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class RimTouch:
    """A rim-out throw at its first rim touch (module docstring): ``dx``, ``dz`` in mm."""

    dx: float
    dz: float
    rising: bool
    crossed: bool


def first_rim_touch(info: dict[str, Any]) -> RimTouch | None:
    """The ball at its first rim touch, from one basket throw's final ``info``; None if it
    never touched the rim."""
    times = [t for t, kind in info["touches"] if kind == "rim"]
    if not times:
        return None
    t = times[0]
    flight = info["flight"]
    ts, points = np.asarray(flight.times), np.asarray(flight.points)
    x, z = np.interp(t, ts, points[:, 0]), np.interp(t, ts, points[:, 1])
    k = int(np.clip(np.searchsorted(ts, t), 1, len(ts) - 1))  # the sample after the touch
    hoop = np.asarray(info["hoop"])
    return RimTouch(
        dx=1e3 * float(x - hoop[0]),
        dz=1e3 * float(z - hoop[1]),
        rising=bool(points[k, 1] > points[k - 1, 1]),
        crossed=info.get("landed_at") == "target",
    )


def apex_above_rim(info: dict[str, Any]) -> float:
    """The highest recorded point of the flight above the rim's plane, mm."""
    return 1e3 * float(np.max(np.asarray(info["flight"].points)[:, 1]) - info["hoop"][1])


def play_arc_hold(
    condition: str, matches: int, first_seed: int
) -> tuple[list[dict[str, Any]], int]:
    """Every throw's final ``info`` of ``matches`` basket matches of the classical update with
    the arc hold (the match env's ``base="arc_hold"`` and a zero action) in ``condition``
    (seeded as :func:`play`), and the throws whose hold the time action's range cut (their
    base time action at its bound of 1 with a hold asked)."""
    zero = np.zeros(3, np.float32)
    throws = _play_matches(condition, matches, first_seed, lambda env: lambda obs: zero, "arc_hold")
    clipped = sum(t["release_hold"] > 0.0 and t["base_action"][2] >= 1.0 for t in throws)
    return throws, int(clipped)


def _play_matches(
    condition: str, matches: int, first_seed: int, policy: Any, base: str = "static"
) -> list[dict[str, Any]]:
    """Every throw's final ``info`` of ``matches`` basket matches in ``condition`` (the match
    env's ``base``), match ``k`` seeded ``first_seed + k``, played by ``policy(env)``, the
    action for an observation.

    Raises:
        ConfigError: for a ``condition`` not in :data:`agents.conditions.MATCH_CONDITIONS`.
    """
    import gymnasium as gym

    from agents.sweep import match_env_kwargs
    from baselines.evaluation import play_episode

    with settings_check():
        validation.choice("condition", condition, list(MATCH_CONDITIONS))
    env = gym.make("ThrowArmMatch-v0", **match_env_kwargs(condition, "basket"), base=base)
    act = policy(env)
    throws: list[dict[str, Any]] = []
    try:
        for k in range(matches):
            obs, _ = env.reset(seed=first_seed + k)
            play_episode(env, act, obs, on_step=throws.append)
    finally:
        env.close()
    return throws


def release_angle(info: dict[str, Any]) -> float:
    """The direction the ball left the hand in, degrees above the horizontal."""
    return math.degrees(hand_angle(info["release_velocity"]))


def play(
    method: str,
    condition: str,
    matches: int,
    first_seed: int,
    angle_change: float = 0.0,
    time_change: float = 0.0,
) -> list[dict[str, Any]]:
    """Every throw's final ``info`` of ``matches`` basket matches of ``method`` in
    ``condition``, match ``k`` seeded ``first_seed + k`` (the sweep's seeding: the same
    robots and hoops for every method); ``angle_change`` (rad) is added to every throw's
    release angle and ``time_change`` (s) to its release time (through the match's angle and
    time actions).

    Raises:
        ConfigError: for a ``method`` not in :data:`METHODS` or a ``condition`` not in
            :data:`agents.conditions.MATCH_CONDITIONS`.
    """
    from agents.adaptive import NewtonAdaptivePolicy

    with settings_check():
        validation.choice("method", method, METHODS)

    def policy(env: Any) -> Any:
        base: Any = (
            NewtonAdaptivePolicy(env)
            if method == "newton"
            else (lambda obs: np.zeros(3, np.float32))
        )
        residual = env.unwrapped.residual
        tilt = np.array(
            [0.0, angle_change / residual.max_angle_change, time_change / residual.max_time_change]
        )
        return lambda obs: np.clip(base(obs) + tilt, -1.0, 1.0)

    return _play_matches(condition, matches, first_seed, policy)


def _range(values: Sequence[float]) -> str:
    if not values:
        return "-"
    return f"{np.median(values):.0f} [{min(values):.0f}, {max(values):.0f}]"


def _share(flags: Sequence[bool]) -> str:
    return f"{sum(flags)} of {len(flags)}" if flags else "-"


def rows_of(method: str, condition: str, throws: Sequence[dict[str, Any]]) -> dict[str, list[str]]:
    """The report's three rows for one method and condition: outcomes, rim touches, apexes."""
    outcomes = [str(t["outcome"]) for t in throws]
    scored = [t for t in throws if t["scored"]]
    rim_outs = [t for t in throws if t["outcome"] == "rim_out"]
    touches = [r for r in map(first_rim_touch, rim_outs) if r is not None]
    name = f"{method}, {condition}"
    return {
        "outcomes": [
            name,
            str(len(throws)),
            f"{100 * len(scored) / max(1, len(throws)):.1f} %",
            *(str(outcomes.count(o)) for o in OUTCOMES),
        ],
        "touches": [
            name,
            str(len(touches)),
            _range([r.dx for r in touches]),
            _range([r.dz for r in touches]),
            _share([r.rising for r in touches]),
            _share([r.dz < 0 for r in touches]),
            _share([r.crossed for r in touches]),
        ],
        "apex": [
            name,
            _range([apex_above_rim(t) for t in scored]),
            _range([apex_above_rim(t) for t in rim_outs]),
        ],
    }


def delayed_row(
    condition: str, matches: int, first_seed: int, played: dict[tuple[str, str], Any]
) -> list[str]:
    """The report's row of ``condition`` for the release delays (:data:`TIME_CHANGES`): per
    method and delay, the share scored, the median release angle (deg above the horizontal)
    and the throws whose correction was shrunk; ``played`` holds the matches played without a
    delay, by ``(method, condition)`` (those missing are added)."""
    cells = []
    for method in METHODS:
        for delay in TIME_CHANGES:
            if delay == 0.0 and (method, condition) not in played:
                played[method, condition] = play(method, condition, matches, first_seed)
            throws = (
                played[method, condition]
                if delay == 0.0
                else play(method, condition, matches, first_seed, time_change=delay)
            )
            scored = 100 * sum(t["scored"] for t in throws) / len(throws)
            angle = np.median([release_angle(t) for t in throws])
            shrunk = sum(t["correction_shrunk"] for t in throws)
            cells.append(f"{scored:.0f} % ({angle:.1f}; {shrunk})")
    return [condition, *cells]


def arc_hold_row(
    condition: str, newton: Sequence[dict[str, Any]], arc: tuple[list[dict[str, Any]], int]
) -> list[str]:
    """The report's row of ``condition`` for the arc hold (:func:`play_arc_hold`) against the
    classical update it adds to (the throws of the same matches): the share scored on throws
    2-5 and on every throw, the median release angle of throws 2-5 (deg above the horizontal),
    and the throws whose delay was clipped."""
    held, clipped = arc
    both = [(throws, [t for t in throws if t["throw"] > 0]) for throws in (newton, held)]
    scored = [
        f"{100 * np.mean([t['scored'] for t in later]):.0f} % "
        f"({100 * np.mean([t['scored'] for t in throws]):.0f} %)"
        for throws, later in both
    ]
    angles = [f"{np.median([release_angle(t) for t in later]):.1f}" for _, later in both]
    return [condition, *scored, *angles, str(clipped)]


def rim_out_report(
    out_dir: Path,
    conditions: Sequence[str] = DEFAULT_CONDITIONS,
    matches: int = 20,
    argv: Sequence[str] | None = None,
    delay_conditions: Sequence[str] = tuple(MATCH_CONDITIONS),
) -> str:
    """Play, diagnose and write ``out_dir/basket-rim-outs.md``; returns its text.
    ``conditions`` are diagnosed in full, ``delay_conditions`` played with release delays.

    Raises:
        ConfigError: for a condition not in :data:`agents.conditions.MATCH_CONDITIONS` or a
            ``matches`` below 1, before anything is played.
    """
    from agents.sweep import EVAL_SETS

    with settings_check():
        for condition in (*conditions, *delay_conditions):
            validation.choice("condition", condition, list(MATCH_CONDITIONS))
        validation.integer("matches", matches, minimum=1)
    provenance = Provenance.now(argv)
    first_seed = EVAL_SETS["tuning"].seed
    played = {
        (method, condition): play(method, condition, matches, first_seed)
        for condition in conditions
        for method in METHODS
    }
    tables: dict[str, list[list[str]]] = {"outcomes": [], "touches": [], "apex": []}
    for (method, condition), throws in played.items():
        for key, row in rows_of(method, condition, throws).items():
            tables[key].append(row)
    tilted = []
    for condition in conditions:
        shares = []
        for angle in ANGLE_CHANGES:
            throws = (  # no change: the classical update's matches, played above
                played["newton", condition]
                if angle == 0.0
                else play("newton", condition, matches, first_seed, angle)
            )
            applied = np.median([t["correction"].angle_offset for t in throws])
            scored = 100 * sum(t["scored"] for t in throws) / len(throws)
            shares.append(f"{scored:.1f} % ({applied:+.3f})")
        tilted.append([condition, *shares])
    delayed = [delayed_row(c, matches, first_seed, played) for c in delay_conditions]
    held = [
        arc_hold_row(c, played["newton", c], play_arc_hold(c, matches, first_seed))
        for c in delay_conditions
    ]
    delay_header = [
        "condition",
        *(f"{method}, +{1e3 * delay:.0f} ms" for method in METHODS for delay in TIME_CHANGES),
    ]
    text = "\n".join(
        [
            "# Where the basket's misses touch the rim",
            "",
            provenance.line(),
            "",
            f"{matches} basket matches of 5 throws per method and condition, the tuning set's "
            f"seeds ({first_seed} + k: the sweep's, so the same robots and hoops for both "
            "methods). What the columns mean: `agents/rim_outs.py`'s docstring.",
            "",
            "## Outcomes (every throw, the first included)",
            "",
            markdown_table(
                ["method, condition", "throws", "scored", *OUTCOMES], tables["outcomes"]
            ),
            "",
            "## The rim-outs at their first rim touch",
            "",
            "dx: from the hoop's centre along x (negative: the near side); dz: above the rim's "
            "plane; median [min, max], mm. *crossed*: the throw's history entry says it came "
            "down through the rim's plane, so the classical update takes its offset as a "
            "landing.",
            "",
            markdown_table(TOUCH_HEADER, tables["touches"]),
            "",
            "## The flight's apex above the rim's plane (mm, median [min, max])",
            "",
            markdown_table(["method, condition", "scored", "rim-out"], tables["apex"]),
            "",
            "## The classical update with a constant release-angle change",
            "",
            "The share scored, every throw of the same matches, with the change (rad) added to "
            "each throw's release angle; in brackets the median change as applied (rad): the "
            "env shrinks a correction that breaks a limit of the swing or the throw "
            '(`info["correction_shrunk"]`).',
            "",
            markdown_table(["condition", *(f"{a:+.2f} rad" for a in ANGLE_CHANGES)], tilted),
            "",
            "## Every method with a constant release delay, in every condition",
            "",
            "The share scored, every throw of the same matches, with the grip opened the delay "
            "later (the match's time action, added to the method's own); in brackets the "
            "median release angle, degrees above the horizontal, and the throws whose "
            "correction the env shrank for breaking a limit. A damped arm lags its plan and "
            "lets go on a flatter arc than a realistic one; a later release turns the hand's "
            "velocity further up. Neither method asks for it: the static baseline corrects "
            "nothing, and the classical update shifts the release only as far as centring the "
            "landing point needs, and a flat arc and a steep one can land alike "
            "(`agents/adaptive.py`).",
            "",
            markdown_table(delay_header, delayed),
            "",
            "## What seeing the arc is worth: the classical update with an arc hold",
            "",
            'The match env\'s `base="arc_hold"` (`agents/adaptive.py`): the classical update, '
            "and after each throw the direction of the hand's velocity at the release (a real "
            "arm's encoders give it; here it is the simulator's) against the one the plan "
            "predicted; a "
            "flatter release delays the next throws' release by the control steps the plan "
            "says turn the hand that far up. The same matches as above. Share scored on "
            "throws 2-5 (every throw in brackets: the first throw is the classical update's, "
            "which knows nothing yet), the median release angle of throws 2-5, deg, and the "
            "throws whose delay the time action's range cut (+-16 ms, the classical update's "
            "own shift included). The static and classical bases' observations do not hold "
            'the release angle; `base="arc_hold"` adds its mean lag. The rule\'s one '
            "setting (correct flatter arcs only) was read off the table above, on these "
            "matches.",
            "",
            markdown_table(
                [
                    "condition",
                    "classical: scored",
                    "with the arc hold: scored",
                    "classical: angle",
                    "with the arc hold: angle",
                    "delay clipped",
                ],
                held,
            ),
            "",
        ]
    )
    write_report(out_dir, REPORT, text)
    return text
