"""The rim-out diagnosis (agents/rim_outs.py) read from real basket throws in MuJoCo."""

import math
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from conftest import run_script

from agents.adaptive import applied_shift, hand_angle, turn_rate
from agents.rim_outs import apex_above_rim, first_rim_touch, play, play_arc_hold, release_angle
from agents.sweep import match_env_kwargs
from throw_env.errors import ConfigError
from throw_env.throw_arm_basket_v0 import ThrowArmBasketEnv

DAMPING = "held-out: joint damping 0.15 alone"


def test_a_rim_out_is_read_where_the_rim_is() -> None:
    throws = play("newton", DAMPING, matches=2, first_seed=2_000_000)
    rim_outs = [t for t in throws if t["outcome"] == "rim_out"]
    assert rim_outs, "two matches under large damping have a rim-out (the report's premise)"
    ph = ThrowArmBasketEnv().physics
    reach = ph.ball_radius + ph.rim_tube_radius  # centre to the tube's centre line at a touch
    for info in rim_outs:
        touch = first_rim_touch(info)
        assert touch is not None
        # the ball's centre is a tube-and-ball radius from the rim's circle (x, z in its
        # plane), to within the few millimetres the ball travels in the physics step that found
        # the touch and the control step the flight is sampled at; never inside the opening
        distance = math.hypot(abs(touch.dx) / 1e3 - ph.hoop_radius - ph.rim_tube_radius,
                              touch.dz / 1e3)  # fmt: skip
        assert abs(distance - reach) < 0.005, (touch, distance)
        assert abs(touch.dx) / 1e3 > ph.hoop_radius - ph.ball_radius
    for info in throws:
        if not any(kind == "rim" for _, kind in info["touches"]):
            assert first_rim_touch(info) is None
        if info["scored"]:
            assert apex_above_rim(info) > 0.0  # a basket comes down through the rim's plane


def test_an_angle_change_tilts_the_release_by_the_change_as_applied() -> None:
    flat, tilted = (play("static", DAMPING, 1, 2_000_000, angle)[0] for angle in (0.0, 0.05))
    applied = tilted["correction"].angle_offset
    assert 0.0 < applied <= 0.05 and flat["correction"].angle_offset == 0.0
    angle = [math.atan2(i["release_velocity"][1], i["release_velocity"][0]) for i in (flat, tilted)]
    # the swing delivers the planned change to within a tenth (the damped arm lags its plan)
    assert abs((angle[1] - angle[0]) - applied) < 0.1 * applied, (angle, applied)


def test_a_later_release_leaves_on_a_steeper_arc_from_the_same_swing() -> None:
    on_time, late = (play("static", DAMPING, 1, 2_000_000, time_change=t)[0] for t in (0, 0.008))
    assert late["correction"].time_offset == pytest.approx(0.008)  # two 4 ms control steps
    assert not late["correction_shrunk"]
    assert late["release_time"] - on_time["release_time"] == pytest.approx(0.008, abs=1.5e-3)
    # the hand rotates upward through the release: 8 ms later is degrees steeper
    assert release_angle(late) - release_angle(on_time) > 1.0, (on_time, late)


def test_the_plans_turn_rate_predicts_how_much_steeper_a_later_release_leaves() -> None:
    on_time, late = (play("static", "nominal", 1, 2_000_000, time_change=t)[0] for t in (0, 0.008))
    turned = hand_angle(late["hand_velocity_at_release"]) - hand_angle(
        on_time["hand_velocity_at_release"]
    )
    env = gym.make("ThrowArmMatch-v0", **match_env_kwargs("nominal", "basket"))
    env.reset(seed=2_000_000)
    env.step(np.zeros(3, np.float32))  # the same throw, to read its plan
    policy = env.unwrapped.residual.base_policy  # type: ignore[attr-defined]
    rate = turn_rate(policy.plan, policy.planner.params, policy.dt)
    env.close()
    assert rate > 0.0 and turned == pytest.approx(rate * 0.008, rel=0.1), (rate, turned)


def test_a_plans_applied_shift_is_whole_control_steps_of_the_asked_one() -> None:
    env = gym.make("ThrowArmMatch-v0", **match_env_kwargs("nominal", "basket"))
    match = env.unwrapped
    full = match.residual.max_time_change  # type: ignore[attr-defined]
    shifts = []
    for asked in (0.0, 0.006, -0.006):  # 1.5 control steps each way: rounded, not taken as is
        env.reset(seed=2_000_000)
        _, _, _, _, info = env.step(np.array([0, 0, asked / full], np.float32))
        plan = match.residual.base_policy.plan  # type: ignore[attr-defined]
        assert info["correction"].time_offset == pytest.approx(asked)
        shifts.append(applied_shift(plan))
    env.close()
    step = match.residual.base_policy.dt  # type: ignore[attr-defined]
    assert shifts[0] == 0.0
    for shift in shifts[1:]:
        assert abs(shift) in (pytest.approx(step), pytest.approx(2 * step)), shifts
        assert abs(abs(shift) - 0.006) <= 0.5 * step + 1e-12


def test_the_arc_hold_releases_a_damped_arm_steeper_than_the_classical_update() -> None:
    newton = play("newton", DAMPING, 2, 2_000_000)
    held, clipped = play_arc_hold(DAMPING, 2, 2_000_000)
    assert clipped == 0  # a lag of a few degrees is a few ms, well inside the range
    for a, b in zip(newton, held, strict=True):
        if a["throw"] == 0:  # nothing seen yet: the classical update's first throw, to the bit
            assert release_angle(a) == release_angle(b)
    later = [(a, b) for a, b in zip(newton, held, strict=True) if a["throw"] > 0]
    steeper = [release_angle(b) - release_angle(a) for a, b in later]
    assert np.median(steeper) > 2.0, steeper  # degrees: the lag of about 4 deg, mostly undone
    assert sum(b["scored"] for _, b in later) >= sum(a["scored"] for a, _ in later)


def test_the_script_writes_its_report(tmp_path: Path) -> None:
    out = run_script(
        "rim_outs.py", "--matches", "1", "--conditions", DAMPING, "--delay-conditions", DAMPING,
        "--out", str(tmp_path), cwd=tmp_path,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    text = (tmp_path / "basket-rim-outs.md").read_text()
    assert "at commit `" in text and "| newton, held-out: joint damping 0.15 alone | 5 |" in text
    delays = text.split("release delay, in every condition")[1]
    assert "| newton, +8 ms |" in delays and f"| {DAMPING} | " in delays
    assert "| with the arc hold: scored |" in delays.split("with an arc hold")[1]
    with pytest.raises(ConfigError, match="'learned'"):
        play("learned", DAMPING, 1, 2_000_000)  # not a classical method: refused, not static
    bad = run_script("rim_outs.py", "--conditions", "nope", "--out", str(tmp_path), cwd=tmp_path)
    assert bad.returncode != 0 and "nope" in bad.stderr and "Traceback" not in bad.stderr
